"""Planners from Python: Monte Carlo posterior policy iteration (CEM, iCEM, MPPI, AIS, REPS,
LBPS, ESSPS) on a Python cost function, MPC on gprl's own environments (all in Rust), and MPC on
any Gymnasium environment whose state can be saved and restored (:class:`MPC`: MuJoCo through
``mj_getState`` / ``mj_setState``, classic control through its ``state`` attribute, gprl's envs).

::

    from gprl.control import minimize, plan
    res = minimize(lambda X: ((X - 3) ** 2).sum(axis=1), x0=[0.0, 0.0], method="lbps")
    out = plan("Pendulum-v1", method="lbps", prior="gp-se", samples=64, horizon=30, episodes=1)
    mpc = MPC(gymnasium.make("HumanoidStandup-v5"), method="lbps", prior="gp-se")
    ep = mpc.run_episode(seed=0, steps=250)
"""

from __future__ import annotations

import json
import time
from typing import Callable, Optional, Sequence

import numpy as np

from . import _gprl

__all__ = ["METHODS", "PRIORS", "MPC", "AttributeState", "CallableState", "GprlState",
           "MujocoState", "minimize", "optimize_test_function", "plan", "plan_config", "power",
           "smoothness"]

METHODS = ("cem", "icem", "mppi", "ais", "reps", "lbps", "essps")
PRIORS = ("independent", "coloured", "gp-se", "gp-matern12", "gp-matern32", "gp-matern52")


def _method_json(method: str, **options) -> str:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    cfg = json.loads(_gprl.default_method_config(method))
    for k, v in options.items():
        if k not in cfg:
            raise ValueError(f"unknown option {k!r} of method {method} (known: {sorted(cfg)})")
        cfg[k] = v
    return json.dumps(cfg)


def minimize(f: Callable[[np.ndarray], np.ndarray], x0: Sequence[float], method: str = "lbps", *,
             samples: int = 100, iters: int = 50, init_var: float = 0.5, seed: int = 0,
             diagonal: Optional[bool] = None, **method_options) -> dict:
    """Minimise ``f`` by posterior policy iteration with a Gaussian search distribution.

    ``f`` takes a ``[K, d]`` float64 array of candidates and returns ``K`` costs (vectorised:
    one Python call per iteration). ``method_options`` set ``MethodConfig`` fields (e.g.
    ``elites=10``, ``lbps_delta=0.5``, ``reps_epsilon=0.1``). Ctrl-C stops between iterations.
    Returns ``{"x": final mean, "best_x", "best_cost", "mean_costs": per iteration}``.
    """
    x0 = [float(v) for v in np.asarray(x0, dtype=np.float64).ravel()]
    out = _gprl.minimize(f, x0, _method_json(method, **method_options), int(samples), int(iters),
                         float(init_var), int(seed), diagonal)
    out["x"] = np.asarray(out["x"])
    out["best_x"] = np.asarray(out["best_x"])
    return out


def optimize_test_function(function: str = "rosenbrock", method: str = "lbps", *, dim: int = 5,
                           seed: int = 0, **overrides) -> dict:
    """``gprl optimize`` on a built-in test function (the reference setting by default)."""
    cfg = {"function": function, "dim": dim, "seed": seed,
           "method": json.loads(_method_json(method, lbps_delta=0.5, mppi_alpha=0.9))}
    cfg.update(overrides)
    return json.loads(_gprl.optimize_test_function(json.dumps(cfg)))


def plan_config(env: str = "Pendulum-v1", method: str = "lbps", prior: str = "gp-se") -> dict:
    """The default MPC configuration (``gprl plan``'s) as a dict, to edit and pass to :func:`plan`."""
    return json.loads(_gprl.default_plan_config(env, method, prior))


def plan(env: str = "Pendulum-v1", method: str = "lbps", prior: str = "gp-se", *,
         config: Optional[dict] = None, **overrides) -> dict:
    """MPC on one of gprl's envs, entirely in Rust (no Python in the loop, GIL released).

    ``overrides`` set top-level ``PlanConfig`` fields (``samples``, ``horizon``, ``episodes``,
    ``seed``, ...). Returns the ``PlanResult`` dict (returns per episode, actions, smoothness).
    """
    cfg = dict(config) if config is not None else plan_config(env, method, prior)
    for k, v in overrides.items():
        if k not in cfg:
            raise ValueError(f"unknown PlanConfig field {k!r} (known: {sorted(cfg)})")
        cfg[k] = v
    return json.loads(_gprl.plan_mpc(json.dumps(cfg)))


def smoothness(actions, dt: float) -> float:
    """Smoothness ``Sm`` of an action sequence ``[n, d]`` (the CoRL 2022 MPC metric: the
    frequency-weighted amplitude spectrum of ``‖a_t‖``; lower is smoother)."""
    a = np.ascontiguousarray(np.asarray(actions, dtype=np.float64))
    if a.ndim == 1:
        a = a[:, None]
    return float(_gprl.smoothness(a.ravel().tolist(), int(a.shape[1]), float(dt)))


def power(actions) -> float:
    """Power: the mean of ``‖a_t‖₂`` over an action sequence ``[n, d]``."""
    a = np.asarray(actions, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    return float(np.linalg.norm(a, axis=1).mean()) if len(a) else 0.0


class MujocoState:
    """Save / restore a MuJoCo env's whole integration state (``mjSTATE_INTEGRATION``: time,
    qpos, qvel, act, warm-start accelerations, controls, applied forces, mocap, user data), so
    that a rollout from a restored state is the rollout from the original, bit for bit."""

    def __init__(self, env):
        import mujoco

        u = env.unwrapped
        self._mj = mujoco
        self._model, self._data = u.model, u.data
        self._spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._size = mujoco.mj_stateSize(self._model, self._spec)

    def get(self) -> np.ndarray:
        buf = np.empty(self._size, dtype=np.float64)
        self._mj.mj_getState(self._model, self._data, buf, self._spec)
        return buf

    def set(self, state: np.ndarray) -> None:
        self._mj.mj_setState(self._model, self._data, state, self._spec)


class AttributeState:
    """Save / restore an env whose whole state is one array attribute of ``env.unwrapped``
    (Gymnasium's classic control: ``state``)."""

    def __init__(self, env, attribute: str = "state"):
        self._u, self._attr = env.unwrapped, attribute
        if getattr(self._u, attribute, None) is None:
            raise ValueError(f"{type(self._u).__name__} has no state attribute {attribute!r} "
                             "(reset the env first, or pass state=CallableState(get, set))")

    def get(self) -> np.ndarray:
        return np.array(getattr(self._u, self._attr), dtype=np.float64, copy=True)

    def set(self, state: np.ndarray) -> None:
        old = getattr(self._u, self._attr)
        setattr(self._u, self._attr, np.array(state, dtype=np.asarray(old).dtype, copy=True))


class GprlState:
    """Save / restore one of gprl's own envs (``gymnasium.make("gprl/...")``)."""

    def __init__(self, env):
        self._u = env.unwrapped

    def get(self) -> np.ndarray:
        return self._u.get_state()

    def set(self, state: np.ndarray) -> None:
        self._u.set_state(state)


class CallableState:
    """Save / restore through two callables: ``get() -> state`` and ``set(state)``."""

    def __init__(self, get: Callable[[], object], set: Callable[[object], None]):
        if not (callable(get) and callable(set)):
            raise TypeError("CallableState needs two callables: get() and set(state)")
        self.get, self.set = get, set


def _state_adapter(env):
    from .envs import GprlEnv

    u = env.unwrapped
    if isinstance(u, GprlEnv):
        return GprlState(env)
    if hasattr(u, "model") and hasattr(u, "data") and type(u).__module__.startswith(
            "gymnasium.envs.mujoco"):
        return MujocoState(env)
    if getattr(u, "state", None) is not None:
        return AttributeState(env)
    raise ValueError(f"cannot save and restore the state of {type(u).__name__}: pass "
                     "state=CallableState(get, set)")


class MPC:
    """Receding-horizon MPC (CEM … LBPS with an action prior and the GP time shift, planned in
    Rust) on any Gymnasium environment whose state can be saved and restored.

    Each planning iteration rolls the ``K`` sampled action sequences out on the environment
    itself (``env.unwrapped.step`` from the saved state, which is restored afterwards), so the
    planner sees the true dynamics, as the CoRL 2022 reference code plans on copies of the
    simulator. ``state`` saves and restores it (default: :class:`MujocoState` for MuJoCo envs,
    :class:`GprlState` for gprl's, :class:`AttributeState` for classic control). Rollouts stop
    at termination and at the episode's remaining steps.

    ``method`` / ``prior`` / ``samples`` / ``horizon`` / ``warmstart_iters`` / ``iters_per_step``
    / ``anneal`` are ``PlanConfig`` fields (``plan_config()`` shows the defaults: K = 64, H = 30,
    50 warm-start iterations, LBPS 2 iterations per step and anneal 0.5); ``method_options`` set
    ``MethodConfig`` fields (``lbps_delta``, ``elites``, ``mppi_alpha``, ...); ``dt`` defaults to
    ``env.unwrapped.dt``.
    """

    def __init__(self, env, method: str = "lbps", prior: str = "gp-se", *, samples: int = 64,
                 horizon: int = 30, warmstart_iters: int = 50,
                 iters_per_step: Optional[int] = None, anneal: Optional[float] = None,
                 dt: Optional[float] = None, state=None, lengthscale: Optional[float] = None,
                 **method_options):
        if prior not in PRIORS:
            raise ValueError(f"prior must be one of {PRIORS}, got {prior!r}")
        space = env.action_space
        low, high = getattr(space, "low", None), getattr(space, "high", None)
        if low is None or high is None:
            raise TypeError(f"MPC needs a Box action space, got {space}")
        self.low = np.asarray(low, dtype=np.float64).ravel()
        self.high = np.asarray(high, dtype=np.float64).ravel()
        if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
            raise ValueError("MPC needs a bounded action box")
        self.env = env
        self.dt = float(dt if dt is not None else getattr(env.unwrapped, "dt", 0.0) or 0.0)
        if not self.dt > 0:
            raise ValueError("the env has no positive dt: pass dt=")
        cfg = plan_config("Pendulum-v1", method, prior)
        cfg["env"] = getattr(getattr(env, "spec", None), "id", None) or type(env.unwrapped).__name__
        cfg["method"] = json.loads(_method_json(method, **method_options))
        cfg.update(samples=int(samples), horizon=int(horizon),
                   warmstart_iters=int(warmstart_iters), iters_per_step=iters_per_step,
                   anneal=anneal)
        if lengthscale is not None:
            if "lengthscale" not in cfg["prior"]:
                raise ValueError(f"prior {prior!r} has no lengthscale")
            cfg["prior"]["lengthscale"] = float(lengthscale)
        self.config = cfg
        self._config_json = json.dumps(cfg)
        _gprl.Planner(self._config_json, self.low.tolist(), self.high.tolist(), self.dt, 0)
        self._state = state
        self._steps_left: Optional[int] = None
        self.rollout_steps = 0

    def rollout_costs(self, sequences: np.ndarray) -> np.ndarray:
        """Costs ``−Σ r`` of action sequences ``[K, H, d_a]`` from the env's current state (which
        is restored afterwards)."""
        u = self.env.unwrapped
        state = self._state
        saved = state.get()
        k, h, _ = sequences.shape
        if self._steps_left is not None:
            h = min(h, self._steps_left)
        costs = np.empty(k)
        try:
            for i in range(k):
                state.set(saved)
                ret = 0.0
                for t in range(h):
                    _, r, terminated, _, _ = u.step(sequences[i, t])
                    ret += float(r)
                    self.rollout_steps += 1
                    if terminated:
                        break
                costs[i] = -ret if np.isfinite(ret) else np.nan
        finally:
            state.set(saved)
        return costs

    def run_episode(self, seed: int = 0, steps: Optional[int] = None, *, planner_seed=None,
                    progress: Optional[Callable[[int, float], object]] = None) -> dict:
        """One episode from ``env.reset(seed=seed)``: warm start at t = 0, then one planning step
        per control step, executing the planner's action on the env. Returns ``return``,
        ``rewards``, ``actions`` ``[T, d_a]``, ``smoothness``, ``power``, ``plan_seconds`` (per
        step, warm start separately as ``warmstart_seconds``) and ``rollout_steps``."""
        self.env.reset(seed=seed)
        if self._state is None:
            self._state = _state_adapter(self.env)
        limit = getattr(getattr(self.env, "spec", None), "max_episode_steps", None)
        steps = int(steps if steps is not None else (limit or 1000))
        if steps < 1:
            raise ValueError(f"steps must be at least 1, got {steps}")
        planner = _gprl.Planner(self._config_json, self.low.tolist(), self.high.tolist(),
                                self.dt, int(seed if planner_seed is None else planner_seed))
        self.rollout_steps = 0
        self._steps_left = steps
        t0 = time.perf_counter()
        planner.warm_start(self.rollout_costs)
        warm = time.perf_counter() - t0
        rewards, actions, plan_s = [], [], []
        for t in range(steps):
            self._steps_left = steps - t
            t0 = time.perf_counter()
            a = planner.step(self.rollout_costs)
            plan_s.append(time.perf_counter() - t0)
            _, r, terminated, truncated, _ = self.env.step(a.astype(self.env.action_space.dtype))
            rewards.append(float(r))
            actions.append(np.asarray(a, dtype=np.float64))
            if progress is not None:
                progress(t, float(r))
            if terminated or truncated:
                break
        self._steps_left = None
        acts = np.asarray(actions)
        return {"return": float(np.sum(rewards)), "rewards": rewards, "actions": acts,
                "smoothness": smoothness(acts, self.dt), "power": power(acts),
                "plan_seconds": plan_s, "warmstart_seconds": warm,
                "rollout_steps": self.rollout_steps, "steps": len(rewards)}
