"""Agents from Python: train any agent of gprl's registry (GP-Q, DQN, SAC, random, and the
imitation learners CSIL / BC / IQ-Learn) from a preset or a run file, evaluate a run folder, act
with a trained agent. The model-based agents are in :mod:`gprl.mbrl`.

Training runs in a Rust thread; this thread shows progress and answers Ctrl-C (training stops at
the next env step, the partial run is kept in ``out`` as ``gprl train`` keeps it, and
``KeyboardInterrupt`` is raised)::

    import gprl.agents as A
    summary = A.train("cartpole-dqn-mlp", seed=0, episodes=50, out="runs/dqn-s0")
    agent = A.load_run("runs/dqn-s0")
    action = agent.act(obs)

    # CSIL from demonstrations (``gprl demos record`` writes them), then as any run folder:
    A.imitate("csil", "Pendulum-v1", "demos/pendulum.json", seed=0, steps=20000, out="runs/csil")
    A.tabular_csil()["table"]["csil"]      # the reference notebook's grid-world table
"""

from __future__ import annotations

import json
import os
import sys
from typing import Callable, Optional

import numpy as np

from . import _gprl

__all__ = ["presets", "preset_config", "train", "imitate", "imitation_config", "tabular_csil",
           "evaluate", "load_run", "Agent"]


def presets() -> list:
    """Names of the built-in presets (``gprl presets``)."""
    return list(_gprl.preset_names())


def preset_config(name: str) -> str:
    """The TOML run file of preset ``name`` (edit it and pass it to :func:`train`)."""
    return _gprl.preset_toml(name)


def _config_text(preset, config, preset_toml) -> str:
    """The run file's TOML: preset ``preset`` (through ``preset_toml``), or ``config`` as a path
    to a file or as the text itself; exactly one of the two."""
    if (preset is None) == (config is None):
        raise ValueError("give exactly one of preset or config")
    if preset is not None:
        return preset_toml(preset)
    if os.path.exists(config):
        with open(config, encoding="utf-8") as f:
            return f.read()
    return config


def _print_progress(episode: int, step: int, last_return: float) -> None:
    ret = "" if episode == 0 else f", last return {last_return:.1f}"
    sys.stderr.write(f"\r[gprl] episode {episode}, step {step}{ret}   ")
    sys.stderr.flush()


def train(preset: Optional[str] = None, *, config: Optional[str] = None, seed: Optional[int] = None,
          episodes: Optional[int] = None, out: Optional[str] = None,
          progress: "bool | Callable[[int, int, float], None]" = True) -> dict:
    """Train and evaluate an agent; returns the run summary (dict).

    Args:
        preset: a name of :func:`presets`, or
        config: a run file's TOML text or a path to one (instead of ``preset``).
        seed, episodes: override the run file's.
        out: write the run folder there (must not exist).
        progress: ``True`` prints a line on stderr, ``False`` nothing, or a callable
            ``progress(episode, step, last_return)``.
    """
    text = _config_text(preset, config, _gprl.preset_toml)
    cb = _print_progress if progress is True else (progress or None)
    try:
        s = _gprl.train_run(text, seed, episodes, None if out is None else os.fspath(out), cb)
    finally:
        if progress is True:
            sys.stderr.write("\n")
    return json.loads(s)


def imitation_config(method: str, env: str, demos: str, *, seed: int = 0, steps: int = 30000,
                     n_demos: Optional[int] = None, bc_steps: Optional[int] = None,
                     learning_starts: Optional[int] = None, negative_reward: bool = False,
                     ent_coef: Optional[float] = None, actor_lr: Optional[float] = None,
                     reward_lr: Optional[float] = None) -> str:
    """The run file (TOML) of a continuous imitation run, as ``gprl imitate --method`` builds it:
    ``method`` is ``"csil"``, ``"bc"`` or ``"iqlearn"``; the demonstrations are read and checked
    against ``env`` (dimensions, action bounds, ``n_demos``). Unset options keep the reference's
    hyperparameters (google-deepmind/csil)."""
    return _gprl.imitation_run_toml(method, env, os.fspath(demos), int(seed), int(steps), n_demos,
                                    bc_steps, learning_starts, bool(negative_reward), ent_coef,
                                    actor_lr, reward_lr)


def imitate(method: str, env: str, demos: str, *, seed: int = 0, steps: int = 30000,
            out: Optional[str] = None, progress: "bool | Callable[[int, int, float], None]" = True,
            **options) -> dict:
    """Train a continuous imitation learner (CSIL: BC → coherent reward → soft RL; BC; IQ-Learn)
    from a demonstration file and evaluate it; returns the run summary. ``options`` are those of
    :func:`imitation_config`; the run folder ``out`` evaluates and reloads like :func:`train`'s
    (:func:`evaluate`, :func:`load_run`) and Ctrl-C behaves as there."""
    text = imitation_config(method, env, demos, seed=seed, steps=steps, **options)
    return train(config=text, out=out, progress=progress)


def tabular_csil(seed: int = 0, demo_rng: str = "threefry") -> dict:
    """The tabular CSIL experiment of the reference notebook (``gprl imitate --tabular``): expert,
    BC, CSIL, IQ-Learn, PPIL, GAIL, ME-IRL and classifier IRL on the sparse and dense 10 × 10 grid
    worlds, evaluated on the nominal and windy dynamics. Returns ``{"table": {method: {setting:
    return}}, "reference": ...}`` ((1 − γ) × expected discounted return)."""
    return json.loads(_gprl.tabular_csil(int(seed), demo_rng))


def evaluate(run_dir: str, episodes: int = 30) -> dict:
    """Evaluate a run folder's agent (``gprl eval --run DIR``); returns the result dict."""
    return json.loads(_gprl.eval_run(os.fspath(run_dir), int(episodes)))


class Agent:
    """A trained agent reloaded from a run folder (see :func:`load_run`)."""

    def __init__(self, run_dir: str):
        self._core = _gprl.RustAgent(os.fspath(run_dir))

    @property
    def env_id(self) -> str:
        """The run's environment (a gprl name; ``gymnasium.make("gprl/" + env_id)``)."""
        return self._core.env

    def act(self, obs, deterministic: bool = True):
        """The action for a raw observation of the run's env (an int, or a float32 array)."""
        a = self._core.act(np.asarray(obs, dtype=np.float64), deterministic)
        return a if isinstance(a, int) else np.asarray(a, dtype=np.float32)


def load_run(run_dir: str) -> Agent:
    """Reload the agent of a run folder written by :func:`train` or ``gprl train``."""
    return Agent(run_dir)
