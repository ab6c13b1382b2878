"""gprl: Gaussian processes and Bayesian RL / control in Rust, from Python.

On import, every gprl environment is registered with Gymnasium as ``gprl/<Name>``::

    import gymnasium as gym
    import gprl

    env = gym.make("gprl/CartPole-v1", render_mode="rgb_array")
    obs, info = env.reset(seed=0)          # the same start as gym.make("CartPole-v1")
    vec = gym.make_vec("gprl/CartPole-v1", num_envs=64)   # stepped inside Rust

Submodules: :mod:`gprl.envs`, :mod:`gprl.vector`, :mod:`gprl.gp` (scikit-learn estimators;
needs scikit-learn), :mod:`gprl.agents` (incl. imitation learning), :mod:`gprl.mbrl`
(model-based agents), :mod:`gprl.control`.
"""

from __future__ import annotations

from . import _gprl
from ._errors import ClosedEnvironmentError, InvalidActionError, ResetNeededError
from .envs import GprlEnv, env_names, register_envs
from .vector import GprlVectorEnv

__version__ = _gprl.__version__

register_envs()

__all__ = [
    "ClosedEnvironmentError",
    "GprlEnv",
    "GprlVectorEnv",
    "InvalidActionError",
    "ResetNeededError",
    "env_names",
    "register_envs",
    "__version__",
]
