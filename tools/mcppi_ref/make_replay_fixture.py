#!/usr/bin/env python3
"""Write crates/control/tests/fixtures/mcppi_ref_replay.json: snapshots of the CoRL 2022
reference code's own black-box runs (seed 0, d = 5, K = 100, start N(1, 0.5 I)) for the Rust
replay test (crates/control/tests/blackbox_reference.rs).

Each snapshot is one iteration of the reference loop: the policy before the update (mu, sigma),
the K samples the reference drew (as offsets `deltas` from mu_before, rounded to 7 digits; the
update stored is the reference's update() recomputed on mu_before + deltas) (numpy.random.multivariate_normal on its global MT19937 stream),
their costs, the temperature and ESS the reference chose, and the policy after its M-step. The
Rust test re-weights the same samples with gprl-control's rules and refits, and must land on the
same mean and covariance -- the E- and M-steps checked on the reference's actual trajectory,
independently of which random numbers either side draws.

Also recorded per snapshot: `alpha_bounded`, the temperature from a bounded search on
[1e-5, 500] (grid on log alpha + Brent refinement), to show where the reference's unbounded
Brent (SciPy 1.7 ignored `bounds`) and a bounded search agree.

Needs the untracked reference copies in tools/mcppi_ref/vendor/ (see README.md there).
Run: tools/.venv/bin/python tools/mcppi_ref/make_replay_fixture.py
"""
import json
import os
import sys

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import run_ref  # noqa: E402  (applies the NumPy 2 / SciPy shims and imports the reference)

algorithms, functions = run_ref.algorithms, run_ref.functions
OUT = os.path.join(HERE, "..", "..", "crates", "control", "tests", "fixtures", "mcppi_ref_replay.json")

SNAPSHOTS = {"Rosenbrock": [0, 15, 49], "Rastrigin": [20]}
METHODS = {
    "Rosenbrock": ["Cem", "Reps", "Lbps", "Essps", "Mppi", "Ais"],
    "Rastrigin": ["Cem", "Reps", "Lbps", "Essps"],
}
DIGITS = 7  # sample offsets are stored rounded; the reference update is recomputed on them


def norm(c):
    return (c - c.min()) / (c.max() - c.min() + np.finfo(np.float64).tiny)


def bounded_alpha(obj):
    lo, hi = 1e-5, 5e2
    grid = np.exp(np.linspace(np.log(lo), np.log(hi), 81))
    vals = [obj(a) for a in grid]
    i = int(np.argmin(vals))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, 80)]
    r = minimize_scalar(obj, method="bounded", bounds=(a, b), options={"xatol": 1e-10})
    return float(r.x) if r.fun <= vals[i] else float(grid[i])


def lbps_obj(ct, delta):
    lam = np.sqrt((1 - delta) / delta)

    def f(a):
        lw = -a * ct
        lnw = lw - logsumexp(lw)
        return float(np.exp(lnw) @ ct + lam / np.sqrt(np.exp(-logsumexp(2 * lnw))))

    return f


def essps_obj(ct, target):
    def f(a):
        lw = -a * ct
        lnw = lw - logsumexp(lw)
        return abs(float(np.exp(-logsumexp(2 * lnw))) - target)

    return f


def capture(alg_name, fn_name, seed, keep):
    args = dict(run_ref.DEFAULTS)
    np.random.seed(seed)
    solver = getattr(algorithms, alg_name)(**args)
    fn = getattr(functions, fn_name)(5)
    policy = run_ref.GaussianPolicy(
        mu=np.ones(5), sigma=0.5 * np.eye(5), sampler=run_ref.MonteCarlo(5), diagonal=alg_name == "Cem"
    )
    snaps = []
    before = {}

    # wrap the policy's update to see the state before and after each M-step
    orig = policy.weighted_update

    def wrapped(log_w, samples, update_covariance_in=True):
        before["mu"], before["sigma"] = policy.mu.copy(), policy.sigma.copy()
        return orig(log_w, samples, update_covariance_in=update_covariance_in)

    policy.weighted_update = wrapped

    def cb(i, f, actions, costs, pol):
        if i not in keep:
            return False
        # store the samples as mu_before + delta with delta rounded to DIGITS significant digits
        # (x = mu_before + delta is one IEEE addition, the same in Rust), then redo this
        # iteration's update with the reference's own update() on a fresh policy at the
        # pre-update state, so the stored result is exactly what the reference computes for
        # the stored samples
        mu_b = before["mu"]
        delta = np.array([[float(f"{v:.{DIGITS}g}") for v in row] for row in actions - mu_b[None, :]])
        x = mu_b[None, :] + delta
        c = fn(x)
        ref = run_ref.GaussianPolicy(
            mu=before["mu"].copy(), sigma=before["sigma"].copy(), sampler=None,
            diagonal=alg_name == "Cem",
        )
        twin = getattr(algorithms, alg_name)(**args)
        saved = type(solver).trace
        twin.reset(run_ref.GaussianPolicy(np.ones(5), np.eye(5), None))
        twin.update(c, x, ref)
        tr = twin.trace
        type(solver).trace = saved
        s = dict(
            iteration=i,
            mu_before=before["mu"].tolist(),
            sigma_before=before["sigma"].tolist(),
            deltas=delta.tolist(),
            ess=float(tr["ess"][-1]),
            mu_after=ref.mu.tolist(),
            sigma_after=ref.sigma.tolist(),
        )
        ct = norm(c)
        if "alpha" in tr:
            s["alpha"] = float(np.atleast_1d(tr["alpha"][-1])[0])
        if alg_name == "Lbps":
            s["alpha_bounded"] = bounded_alpha(lbps_obj(ct, args["delta"]))
        if alg_name == "Essps":
            s["alpha_bounded"] = bounded_alpha(essps_obj(ct, float(args["n_elites"])))
        snaps.append(s)
        return False

    with np.errstate(all="ignore"):
        solver(fn, policy, args["n_samples"], args["n_iter"], callback=cb, use_tqdm=False)
    return snaps


def main():
    out = dict(
        source="JoeMWatson/monte-carlo-posterior-policy-iteration@f25595fe run through "
        "tools/mcppi_ref/run_ref.py (np.random.seed(0); n_elites 10, alpha 0.9 for MPPI/AIS, "
        "epsilon 0.1, delta 0.5; GaussianPolicy(ones(5), 0.5 I), diagonal for Cem)",
        runs=[],
    )
    for fn_name, keep in SNAPSHOTS.items():
        for m in METHODS[fn_name]:
            out["runs"].append(
                dict(function=fn_name, method=m, seed=0, snapshots=capture(m, fn_name, 0, set(keep)))
            )
    with open(OUT, "w") as fh:
        json.dump(out, fh, separators=(",", ":"))
    print(f"wrote {OUT} ({os.path.getsize(OUT) / 1024:.0f} KiB)")
    for r in out["runs"]:
        for s in r["snapshots"]:
            if "alpha_bounded" in s:
                print(r["function"], r["method"], s["iteration"], "alpha brent", s["alpha"], "bounded", s["alpha_bounded"])


if __name__ == "__main__":
    main()
