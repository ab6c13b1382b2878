"""Trajectories through the package equal Gymnasium's own envs from the same seeds and actions.

Classic control bit for bit; LunarLander too (Box2D 2.3.0, vendored, as Gymnasium's box2d wheel;
skipped when the ``box2d`` wheel is not installed).
"""

import gymnasium as gym
import numpy as np
import pytest

from conftest import GYM_IDS, needs_gym_env, reward_tolerance


def rollout_pair(name, seed, steps):
    theirs = needs_gym_env(name)
    ours = gym.make(f"gprl/{name}")
    theirs.action_space.seed(seed)
    o1, _ = theirs.reset(seed=seed)
    o2, _ = ours.reset(seed=seed)
    assert o1.dtype == o2.dtype and np.array_equal(o1, o2), (name, seed, "reset", o1, o2)
    episodes = 0
    for t in range(steps):
        a = theirs.action_space.sample()
        r1 = theirs.step(a)
        r2 = ours.step(a)
        assert np.array_equal(r1[0], r2[0]), (name, seed, t, r1[0], r2[0])
        assert abs(r1[1] - r2[1]) <= reward_tolerance(name), (name, seed, t, r1[1], r2[1])
        assert (bool(r1[2]), bool(r1[3])) == (r2[2], r2[3]), (name, seed, t)
        if r1[2] or r1[3]:
            episodes += 1
            o1, _ = theirs.reset()
            o2, _ = ours.reset()
            assert np.array_equal(o1, o2), (name, seed, t, "reset after end")
    return episodes


@pytest.mark.parametrize("name", GYM_IDS)
@pytest.mark.parametrize("seed", [0, 7])
def test_trajectories_equal_gymnasium(name, seed):
    steps = 600 if name.startswith("LunarLander") else 1200
    rollout_pair(name, seed, steps)
