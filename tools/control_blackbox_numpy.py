#!/usr/bin/env python3
"""Independent NumPy/SciPy re-implementation of the CoRL 2022 black-box runs (the formulas of
`ppi/algorithms.py` and `ppi/policies.py::m_projection` as described in
docs/specification.md, "Monte Carlo posterior policy iteration"), to cross-check gprl-control's medians.

Setting: d = 5, K = 100, 50 iterations, start N(1, 0.5 I), seeds 0..4, 10 elites, REPS eps = 0.1,
LBPS delta = 0.5, ESSPS target ESS = 10; CEM diagonal, others full covariance. Final cost =
f(mean) after the last iteration. `--scipy-brent` uses minimize_scalar(method="brent") with the
bounds ignored, as the original did; the default is a bounded search.

`--rng legacy` draws the samples exactly as the reference does (np.random.seed(seed), then the
global numpy.random.multivariate_normal): with `--rng legacy --scipy-brent` this script reproduces
the reference code's per-seed final costs (tools/mcppi_ref/run_ref.py) to the printed digits on
Rosenbrock for CEM, REPS, LBPS and ESSPS -- the updates are the same, only the random stream
differs from the default PCG64 one. `--seeds N` runs seeds 0..N-1 (the seed-to-seed spread is
large: see docs/design/blackbox.md).

Run: tools/.venv/bin/python tools/control_blackbox_numpy.py [--scipy-brent] [--rng legacy] [--seeds N]
"""
import argparse
import json

import numpy as np
from scipy.optimize import minimize, minimize_scalar
from scipy.special import logsumexp

LO, HI = 1e-5, 500.0


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=-1)


def rastrigin(x):
    return 10.0 * x.shape[1] + np.sum(x**2 - 10.0 * np.cos(2 * np.pi * x), axis=-1)


def norm(c):
    return (c - c.min()) / (c.max() - c.min() + np.finfo(float).tiny)


def ess_of(logw):
    lnw = logw - logsumexp(logw)
    return np.exp(-logsumexp(2 * lnw))


def scalar_min(f, brent):
    if brent:
        # the original passed bounds=(1e-5, 500) with method="brent"; its SciPy ignored them
        return float(minimize_scalar(f, method="brent", options={"maxiter": 5000}).x)
    # bounded: grid on log alpha then bounded refinement
    grid = np.exp(np.linspace(np.log(LO), np.log(HI), 41))
    i = int(np.argmin([f(a) for a in grid]))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, 40)]
    return float(minimize_scalar(f, method="bounded", bounds=(a, b)).x)


def log_weights(method, c, brent):
    if method == "cem":
        lw = -1e12 * np.ones_like(c)
        lw[np.argsort(c)[:10]] = 0.0
        return lw
    ct = norm(c)
    if method == "reps":
        eps = 0.1

        def dual(a):
            a = float(np.atleast_1d(a)[0])
            return eps / a + (logsumexp(-a * ct) - np.log(len(ct))) / a

        a = float(minimize(dual, x0=np.array([1.0]), method="L-BFGS-B", bounds=((LO, HI),)).x[0])
        return -a * ct
    if method == "lbps":
        lam = np.sqrt((1 - 0.5) / 0.5)

        def bound(a):
            lw = -a * ct
            lnw = lw - logsumexp(lw)
            return float(np.exp(lnw) @ ct + lam / np.sqrt(ess_of(lw)))

        return -scalar_min(bound, brent) * ct
    if method == "essps":
        return -scalar_min(lambda a: abs(ess_of(-a * ct) - 10.0), brent) * ct
    raise ValueError(method)


def run(f, method, seed, brent, rng_kind="pcg64"):
    if rng_kind == "legacy":
        # the reference's stream: np.random.seed(seed) + the global numpy.random.multivariate_normal
        np.random.seed(seed)
        draw = np.random.multivariate_normal
    else:
        draw = np.random.default_rng(seed).multivariate_normal
    d = 5
    mu, sigma = np.ones(d), 0.5 * np.eye(d)
    for _ in range(50):
        x = draw(mu, sigma, size=(100,))
        c = f(x)
        lw = log_weights(method, c, brent)
        w = np.exp(lw - logsumexp(lw))
        mu_new = w @ x
        diff = x - mu_new
        s = np.einsum("b,bi,bj->ij", w, diff, diff)
        s = 0.5 * (s + s.T)
        if method == "cem":
            s = np.diag(np.diag(s))
        mu = mu_new
        try:
            np.linalg.cholesky(s)
            sigma = s
        except np.linalg.LinAlgError:
            sigma = sigma + 1e-6 * np.eye(d)
    return float(f(mu[None, :])[0])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scipy-brent", action="store_true")
    ap.add_argument("--rng", choices=["pcg64", "legacy"], default="pcg64")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", default=None, help="also write the JSON here")
    args = ap.parse_args()
    out = {}
    for name, f in [("rosenbrock", rosenbrock), ("rastrigin", rastrigin)]:
        for m in ["lbps", "reps", "essps", "cem"]:
            with np.errstate(all="ignore"):
                finals = [run(f, m, s, args.scipy_brent, args.rng) for s in range(args.seeds)]
            out[f"{name}/{m}"] = {"median": float(np.median(finals)), "finals": finals}
            shown = np.round(finals[:10], 4).tolist()
            print(f"{name:10s} {m:6s} median {np.median(finals):.4f}  {shown}", flush=True)
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(out, fh)
    else:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
