"""Planners from Python: Monte Carlo posterior policy iteration (CEM, iCEM, MPPI, AIS, REPS,
LBPS, ESSPS) on a Python cost function, and MPC on gprl's own environments (all in Rust).

::

    from gprl.control import minimize, plan
    res = minimize(lambda X: ((X - 3) ** 2).sum(axis=1), x0=[0.0, 0.0], method="lbps")
    out = plan("Pendulum-v1", method="lbps", prior="gp-se", samples=64, horizon=30, episodes=1)
"""

from __future__ import annotations

import json
from typing import Callable, Optional, Sequence

import numpy as np

from . import _gprl

__all__ = ["METHODS", "PRIORS", "minimize", "optimize_test_function", "plan", "plan_config"]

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
