#!/usr/bin/env python3
"""Reference fixture for the exact GP: scikit-learn GaussianProcessRegressor on diabetes.

Data: sklearn.datasets.load_diabetes, X (442 x 10) and y standardised (mean 0, population std 1).
Kernel: ConstantKernel * RBF(ARD, 10 lengthscales) + WhiteKernel, alpha = 0 (the WhiteKernel is
the Gaussian noise), hyperparameters by L-BFGS-B on the log marginal likelihood with
n_restarts_optimizer = 8.

Also writes sklearn's predictive mean and standard deviation (of y, noise included) at
`x_test`, the first 8 rows shifted by +0.25, at the optimised hyperparameters.

Writes crates/gp/tests/fixtures/exact_diabetes.json, read by crates/gp/tests/exact_sklearn.rs.
Run: tools/.venv/bin/python tools/gp_exact_fixture.py
     tools/.venv/bin/python tools/gp_exact_fixture.py --predictions-only   (recompute only the
     predictions from the hyperparameters already in the fixture; no optimisation)
"""
import json
import os
import sys

import numpy as np
import sklearn
from sklearn.datasets import load_diabetes
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "crates", "gp", "tests", "fixtures", "exact_diabetes.json")


def predictions(X, y, constant, lengthscales, noise):
    """sklearn's predictive mean / std of y at the fixed hyperparameters (optimizer=None)."""
    kernel = ConstantKernel(constant, "fixed") * RBF(np.array(lengthscales), "fixed") + WhiteKernel(noise, "fixed")
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=0.0, optimizer=None).fit(X, y)
    x_test = X[:8] + 0.25
    mean, std = gpr.predict(x_test, return_std=True)
    return x_test, mean, std


def predictions_only():
    with open(OUT) as f:
        out = json.load(f)
    X, y = np.array(out["x"]), np.array(out["y"])
    x_test, mean, std = predictions(X, y, out["constant_value"], out["lengthscales"], out["noise_level"])
    out["x_test"] = [[float(v) for v in row] for row in x_test]
    out["pred_mean"] = [float(v) for v in mean]
    out["pred_std"] = [float(v) for v in std]
    with open(OUT, "w") as f:
        json.dump(out, f)
    print(json.dumps({"pred_mean": out["pred_mean"], "pred_std": out["pred_std"]}, indent=1))


def main():
    X, y = load_diabetes(return_X_y=True)
    X = (X - X.mean(0)) / X.std(0)
    y = (y - y.mean()) / y.std()
    d = X.shape[1]
    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(np.ones(d), (1e-2, 1e4)) + WhiteKernel(1.0, (1e-6, 1e1))
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=0.0, n_restarts_optimizer=8, random_state=0)
    gpr.fit(X, y)
    k = gpr.kernel_
    constant = float(k.k1.k1.constant_value)
    lengthscales = [float(v) for v in np.atleast_1d(k.k1.k2.length_scale)]
    noise = float(k.k2.noise_level)
    lml = float(gpr.log_marginal_likelihood_value_)
    # also the MLL at the initial hyperparameters (all ones), a second point to compare against
    lml_init = float(gpr.log_marginal_likelihood(np.log(np.ones(d + 2))))
    x_test, mean, std = predictions(X, y, constant, lengthscales, noise)
    out = {
        "source": "tools/gp_exact_fixture.py",
        "sklearn_version": sklearn.__version__,
        "kernel": str(k),
        "constant_value": constant,
        "lengthscales": lengthscales,
        "noise_level": noise,
        "log_marginal_likelihood": lml,
        "log_marginal_likelihood_at_ones": lml_init,
        "x_test": [[float(v) for v in row] for row in x_test],
        "pred_mean": [float(v) for v in mean],
        "pred_std": [float(v) for v in std],
        "x": [[float(v) for v in row] for row in X],
        "y": [float(v) for v in y],
    }
    with open(OUT, "w") as f:
        json.dump(out, f)
    print(json.dumps({k_: v for k_, v in out.items() if k_ not in ("x", "y", "x_test")}, indent=1))


if __name__ == "__main__":
    if "--predictions-only" in sys.argv:
        predictions_only()
    else:
        main()
