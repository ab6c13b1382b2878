"""``SVGPRegressor`` and ``DeepGPRegressor``: gprl's variational GPs with scikit-learn's API."""

from __future__ import annotations

import json

import numpy as np

from .. import _gprl
from . import kernels as K
from ._base import _GprlRegressor


def _seed(random_state):
    if random_state is None:
        return 0
    if isinstance(random_state, (int, np.integer)) and not isinstance(random_state, bool):
        return int(random_state)
    raise ValueError(f"random_state must be an int or None, got {random_state!r}")


class SVGPRegressor(_GprlRegressor):
    """Sparse variational GP (Hensman et al. 2013), fitted by Adam on the ELBO in Rust.

    Args mirror ``gprl_gp::SvgpConfig``: ``num_inducing`` (capped at the number of samples),
    ``max_iter`` Adam steps, ``batch_size`` (0 = full batch), ``learning_rate``,
    ``init_noise``, ``kernel`` (a :mod:`gprl.gp.kernels` kernel; default scaled RBF with ARD,
    no WhiteKernel: the Gaussian likelihood carries the noise), ``normalize_y``, ``random_state``.
    ``predict(return_std=True)`` gives the latent ``f``'s std; ``predict_noisy=True`` adds the
    noise.
    """

    def __init__(self, kernel=None, *, num_inducing=128, max_iter=1000, batch_size=0,
                 learning_rate=0.01, init_noise=0.1, normalize_y=False, predict_noisy=False,
                 random_state=None):
        self.kernel = kernel
        self.num_inducing = num_inducing
        self.max_iter = max_iter
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.init_noise = init_noise
        self.normalize_y = normalize_y
        self.predict_noisy = predict_noisy
        self.random_state = random_state

    def _config(self, n, d):
        cfg = {"num_inducing": int(min(self.num_inducing, n)), "iters": int(self.max_iter),
               "batch_size": int(self.batch_size), "lr": float(self.learning_rate),
               "init_noise": float(self.init_noise), "seed": _seed(self.random_state)}
        if self.kernel is not None:
            spec, white = K.to_spec(self.kernel, d)
            if white is not None:
                raise ValueError("SVGPRegressor: the Gaussian likelihood is the noise; drop WhiteKernel")
            cfg["kernel"] = spec
        return cfg

    def fit(self, X, y):
        """Fit the variational posterior and hyperparameters on ``(X, y)``."""
        X, y = self._check_fit_data(X, y)
        yn = self._normalise(y, self.normalize_y)
        try:
            model, report = self._build(X, yn)
        except _gprl.GpFitError as e:
            raise ValueError(str(e)) from None
        self._model_ = model
        self.fit_report_ = json.loads(report)
        self.n_iter_ = max(int(self.fit_report_["iters"]), 1)
        self.hyperparameters_ = model.hyperparameters()
        return self

    def _build(self, X, y):
        return _gprl.RustGp.svgp(X, y, json.dumps(self._config(*X.shape)))

    def predict(self, X, return_std=False, return_cov=False):
        """Posterior mean at ``X`` (and std or covariance of ``f``; with ``predict_noisy`` of ``y``)."""
        extra = self.hyperparameters_.get("likelihood.variance", 0.0) if self.predict_noisy else 0.0
        return self._predict_common(X, return_std, return_cov, extra)


class DeepGPRegressor(SVGPRegressor):
    """Doubly stochastic deep GP (Salimbeni & Deisenroth 2017), in Rust: ``num_layers`` layers
    (the output one included) of ``hidden_units`` SVGP units; other arguments as
    :class:`SVGPRegressor` (its ``kernel`` is not used: every unit has a scaled RBF)."""

    def __init__(self, *, num_layers=2, hidden_units=5, num_inducing=64, num_samples=10,
                 max_iter=1000, batch_size=0, learning_rate=0.01, init_noise=0.1,
                 normalize_y=False, predict_noisy=False, random_state=None):
        self.num_layers = num_layers
        self.hidden_units = hidden_units
        self.num_inducing = num_inducing
        self.num_samples = num_samples
        self.max_iter = max_iter
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.init_noise = init_noise
        self.normalize_y = normalize_y
        self.predict_noisy = predict_noisy
        self.random_state = random_state

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # predictions average Monte Carlo draws propagated through the layers, drawn in row
        # order: a permuted or sliced X gets other draws (repeatable for the same X)
        tags.non_deterministic = True
        return tags

    def _build(self, X, y):
        cfg = {"num_layers": int(self.num_layers), "hidden_units": int(self.hidden_units),
               "num_inducing": int(min(self.num_inducing, len(X))),
               "num_samples": int(self.num_samples), "iters": int(self.max_iter),
               "batch_size": int(self.batch_size), "lr": float(self.learning_rate),
               "init_noise": float(self.init_noise), "seed": _seed(self.random_state)}
        return _gprl.RustGp.dgp(X, y, json.dumps(cfg))
