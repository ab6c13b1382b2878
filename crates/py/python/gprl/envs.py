"""gprl's environments as ``gymnasium.Env`` classes, registered as ``gprl/<Name>`` on ``import gprl``.

Each :class:`GprlEnv` is a thin Python class around the Rust core (``gprl._gprl.RustEnv``): the
dynamics, the seeded starting states (NumPy's PCG64 stream reproduced in Rust) and the
rendering run in Rust; spaces and dtypes are Gymnasium's. ``gymnasium.make("gprl/CartPole-v1")``
adds Gymnasium's own ``TimeLimit``, ``OrderEnforcing`` and ``PassiveEnvChecker`` wrappers, as for
``gymnasium.make("CartPole-v1")``.

Differences from Gymnasium's own envs (docs/design/python.md):

- actions are checked: outside the space, NaN, wrong dtype or shape raise
  :class:`gprl.InvalidActionError` (a ``ValueError``) or ``TypeError``, where Gymnasium's
  continuous envs clip silently;
- ``step`` after ``terminated`` raises :class:`gprl.ResetNeededError` (Gymnasium warns and
  carries on);
- the draws of ``reset`` come from the Rust copy of the env's generator; ``env.np_random`` is a
  NumPy generator seeded alike (Gymnasium's env checker inspects it) but not advanced by ``reset``;
- ``reset(options=...)`` takes no options (an empty dict is fine).
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _gprl
from ._errors import ClosedEnvironmentError, translate

_SEED_LIMIT = 2**64


def _space(d: dict, float32: bool) -> spaces.Space:
    """A Gymnasium space from the Rust core's dict (float32 for Gymnasium's envs)."""
    if d["type"] == "discrete":
        return spaces.Discrete(int(d["n"]))
    dtype = np.float32 if float32 else np.float64
    low = np.asarray(d["low"], dtype=np.float64)
    high = np.asarray(d["high"], dtype=np.float64)
    return spaces.Box(low.astype(dtype), high.astype(dtype), dtype=dtype)


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be a non-negative integer or None, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed < _SEED_LIMIT:
        raise ValueError(f"seed must be in [0, 2**64), got {seed}")
    return seed


def _check_options(options: Optional[dict]) -> None:
    if options:
        raise ValueError(
            f"gprl environments take no reset options, got {sorted(options)}"
        )


def _spaces_of(env_id: str):
    core = _gprl.RustEnv(env_id)
    f32 = core.float32
    return core, _space(core.observation_space(), f32), _space(core.action_space(), f32)


class GprlEnv(gym.Env):
    """One gprl environment (``env_id``, e.g. ``"CartPole-v1"``) with Gymnasium's API.

    Args:
        env_id: a name of ``gprl.env_names()``.
        render_mode: ``None`` or ``"rgb_array"`` (``render()`` returns an ``(H, W, 3)`` uint8 frame).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, env_id: str = "CartPole-v1", render_mode: Optional[str] = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or 'rgb_array', got {render_mode!r}"
            )
        self._core, self.observation_space, self.action_space = _spaces_of(env_id)
        self.env_id = env_id
        self.render_mode = render_mode
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": int(self._core.render_fps)}
        self._seeded = False
        self._closed = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode; ``seed`` reseeds the env's generator (same seed, same start as
        Gymnasium's env), ``None`` continues its stream (a random seed on the first reset)."""
        if self._closed:
            raise ClosedEnvironmentError(f"{self.env_id}: reset on a closed environment")
        _check_options(options)
        if seed is not None:
            seed = _check_seed(seed)
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(0, 2**63))
        obs = self._core.reset(seed)
        self._seeded = True
        return obs, {}

    def step(self, action):
        """One step: ``(obs, reward, terminated, truncated, info)``."""
        if self._closed:
            raise ClosedEnvironmentError(f"{self.env_id}: step on a closed environment")
        try:
            obs, reward, terminated, truncated = self._core.step(action)
        except (_gprl.InvalidActionError, _gprl.ResetNeededError) as e:
            raise translate(e) from None
        return obs, reward, terminated, truncated, {}

    def render(self):
        """The current frame (``render_mode="rgb_array"``), or ``None`` with a warning."""
        if self._closed:
            raise ClosedEnvironmentError(f"{self.env_id}: render on a closed environment")
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Pass render_mode="rgb_array" to gymnasium.make.'
            )
            return None
        return self._core.render()

    def close(self):
        """Close the env (idempotent); later calls raise :class:`gprl.ClosedEnvironmentError`."""
        self._closed = True

    # --- state access for planners (not part of Gymnasium's API) ---
    def get_state(self) -> np.ndarray:
        """The full physical state (e.g. CartPole ``[x, x_dot, theta, theta_dot]``), float64."""
        return np.asarray(self._core.state(), dtype=np.float64)

    def set_state(self, state) -> None:
        """Set the physical state (after a reset)."""
        self._core.set_state(np.ascontiguousarray(state, dtype=np.float64))

    @property
    def dt(self) -> float:
        """Seconds per step."""
        return self._core.dt


def env_names() -> list:
    """gprl's environment names (without the ``gprl/`` namespace)."""
    return [e["name"] for e in _gprl.env_list()]


def register_envs() -> None:
    """Register every gprl env as ``gprl/<Name>`` with Gymnasium (idempotent)."""
    for e in _gprl.env_list():
        env_id = f"gprl/{e['name']}"
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="gprl.envs:GprlEnv",
            vector_entry_point="gprl.vector:GprlVectorEnv",
            max_episode_steps=e["max_episode_steps"],
            kwargs={"env_id": e["name"]},
        )
