"""Model-based agents from Python: the runs of ``gprl mbrl``. A "real" plant (pendulum, MC-PILCO's
cart-pole or the Qube-Servo 2 Furuta pendulum, each with effects its simulator lacks), a Bayesian
dynamics model refitted every episode (SIM2GP by linearised Laplace, SIM2GP + neural linear
residual, neural linear model, SE-ARD GP, probabilistic ensemble, or the nominal simulator), and
MPC on a posterior sample every episode (PSRL; also the mean model, k-PSRL or PSAL)::

    import gprl.mbrl as M
    s = M.run("pendulum-swingup-sim2gp", seed=0, out="runs/pend-s0")
    s["episodes_to_solve"], s["final_effective_dim"], s["final_coverage95"]
    agent = M.load_run("runs/pend-s0")          # MPC on the run's final model (its mean)
    ep = agent.run_episode(seed=5)             # an episode on the real plant: return, solved, ...
    agent.reset(seed=5); a = agent.act(state)  # or act step by step from the plant's state

The run goes on in a Rust thread; this thread prints one line per finished episode (or calls
``progress(dict)``) and answers Ctrl-C: the run stops after the episode in progress, the partial
run is kept in ``out`` (its summary says ``interrupted``) and ``KeyboardInterrupt`` is raised.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Callable, Optional

from . import _gprl
from .agents import _config_text

__all__ = ["presets", "preset_config", "run", "load_summary", "load_run", "MbrlAgent"]

import numpy as np


def presets() -> list:
    """Names of the built-in model-based presets (``gprl presets`` lists them too)."""
    return list(_gprl.mbrl_preset_names())


def preset_config(name: str) -> str:
    """The TOML run file of model-based preset ``name`` (edit it and pass it to :func:`run`)."""
    return _gprl.mbrl_preset_toml(name)


def _print_episode(e: dict) -> None:
    extra = "" if e["rmse"] is None else f", held-out RMSE {e['rmse']:.4f}, coverage {e['coverage95']:.2f}"
    dim = "" if e["effective_dim"] is None else f", d̃ {e['effective_dim']:.2f}"
    solved = " SOLVED" if e["solved"] else ""
    sys.stderr.write(f"[gprl] episode {e['episode']:>2} ({e['phase']}): return {e['return']:.2f}{solved}, "
                     f"{e['data_size']} transitions, fit {e['fit_s']:.1f} s, plan {e['plan_s']:.1f} s"
                     f"{dim}{extra}\n")
    sys.stderr.flush()


def run(preset: Optional[str] = None, *, config: Optional[str] = None, seed: Optional[int] = None,
        episodes: Optional[int] = None, out: Optional[str] = None,
        progress: "bool | Callable[[dict], None]" = True) -> dict:
    """Run a model-based agent; returns the run summary (dict: returns, solved, episodes_to_solve,
    held-out RMSE / coverage, effective dimension d̃ per episode, timings).

    Args:
        preset: a name of :func:`presets`, or
        config: a model-based run file's TOML text or a path to one (instead of ``preset``).
        seed: overrides the run file's.
        episodes: model-based episodes (after the random ones), overriding ``[mbrl] episodes``.
        out: write the run folder there (config.toml, episodes.csv, bands.csv, run.json,
            summary.json); it must not exist or be empty.
        progress: ``True`` prints one line per episode on stderr, ``False`` nothing, or a
            callable ``progress(episode: dict)``.
    """
    text = _config_text(preset, config, _gprl.mbrl_preset_toml)
    cb = _print_episode if progress is True else (progress or None)
    s = _gprl.mbrl_run(text, seed, episodes, None if out is None else os.fspath(out), cb)
    return json.loads(s)


def load_summary(run_dir: str) -> dict:
    """The summary of a model-based run folder written by :func:`run` or ``gprl mbrl --out``."""
    with open(os.path.join(os.fspath(run_dir), "summary.json"), encoding="utf-8") as f:
        return json.load(f)


class MbrlAgent:
    """A trained model-based agent (see :func:`load_run`): MPC, with the run's planner and the
    plant's known reward, on the model that planned the run's last episode (``model.json``).
    """

    def __init__(self, run_dir: str, model: str = "mean", seed: int = 0):
        self._core = _gprl.RustMbrlAgent(os.fspath(run_dir), model, int(seed))

    @property
    def plant(self) -> str:
        """The run's plant (``pendulum-swingup``, ``cartpole-swingup`` or ``qube-swingup``)."""
        return self._core.plant

    @property
    def state_dim(self) -> int:
        """The plant's state size (angles in radians, as the run's states)."""
        return self._core.state_dim

    def action_bounds(self):
        """``(low, high)`` of the plant's action box (float64 arrays)."""
        lo, hi = self._core.action_bounds()
        return np.asarray(lo), np.asarray(hi)

    def reset(self, seed: int = 0) -> None:
        """Start a new episode (the planner seeded by ``seed``; its plan is warm-started at the
        first :meth:`act` and shifted from step to step)."""
        self._core.reset(int(seed))

    def act(self, state) -> np.ndarray:
        """The action (float64 array) at the plant state ``state``."""
        return self._core.act(np.asarray(state, dtype=np.float64))

    def run_episode(self, seed: int = 0) -> dict:
        """One episode on the run's "real" plant from reset seed ``seed``: ``episode_return``,
        ``length``, ``solved`` (the plant's rule), ``states``, ``actions``."""
        return json.loads(self._core.run_episode(int(seed)))


def load_run(run_dir: str, model: str = "mean", seed: int = 0) -> MbrlAgent:
    """Reload the agent of a model-based run folder (written by :func:`run` or ``gprl mbrl
    --out``). ``model="mean"`` plans on the posterior mean (certainty equivalence);
    ``"sample"`` on one posterior function drawn with ``seed`` (Thompson sampling)."""
    return MbrlAgent(run_dir, model, seed)
