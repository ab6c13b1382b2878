"""Shared helpers of the gprl Python tests."""

import gymnasium as gym
import numpy as np
import pytest

import gprl

GYM_IDS = [n for n in gprl.env_names() if n not in ("CartPoleSwingUp-v0", "QubeSwingUp-v0")]
ALL_IDS = gprl.env_names()


def needs_gym_env(name):
    """Gymnasium's own env ``name``, or skip (Gymnasium's LunarLander needs the ``box2d`` and
    ``pygame`` wheels, its ``box2d`` extra)."""
    if name.startswith("LunarLander"):
        pytest.importorskip("Box2D")
        pytest.importorskip("pygame")
    return gym.make(name)


# NumPy's float32 scalar power is not correctly rounded on some machines (an AVX-512 Xeon with
# SVML; NumPy 2.4.6 on an AVX2 AMD EPYC):
# np.float32(1.2066576) ** 2 != u * u there. Gymnasium's Pendulum computes its cost term
# 0.001 * u**2 with it, gprl with u * u (the correctly rounded square), so there the
# Pendulum rewards can differ by one float32 ulp of that term (<= 2.4e-10); states and
# observations stay bit for bit.
_U = np.float32(1.2066576)
NUMPY_POW_NOT_CORRECTLY_ROUNDED = bool(_U**2 != _U * _U)


def reward_tolerance(name):
    """Absolute tolerance on a reward of ``name`` (0: bit for bit)."""
    if name == "Pendulum-v1" and NUMPY_POW_NOT_CORRECTLY_ROUNDED:
        return 2.5e-10
    return 0.0
