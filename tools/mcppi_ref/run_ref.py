#!/usr/bin/env python3
"""Run the CoRL 2022 reference code's black-box optimisation (JoeMWatson/monte-carlo-posterior-
policy-iteration, optimization/run_opt.py at f25595fe) on this machine, exactly as its runner sets
it up, and record every candidate "final cost" so that gprl-control can be compared side by side.

The reference modules are NOT committed (they are public code of another project): put local
copies of ppi/algorithms.py, ppi/policies.py, ppi/samplers.py and optimization/functions.py under
tools/mcppi_ref/vendor/ (see tools/mcppi_ref/README.md). Two shims make the 2022 code run on the
NumPy 2 / SciPy 1.17 of tools/.venv without changing what it computes:
  * np.NINF (removed in NumPy 2) is restored as -inf (Lbps.__init__ reads it, never uses it);
  * minimize_scalar(method="brent", bounds=...) raises since SciPy 1.11; SciPy 1.7.3 (the
    version pinned in the reference's ppi.yaml) silently ignored the bounds, so the shim drops
    them for brent.

Setup replicated from run_opt.main: np.random.seed(seed); algorithm(**defaults) with n_elites=10,
alpha=0.9 (MPPI/AIS read the parser's "CEM smoothing" default 0.9 as their inverse temperature),
epsilon=0.1, delta=0.5; GaussianPolicy(mu=ones(d), sigma=0.5*eye(d)) -- 0.5 is the COVARIANCE --
with diagonal=(algorithm == "Cem"); MonteCarlo sampler (numpy.random.multivariate_normal);
solver(function, policy, n_samples=100, n_iter=50).

Recorded per run (all noise-free except `trace_mean_last`, which is what the reference logs):
  trace_mean_last   costs.mean() of the K samples drawn in the last iteration (trace["mean"][-1],
                    the quantity the reference saves / plots; for NoisySphere it includes the noise)
  trace_mean_min    min over iterations of trace["mean"]
  f_mean_final      f(mu) after the last update
  best_sample       lowest f over all samples evaluated
  trace_mean        full trace["mean"]
`--functions HimmelblauFixed` runs Himmelblau with the reference's sign error undone.

Run: tools/.venv/bin/python tools/mcppi_ref/run_ref.py [--out tools/mcppi_ref/ref_results.json]
"""
import argparse
import json
import os
import sys

import numpy as np
import scipy.optimize

HERE = os.path.dirname(os.path.abspath(__file__))
VENDOR = os.path.join(HERE, "vendor")
sys.path.insert(0, VENDOR)
sys.path.insert(0, os.path.join(VENDOR, "optimization"))

if not hasattr(np, "NINF"):
    np.NINF = -np.inf

_minimize_scalar = scipy.optimize.minimize_scalar


def _minimize_scalar_scipy173(fun, *args, **kwargs):
    """SciPy 1.7.3 behaviour: method='brent' ignores `bounds`."""
    if str(kwargs.get("method", "")).lower() == "brent":
        kwargs.pop("bounds", None)
    return _minimize_scalar(fun, *args, **kwargs)


import ppi.algorithms as algorithms  # noqa: E402

algorithms.minimize_scalar = _minimize_scalar_scipy173

import functions  # noqa: E402
from ppi.policies import GaussianPolicy  # noqa: E402
from ppi.samplers import MonteCarlo  # noqa: E402

DEFAULTS = dict(
    dimension=5,
    n_iter=50,
    n_elites=10,
    alpha=0.9,
    base_entropy=-100,
    entropy_rate=0.99,
    epsilon=0.1,
    delta=0.5,
    ess_pc=0.1,
    n_samples=100,
)


class HimmelblauFixed(functions.Himmelblau):
    """The reference's Himmelblau returns -(a^2 + b^2) (so minimising it diverges); this is the
    function as intended, for a like-for-like row (not part of the reference code)."""

    def __call__(self, x):
        return -super().__call__(x)


functions.HimmelblauFixed = HimmelblauFixed


def noise_free(fn, x):
    """The function without evaluation noise (never touches the global RNG)."""
    if isinstance(fn, functions.NoisySphere):
        return np.einsum("bi, ij, bj->b", x, fn.A, x)
    return fn(x)


def run_one(alg_name, fn_name, seed, **over):
    args = dict(DEFAULTS, **over)
    np.random.seed(seed)
    alg = getattr(algorithms, alg_name)
    func = getattr(functions, fn_name)
    solver = alg(**args)
    fn = func(args["dimension"])
    sampler = MonteCarlo(args["dimension"])
    policy = GaussianPolicy(
        mu=np.ones((args["dimension"],)),
        sigma=0.5 * np.eye(args["dimension"]),
        sampler=sampler,
        diagonal=alg_name == "Cem",
    )
    best = [np.inf]
    f_mu = []

    def callback(i, f, actions, costs, pol):
        best[0] = min(best[0], float(noise_free(fn, actions).min()))
        f_mu.append(float(noise_free(fn, pol.mu[None, :])[0]))
        return False

    res = solver(fn, policy, args["n_samples"], args["n_iter"], callback=callback, use_tqdm=False)
    tm = [float(v) for v in res["mean"]]
    out = dict(
        trace_mean_last=tm[-1],
        trace_mean_min=float(np.min(tm)),
        f_mean_final=float(noise_free(fn, policy.mu[None, :])[0]),
        best_sample=best[0],
        final_mu=[float(v) for v in policy.mu],
        trace_mean=tm,
        f_mu_trace=f_mu,
    )
    if "alpha" in res:
        out["alpha_trace"] = [float(np.atleast_1d(a)[0]) for a in res["alpha"]]
    if "ess" in res:
        out["ess_trace"] = [float(e) for e in res["ess"]]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(HERE, "ref_results.json"))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument(
        "--algorithms", default="Cem,Reps,Lbps,Essps,Mppi,Ais", help="comma-separated class names"
    )
    ap.add_argument(
        "--functions", default="Rosenbrock,Rastrigin,Himmelblau,Styblinski,NoisySphere"
    )
    a = ap.parse_args()
    results = {}
    keys = ["trace_mean_last", "trace_mean_min", "f_mean_final", "best_sample"]
    for fn_name in a.functions.split(","):
        for alg_name in a.algorithms.split(","):
            runs = []
            for s in range(a.seeds):
                with np.errstate(all="ignore"):
                    runs.append(run_one(alg_name, fn_name, s))
            med = {k: float(np.median([r[k] for r in runs])) for k in keys}
            results[f"{fn_name}/{alg_name}"] = dict(median=med, runs=runs)
            print(
                f"{fn_name:11s} {alg_name:5s} "
                + "  ".join(f"{k}={med[k]:.4g}" for k in keys)
                + "   per seed trace_mean_last="
                + str([round(r["trace_mean_last"], 4) for r in runs])
                + " f_mean_final="
                + str([round(r["f_mean_final"], 4) for r in runs]),
                flush=True,
            )
    with open(a.out, "w") as fh:
        json.dump(results, fh)


if __name__ == "__main__":
    main()
