"""gprl's environments through Gymnasium's API: registration, spaces, env_checker, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gprl
from conftest import ALL_IDS, GYM_IDS, needs_gym_env


def test_every_env_is_registered():
    assert set(gprl.env_names()) >= {
        "CartPole-v1", "Acrobot-v1", "MountainCar-v0", "MountainCarContinuous-v0",
        "Pendulum-v1", "LunarLander-v3", "LunarLanderContinuous-v3",
    }
    for name in ALL_IDS:
        assert f"gprl/{name}" in gym.registry


@pytest.mark.parametrize("name", ALL_IDS)
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_check_env_passes(name, render_mode):
    env = gym.make(f"gprl/{name}", render_mode=render_mode)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("name", GYM_IDS)
def test_spaces_and_limits_equal_gymnasiums(name):
    ours = gym.make(f"gprl/{name}")
    theirs = needs_gym_env(name)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    assert ours.observation_space.dtype == theirs.observation_space.dtype
    assert ours.spec.max_episode_steps == theirs.spec.max_episode_steps
    obs, info = ours.reset(seed=0)
    assert obs.dtype == theirs.observation_space.dtype and isinstance(info, dict)


@pytest.mark.parametrize("name", ALL_IDS)
def test_rgb_array_frames(name):
    env = gym.make(f"gprl/{name}", render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.min() != frame.max()  # something is drawn
    env.close()


def test_reset_seed_semantics():
    env = gym.make("gprl/CartPole-v1")
    a, _ = env.reset(seed=5)
    b, _ = env.reset()
    c, _ = env.reset(seed=5)
    d, _ = env.reset()
    assert np.array_equal(a, c) and np.array_equal(b, d) and not np.array_equal(a, b)
    # unseeded first resets differ between two envs (random seeds, as Gymnasium)
    e1, _ = gym.make("gprl/CartPole-v1").reset()
    e2, _ = gym.make("gprl/CartPole-v1").reset()
    assert not np.array_equal(e1, e2)
    with pytest.raises(ValueError):
        env.reset(seed=-1)
    with pytest.raises(TypeError):
        env.reset(seed=1.5)
    with pytest.raises(ValueError):
        env.reset(options={"low": -0.1})


def test_bad_actions_raise_clear_errors():
    env = gprl.GprlEnv("CartPole-v1")
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    for bad, exc in [(2, ValueError), (-1, ValueError), (0.5, TypeError), (True, TypeError),
                     ("left", TypeError), (np.array([0, 1]), ValueError),
                     (np.array(1.0), TypeError), (None, TypeError)]:
        with pytest.raises(exc):
            env.step(bad)
    with pytest.raises(gym.error.InvalidAction):
        env.step(7)
    env.step(np.int64(1))
    env.step(np.array(0))

    pend = gprl.GprlEnv("Pendulum-v1")
    pend.reset(seed=0)
    for bad, exc in [(np.array([np.nan], np.float32), ValueError),
                     (np.array([3.0], np.float32), ValueError),
                     (np.array([1.0, 1.0], np.float32), ValueError),
                     (np.array([[1.0]], np.float32), ValueError),
                     (np.array([1], np.int64), TypeError),
                     (1.0, TypeError)]:
        with pytest.raises(exc):
            pend.step(bad)
    with pytest.raises(gprl.InvalidActionError):
        pend.step(np.array([2.5], np.float32))
    pend.step(np.array([1.0], np.float32))
    pend.step([0.5])


def test_step_after_termination_and_closed_env():
    env = gprl.GprlEnv("CartPole-v1")
    env.reset(seed=0)
    while not env.step(1)[2]:
        pass
    with pytest.raises(gprl.ResetNeededError):
        env.step(1)
    env.close()
    env.close()  # idempotent
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.step(0)
    with pytest.raises(RuntimeError):
        env.reset()


def test_unknown_env_and_render_mode():
    with pytest.raises(ValueError, match="unknown environment"):
        gprl.GprlEnv("NoSuchEnv-v0")
    with pytest.raises(ValueError):
        gprl.GprlEnv("CartPole-v1", render_mode="human")


def test_state_access_for_planners():
    env = gprl.GprlEnv("Pendulum-v1")
    env.reset(seed=0)
    env.set_state([np.pi, 0.0])
    assert np.allclose(env.get_state(), [np.pi, 0.0])
    with pytest.raises(ValueError):
        env.set_state([1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        env.set_state([np.nan, 0.0])
