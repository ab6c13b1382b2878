"""Model-based agents from Python: the runs of ``gprl mbrl``. A "real" plant (pendulum, MC-PILCO's
cart-pole or the Qube-Servo 2 Furuta pendulum, each with effects its simulator lacks), a Bayesian
dynamics model refitted every episode (SIM2GP by linearised Laplace, SIM2GP + neural linear
residual, neural linear model, SE-ARD GP, probabilistic ensemble, or the nominal simulator), and
MPC on a posterior sample every episode (PSRL; also the mean model, k-PSRL or PSAL)::

    import gprl.mbrl as M
    s = M.run("pendulum-swingup-sim2gp", seed=0, out="runs/pend-s0")
    s["episodes_to_solve"], s["final_effective_dim"], s["final_coverage95"]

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

__all__ = ["presets", "preset_config", "run", "load_summary"]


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
    if (preset is None) == (config is None):
        raise ValueError("give exactly one of preset or config")
    if preset is not None:
        text = _gprl.mbrl_preset_toml(preset)
    elif os.path.exists(config):
        with open(config, encoding="utf-8") as f:
            text = f.read()
    else:
        text = config
    cb = _print_episode if progress is True else (progress or None)
    s = _gprl.mbrl_run(text, seed, episodes, None if out is None else os.fspath(out), cb)
    return json.loads(s)


def load_summary(run_dir: str) -> dict:
    """The summary of a model-based run folder written by :func:`run` or ``gprl mbrl --out``."""
    with open(os.path.join(os.fspath(run_dir), "summary.json"), encoding="utf-8") as f:
        return json.load(f)
