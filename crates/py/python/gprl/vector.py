"""``GprlVectorEnv``: N copies of a gprl env stepped inside Rust in one call.

Gymnasium 1.x's vector semantics (``gymnasium.vector.SyncVectorEnv`` with its default
``autoreset_mode=NEXT_STEP``): a copy that terminates or truncates is reset on the *next*
``step`` (its action ignored), which returns the reset observation, reward 0 and
``terminated = truncated = False``. ``gymnasium.make_vec("gprl/CartPole-v1", num_envs=8)`` builds
one (the ids carry a ``vector_entry_point``). The GIL is released while Rust steps the batch.
"""

from __future__ import annotations

from typing import Optional, Sequence, Union

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _gprl
from ._errors import ClosedEnvironmentError, translate
from .envs import _check_options, _check_seed, _spaces_of


class GprlVectorEnv(VectorEnv):
    """``num_envs`` copies of ``env_id`` with their time limits (``max_episode_steps``, default the
    registered one)."""

    def __init__(
        self,
        env_id: str = "CartPole-v1",
        num_envs: int = 1,
        render_mode: Optional[str] = None,
        max_episode_steps: Optional[int] = None,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be a positive integer, got {max_episode_steps!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        single, obs_space, act_space = _spaces_of(env_id)
        self._core = _gprl.RustVecEnv(env_id, int(num_envs), max_episode_steps)
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.single_observation_space = obs_space
        self.single_action_space = act_space
        self.observation_space = batch_space(obs_space, self.num_envs)
        self.action_space = batch_space(act_space, self.num_envs)
        self.render_mode = render_mode
        self.metadata = {
            "render_modes": ["rgb_array"],
            "render_fps": int(single.render_fps),
            "autoreset_mode": AutoresetMode.NEXT_STEP,
        }
        self._seeded = [False] * self.num_envs
        self._closed_flag = False

    def reset(
        self,
        *,
        seed: Optional[Union[int, Sequence[Optional[int]]]] = None,
        options: Optional[dict] = None,
    ):
        """Reset every copy. ``seed``: an int (copy ``i`` gets ``seed + i``), a list of seeds /
        ``None`` per copy, or ``None`` (each copy continues its stream)."""
        self._check_open()
        _check_options(options)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [_check_seed(int(seed) + i) for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed: expected {self.num_envs} seeds, got {len(seeds)}"
                )
            seeds = [None if s is None else _check_seed(s) for s in seeds]
        super().reset(seed=seeds[0] if seeds and seeds[0] is not None else None)
        for i, s in enumerate(seeds):
            if s is None and not self._seeded[i]:
                seeds[i] = int(self.np_random.integers(0, 2**63))
        obs = self._core.reset(seeds)
        self._seeded = [True] * self.num_envs
        return obs, {}

    def step(self, actions):
        """Step every copy: ``(obs [N, D], rewards [N], terminated [N], truncated [N], {})``."""
        self._check_open()
        try:
            obs, rew, term, trunc = self._core.step(actions)
        except (_gprl.InvalidActionError, _gprl.ResetNeededError) as e:
            raise translate(e) from None
        return obs, rew, term, trunc, {}

    def render(self):
        """A tuple of frames, one per copy (``render_mode="rgb_array"``)."""
        self._check_open()
        if self.render_mode is None:
            gym.logger.warn("render called without render_mode='rgb_array'")
            return None
        return tuple(self._core.render())

    def close_extras(self, **kwargs):
        self._closed_flag = True

    def _check_open(self):
        if self._closed_flag:
            raise ClosedEnvironmentError(f"{self.env_id}: call on a closed vector environment")
