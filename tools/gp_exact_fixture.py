#!/usr/bin/env python3
"""Reference fixture for the exact GP: scikit-learn GaussianProcessRegressor on diabetes.

Data: sklearn.datasets.load_diabetes, X (442 x 10) and y standardised (mean 0, population std 1).
Kernel: ConstantKernel * RBF(ARD, 10 lengthscales) + WhiteKernel, alpha = 0 (the WhiteKernel is
the Gaussian noise), hyperparameters by L-BFGS-B on the log marginal likelihood with
n_restarts_optimizer = 8.

Writes crates/gp/tests/fixtures/exact_diabetes.json, read by crates/gp/tests/exact_sklearn.rs.
Run: tools/.venv/bin/python tools/gp_exact_fixture.py
"""
import json
import os

import numpy as np
import sklearn
from sklearn.datasets import load_diabetes
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "crates", "gp", "tests", "fixtures", "exact_diabetes.json")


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
    out = {
        "source": "tools/gp_exact_fixture.py",
        "sklearn_version": sklearn.__version__,
        "kernel": str(k),
        "constant_value": constant,
        "lengthscales": lengthscales,
        "noise_level": noise,
        "log_marginal_likelihood": lml,
        "log_marginal_likelihood_at_ones": lml_init,
        "x": [[float(v) for v in row] for row in X],
        "y": [float(v) for v in y],
    }
    with open(OUT, "w") as f:
        json.dump(out, f)
    print(json.dumps({k_: v for k_, v in out.items() if k_ not in ("x", "y")}, indent=1))


if __name__ == "__main__":
    main()
