"""GprlVectorEnv: Gymnasium's SyncVectorEnv semantics (NEXT_STEP autoreset), stepped in Rust."""

import gymnasium as gym
import numpy as np
import pytest

import gprl
from conftest import GYM_IDS, needs_gym_env, reward_tolerance


@pytest.mark.parametrize("name", GYM_IDS)
def test_vector_equals_sync_vector_of_gymnasium(name):
    needs_gym_env(name)
    n = 4
    ours = gym.make_vec(f"gprl/{name}", num_envs=n)
    assert isinstance(ours, gprl.GprlVectorEnv)
    theirs = gym.vector.SyncVectorEnv([lambda: gym.make(name) for _ in range(n)])
    assert ours.metadata["autoreset_mode"] == theirs.metadata["autoreset_mode"]
    assert ours.single_observation_space == theirs.single_observation_space
    assert ours.action_space == theirs.action_space
    o1, _ = theirs.reset(seed=3)
    o2, _ = ours.reset(seed=3)
    assert o1.dtype == o2.dtype and np.array_equal(o1, o2)
    theirs.action_space.seed(0)
    ends = 0
    steps = 300 if name.startswith("LunarLander") else 700
    for t in range(steps):
        a = theirs.action_space.sample()
        r1 = theirs.step(a)
        r2 = ours.step(a)
        assert np.array_equal(r1[0], r2[0]), (name, t)
        assert np.abs(r1[1] - r2[1]).max() <= reward_tolerance(name), (name, t)
        assert r1[1].dtype == r2[1].dtype
        assert np.array_equal(r1[2], r2[2]) and np.array_equal(r1[3], r2[3]), (name, t)
        ends += int(np.sum(r1[2] | r1[3]))
    if not name.startswith(("MountainCar", "LunarLander")):
        assert ends > 0  # autoreset was exercised


def test_vector_bad_input_and_seeds():
    v = gprl.GprlVectorEnv("CartPole-v1", num_envs=3)
    with pytest.raises(gym.error.ResetNeeded):
        v.step(np.zeros(3, np.int64))
    obs, _ = v.reset(seed=[1, None, 3])
    assert obs.shape == (3, 4) and obs.dtype == np.float32
    with pytest.raises(ValueError):
        v.step(np.zeros(2, np.int64))
    with pytest.raises(gprl.InvalidActionError):
        v.step(np.array([0, 1, 2]))
    with pytest.raises(TypeError):
        v.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError):
        v.reset(seed=[1, 2])
    with pytest.raises(ValueError):
        gprl.GprlVectorEnv("CartPole-v1", num_envs=0)
    p = gprl.GprlVectorEnv("Pendulum-v1", num_envs=2, render_mode="rgb_array")
    p.reset(seed=0)
    with pytest.raises(ValueError):
        p.step(np.array([[np.nan], [0.0]], np.float32))
    with pytest.raises(ValueError):
        p.step(np.zeros((2, 2), np.float32))
    with pytest.raises(gym.error.InvalidAction):
        p.step(np.array([[5.0], [0.0]], np.float32))
    frames = p.render()
    assert len(frames) == 2 and frames[0].dtype == np.uint8
    p.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        p.step(np.zeros((2, 1), np.float32))


def test_vector_time_limit_from_make_vec():
    v = gym.make_vec("gprl/Pendulum-v1", num_envs=2, max_episode_steps=5)
    v.reset(seed=0)
    for t in range(5):
        _, _, term, trunc, _ = v.step(np.zeros((2, 1), np.float32))
    assert trunc.all() and not term.any()
    obs, rew, term, trunc, _ = v.step(np.zeros((2, 1), np.float32))
    assert (rew == 0).all() and not trunc.any()  # NEXT_STEP autoreset
