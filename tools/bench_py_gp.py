"""Exact GP fit + predict through Python: gprl.gp vs scikit-learn, side by side, n = 500, 2000.

Data: ``load_diabetes``'s 10 standardised features, rows resampled with noise to n (the set has
442); kernel ``C * RBF(ARD) + White``, ``normalize_y=True``, the same start for both; each
optimiser to its own convergence (scikit-learn's L-BFGS-B on log parameters, gprl's L-BFGS on
softplus parameters). Predict at 1000 points with ``return_std``. Prints wall times, their ratio,
and the two log marginal likelihoods. ``--max-iter K`` caps both optimisers at K iterations
(scikit-learn through an ``optimizer`` callable running scipy's L-BFGS-B with ``maxiter=K``), for
sizes where scikit-learn's fit to convergence takes too long to wait for.

    python tools/bench_py_gp.py [--sizes 500,2000] [--max-iter 0]
"""

import argparse
import json
import subprocess
import time

import numpy as np
import scipy.optimize
from sklearn.datasets import load_diabetes
from sklearn.gaussian_process import GaussianProcessRegressor as SkGPR

from gprl.gp import GaussianProcessRegressor
from gprl.gp import kernels as K


def data(n, seed=0):
    X, y = load_diabetes(return_X_y=True)
    X = (X - X.mean(0)) / X.std(0)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(X), n)
    return X[idx] + 0.05 * rng.standard_normal((n, X.shape[1])), y[idx] + rng.standard_normal(n)


def kernel(d):
    return K.ConstantKernel(1.0) * K.RBF(np.ones(d)) + K.WhiteKernel(1.0)


def timed(make, X, y, Xs):
    t0 = time.perf_counter()
    m = make().fit(X, y)
    t1 = time.perf_counter()
    m.predict(Xs, return_std=True)
    t2 = time.perf_counter()
    return m, t1 - t0, t2 - t1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="500,2000")
    ap.add_argument("--max-iter", type=int, default=0, help="cap both optimisers (0: none)")
    args = ap.parse_args()
    sk_opt, gp_iter = "fmin_l_bfgs_b", 200
    if args.max_iter > 0:
        def sk_opt(obj, theta0, bounds):
            r = scipy.optimize.minimize(obj, theta0, method="L-BFGS-B", jac=True, bounds=bounds,
                                        options={"maxiter": args.max_iter})
            return r.x, r.fun
        gp_iter = args.max_iter
    cpu = next((l.split(":", 1)[1].strip() for l in subprocess.run(
        ["lscpu"], capture_output=True, text=True).stdout.splitlines()
        if l.startswith("Model name")), "?")
    rows = []
    print(f"cpu: {cpu}; max_iter: {args.max_iter or 'to convergence'}", flush=True)
    for n in map(int, args.sizes.split(",")):
        X, y = data(n)
        Xs, _ = data(1000, seed=1)
        sk, sk_fit, sk_pred = timed(lambda: SkGPR(kernel(10), normalize_y=True, optimizer=sk_opt), X, y, Xs)
        gp, gp_fit, gp_pred = timed(lambda: GaussianProcessRegressor(kernel(10), normalize_y=True, max_iter=gp_iter), X, y, Xs)
        row = {"n": n, "sklearn_fit_s": sk_fit, "sklearn_predict_s": sk_pred,
               "gprl_fit_s": gp_fit, "gprl_predict_s": gp_pred,
               "speedup_fit_predict": (sk_fit + sk_pred) / (gp_fit + gp_pred),
               "sklearn_lml": sk.log_marginal_likelihood_value_,
               "gprl_lml": gp.log_marginal_likelihood_value_,
               "gprl_iters": gp.fit_report_["iters"]}
        rows.append(row)
        print(f"n={n}: sklearn fit {sk_fit:.2f} s + predict {sk_pred:.3f} s | gprl fit {gp_fit:.2f} s + "
              f"predict {gp_pred:.3f} s | {row['speedup_fit_predict']:.2f}x | LML sklearn "
              f"{row['sklearn_lml']:.4f} gprl {row['gprl_lml']:.4f}", flush=True)
    print(json.dumps({"cpu": cpu, "max_iter": args.max_iter, "rows": rows}))


if __name__ == "__main__":
    main()
