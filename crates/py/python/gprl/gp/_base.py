"""What the three estimators share: input checks, pickling, the Rust model handle."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from .. import _gprl


class _GprlRegressor(RegressorMixin, BaseEstimator):
    """Base class: ``fit`` stores ``self._model_`` (a ``gprl._gprl.RustGp``)."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.single_output = True
        tags.target_tags.multi_output = False
        tags.input_tags.sparse = False
        return tags

    def _check_fit_data(self, X, y):
        X, y = validate_data(self, X, y, dtype=np.float64, y_numeric=True, multi_output=False)
        X = np.ascontiguousarray(X, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        return X, y

    def _check_X(self, X):
        check_is_fitted(self, "_model_")
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return np.ascontiguousarray(X, dtype=np.float64)

    def _y_scale(self):
        return getattr(self, "_y_train_mean", 0.0), getattr(self, "_y_train_std", 1.0)

    def _normalise(self, y, normalize):
        if normalize:
            self._y_train_mean = float(np.mean(y))
            std = float(np.std(y))
            self._y_train_std = std if std > 0 else 1.0
            return (y - self._y_train_mean) / self._y_train_std
        self._y_train_mean, self._y_train_std = 0.0, 1.0
        return y

    # --- pickling: the Rust model travels as its JSON (a bitwise reload) ---
    def __getstate__(self):
        state = self.__dict__.copy()
        model = state.pop("_model_", None)
        if model is not None:
            state["_model_json_"] = model.to_json()
        return state

    def __setstate__(self, state):
        text = state.pop("_model_json_", None)
        self.__dict__.update(state)
        if text is not None:
            self._model_ = _gprl.RustGp.from_json(text)

    def _predict_common(self, X, return_std, return_cov, extra_var):
        if return_std and return_cov:
            raise RuntimeError("at most one of return_std or return_cov can be requested")
        X = self._check_X(X)
        m, s = self._y_scale()
        if return_cov:
            mean, cov = self._model_.predict_full_cov(X)
            cov = cov + extra_var * np.eye(len(X))
            return mean * s + m, cov * s**2
        mean, var = self._model_.predict(X, False)
        if return_std:
            return mean * s + m, np.sqrt(np.maximum(var + extra_var, 0.0)) * s
        return mean * s + m

    def sample_y(self, X, n_samples=1, random_state=0):
        """Joint draws of the latent function at ``X``: ``(n_samples_X, n_samples)`` (scikit-learn's
        layout). ``random_state`` is an int seed (gprl's ChaCha8 stream, not NumPy's)."""
        X = self._check_X(X)
        if random_state is None:
            seed = 0
        elif isinstance(random_state, (int, np.integer)):
            seed = int(random_state)
        else:  # a RandomState / Generator: draw the seed from it
            seed = int(np.random.default_rng(random_state.randint(2**31)).integers(2**63)) \
                if hasattr(random_state, "randint") else int(random_state.integers(2**63))
        m, s = self._y_scale()
        draws = self._model_.sample_f(X, int(n_samples), seed)
        return draws.T * s + m
