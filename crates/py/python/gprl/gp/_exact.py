"""``GaussianProcessRegressor``: an exact GP with scikit-learn's API, fitted in Rust."""

from __future__ import annotations

import json
import warnings

import numpy as np
from sklearn.base import clone

from .. import _gprl
from . import kernels as K
from ._base import _GprlRegressor


class GaussianProcessRegressor(_GprlRegressor):
    """Exact GP regression (scikit-learn's ``GaussianProcessRegressor`` API), in Rust.

    Args:
        kernel: a kernel of :mod:`gprl.gp.kernels` (scikit-learn's kernel classes); default
            ``ConstantKernel(1.0) * RBF(1.0)`` — learned, where scikit-learn's default is fixed.
        alpha: value added to the kernel diagonal (fixed), as scikit-learn's ``alpha``; a
            ``WhiteKernel`` term of the top-level sum adds learned noise on top.
        optimizer: ``"lbfgs"`` (gprl's L-BFGS on the log marginal likelihood, softplus
            parameters), ``"adam"``, or ``None`` (keep the kernel's values).
        n_restarts_optimizer: extra runs from perturbed starts (best kept), as scikit-learn.
        normalize_y: standardise ``y`` before fitting, as scikit-learn.
        max_iter: optimiser iterations (L-BFGS) or steps (Adam).
        random_state: seed of the restart perturbations (int or None → 0).

    Attributes after ``fit``: ``kernel_`` (the fitted kernel, scikit-learn classes),
    ``log_marginal_likelihood_value_``, ``fit_report_`` (dict), ``n_iter_``, ``X_train_``, ``y_train_``,
    ``n_features_in_``.
    """

    def __init__(self, kernel=None, *, alpha=1e-10, optimizer="lbfgs", n_restarts_optimizer=0,
                 normalize_y=False, max_iter=200, random_state=None):
        self.kernel = kernel
        self.alpha = alpha
        self.optimizer = optimizer
        self.n_restarts_optimizer = n_restarts_optimizer
        self.normalize_y = normalize_y
        self.max_iter = max_iter
        self.random_state = random_state

    def _kernel(self):
        if self.kernel is None:
            return K.ConstantKernel(1.0) * K.RBF(1.0)
        return clone(self.kernel)

    def _spec(self, kernel, d):
        alpha = float(self.alpha)
        if not (np.isfinite(alpha) and alpha >= 0):
            raise ValueError(f"alpha must be a non-negative number, got {self.alpha!r}")
        spec, white = K.to_spec(kernel, d)
        if white is None:
            lik = {"type": "Gaussian", "variance": max(alpha, 1e-300), "lower_bound": 0.0,
                   "trainable": False}
        else:
            lik = {"type": "Gaussian", "variance": alpha + white, "lower_bound": alpha,
                   "trainable": self.optimizer is not None and not _white_fixed(kernel)}
        return {"kernel": spec, "mean": {"type": "Zero"}, "likelihood": lik}, white is not None

    def _config(self):
        if self.optimizer not in ("lbfgs", "adam", None):
            raise ValueError(f"optimizer must be 'lbfgs', 'adam' or None, got {self.optimizer!r}")
        if self.optimizer is None:
            return None
        seed = self.random_state if isinstance(self.random_state, (int, np.integer)) else 0
        return {"optimizer": self.optimizer, "iters": int(self.max_iter),
                "restarts": int(self.n_restarts_optimizer), "seed": int(seed)}

    def fit(self, X, y):
        """Fit the hyperparameters (unless ``optimizer=None``) and condition on ``(X, y)``."""
        X, y = self._check_fit_data(X, y)
        yn = self._normalise(y, self.normalize_y)
        kernel = self._kernel()
        if _has_fixed(kernel):
            warnings.warn("gprl learns every kernel hyperparameter: 'fixed' bounds are ignored")
        spec, has_white = self._spec(kernel, X.shape[1])
        cfg = self._config()
        try:
            model, report = _gprl.RustGp.exact(
                X, yn, json.dumps(spec), None if cfg is None else json.dumps(cfg))
        except _gprl.GpFitError as e:
            raise ValueError(str(e)) from None
        self._model_ = model
        self._has_white = has_white
        fitted = json.loads(model.spec_json())
        noise = fitted["likelihood"]["variance"] - float(self.alpha) if has_white else None
        self.kernel_ = K.from_spec(kernel, fitted["kernel"], noise)
        self.fit_report_ = json.loads(report)
        self.n_iter_ = 0 if self.fit_report_ is None else max(int(self.fit_report_["iters"]), 1)
        self.log_marginal_likelihood_value_ = model.log_marginal_likelihood()
        self.X_train_, self.y_train_ = X, y
        return self

    def _extra_var(self):
        # scikit-learn's predictive (co)variance includes a WhiteKernel's noise, not alpha
        if not self._has_white:
            return 0.0
        return max(json.loads(self._model_.spec_json())["likelihood"]["variance"]
                   - float(self.alpha), 0.0)

    def predict(self, X, return_std=False, return_cov=False):
        """Posterior mean at ``X``; with ``return_std`` / ``return_cov`` also its std / covariance
        (including a WhiteKernel's noise, as scikit-learn)."""
        if not hasattr(self, "_model_"):
            # scikit-learn predicts from the prior when unfitted; gprl asks for fit first
            from sklearn.exceptions import NotFittedError
            raise NotFittedError("This GaussianProcessRegressor instance is not fitted yet; call fit first.")
        return self._predict_common(X, return_std, return_cov, self._extra_var())

    def log_marginal_likelihood(self, theta=None, eval_gradient=False, clone_kernel=True):
        """The log marginal likelihood at the fitted hyperparameters, or at ``theta``
        (log-transformed, scikit-learn's ``kernel_.theta`` layout). No gradient."""
        if eval_gradient:
            raise NotImplementedError("gprl returns the log marginal likelihood without its gradient")
        if not hasattr(self, "_model_"):
            from sklearn.exceptions import NotFittedError
            raise NotFittedError("call fit first")
        if theta is None:
            return self.log_marginal_likelihood_value_
        kernel = self.kernel_.clone_with_theta(np.asarray(theta, dtype=float))
        spec, _ = self._spec(kernel, self.X_train_.shape[1])
        yn = (self.y_train_ - self._y_train_mean) / self._y_train_std
        model, _ = _gprl.RustGp.exact(self.X_train_, yn, json.dumps(spec), None)
        return model.log_marginal_likelihood()


def _white_fixed(kernel):
    return any(w.hyperparameter_noise_level.fixed for w in K._whites(kernel))


def _has_fixed(kernel):
    return any(h.fixed for h in kernel.hyperparameters if h.name.split("__")[-1] != "noise_level")
