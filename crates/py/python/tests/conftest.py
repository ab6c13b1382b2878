"""Shared helpers of the gprl Python tests."""

import gymnasium as gym
import pytest

import gprl

GYM_IDS = [n for n in gprl.env_names() if n != "CartPoleSwingUp-v0"]
ALL_IDS = gprl.env_names()


def needs_gym_env(name):
    """Gymnasium's own env ``name``, or skip (LunarLander needs the ``box2d`` wheel)."""
    if name.startswith("LunarLander"):
        pytest.importorskip("Box2D")
    return gym.make(name)
