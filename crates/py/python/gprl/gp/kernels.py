"""Kernels with scikit-learn's names and classes, translated to gprl's Rust kernels.

These *are* scikit-learn's kernel classes (``RBF``, ``Matern``, ``ConstantKernel``,
``WhiteKernel``, ``DotProduct``, ``ExpSineSquared``, sums and products with ``+`` / ``*``), so
``get_params``, ``theta``, cloning and ``k(X, Y)`` in NumPy behave as scikit-learn users know;
:class:`Linear` (``σ² x·x'``) and :data:`Periodic` (= ``ExpSineSquared``) are added. gprl's
estimators translate the tree into gprl's ``KernelSpec`` (:func:`to_spec`) and the fitted values
back (:func:`from_spec`).

Mapping (sklearn → gprl): ``RBF`` → squared exponential (ARD: an isotropic length scale becomes
one per input, equal at the start but learned separately), ``Matern(nu=0.5|1.5|2.5)`` →
Matérn 1/2, 3/2, 5/2, ``ConstantKernel(c) * k`` → ``Scale(c, k)``, a lone ``ConstantKernel`` →
``Constant``, ``DotProduct(σ0)`` → ``Constant(σ0²) + Linear(1)`` (whose variance is learned too),
``ExpSineSquared(l, p)`` → GPflow's periodic kernel with lengthscale ``l / 2`` (the same
function), ``WhiteKernel`` in the top-level sum → the Gaussian likelihood's noise.
"""

from __future__ import annotations

import numpy as np
from sklearn.gaussian_process.kernels import (
    RBF,
    ConstantKernel,
    DotProduct,
    ExpSineSquared,
    Hyperparameter,
    Kernel,
    Matern,
    NormalizedKernelMixin,
    Product,
    StationaryKernelMixin,
    Sum,
    WhiteKernel,
)

__all__ = [
    "RBF", "Matern", "ConstantKernel", "WhiteKernel", "DotProduct", "ExpSineSquared",
    "Periodic", "Linear", "Sum", "Product", "Kernel", "to_spec", "from_spec",
]

Periodic = ExpSineSquared
"""gprl's name for ``ExpSineSquared``."""

del NormalizedKernelMixin, StationaryKernelMixin


class Linear(Kernel):
    """``k(x, x') = variance · x·x'`` (gprl's linear kernel; ``DotProduct`` adds ``σ0²``)."""

    def __init__(self, variance=1.0, variance_bounds=(1e-5, 1e5)):
        self.variance = variance
        self.variance_bounds = variance_bounds

    @property
    def hyperparameter_variance(self):
        return Hyperparameter("variance", "numeric", self.variance_bounds)

    def __call__(self, X, Y=None, eval_gradient=False):
        X = np.atleast_2d(X)
        K = self.variance * (X @ (X if Y is None else np.atleast_2d(Y)).T)
        if eval_gradient:
            if Y is not None:
                raise ValueError("gradient can only be evaluated when Y is None")
            return K, K[:, :, None]
        return K

    def diag(self, X):
        return self.variance * np.einsum("ij,ij->i", X, X)

    def is_stationary(self):
        return False

    def __repr__(self):
        return f"Linear(variance={self.variance:.3g})"


def _ls(k, d):
    ls = np.atleast_1d(np.asarray(k.length_scale, dtype=float))
    if ls.size == 1:
        return [float(ls[0])] * d
    if ls.size != d:
        raise ValueError(f"{type(k).__name__}: {ls.size} length scales for {d} input columns")
    return [float(v) for v in ls]


_MATERN = {0.5: "Matern12", 1.5: "Matern32", 2.5: "Matern52"}


def _atom(k, d):
    if isinstance(k, RBF) and not isinstance(k, Matern):
        return {"type": "SquaredExponential", "lengthscales": _ls(k, d)}
    if isinstance(k, Matern):
        kind = _MATERN.get(float(k.nu))
        if kind is None:
            raise ValueError(f"Matern(nu={k.nu}): gprl has nu = 0.5, 1.5, 2.5")
        return {"type": kind, "lengthscales": _ls(k, d)}
    if isinstance(k, ConstantKernel):
        return {"type": "Constant", "variance": float(k.constant_value)}
    if isinstance(k, Linear):
        return {"type": "Linear", "variance": float(k.variance)}
    if isinstance(k, DotProduct):
        return {"type": "Sum", "kernels": [
            {"type": "Constant", "variance": float(k.sigma_0) ** 2},
            {"type": "Linear", "variance": 1.0},
        ]}
    if isinstance(k, ExpSineSquared):
        return {"type": "Periodic", "lengthscales": [float(k.length_scale) / 2.0] * d,
                "period": float(k.periodicity)}
    if isinstance(k, Sum):
        return {"type": "Sum", "kernels": [_atom(k.k1, d), _atom(k.k2, d)]}
    if isinstance(k, Product):
        if isinstance(k.k1, ConstantKernel):
            return {"type": "Scale", "variance": float(k.k1.constant_value), "inner": _atom(k.k2, d)}
        if isinstance(k.k2, ConstantKernel):
            return {"type": "Scale", "variance": float(k.k2.constant_value), "inner": _atom(k.k1, d)}
        return {"type": "Product", "kernels": [_atom(k.k1, d), _atom(k.k2, d)]}
    if isinstance(k, WhiteKernel):
        raise ValueError("WhiteKernel is supported only as a term of the top-level sum (the noise)")
    raise ValueError(f"kernel {type(k).__name__} has no gprl counterpart")


def _split_white(k):
    """(kernel without WhiteKernel terms of the top-level sum, total white noise or None)."""
    if isinstance(k, WhiteKernel):
        return None, float(k.noise_level)
    if isinstance(k, Sum):
        a, na = _split_white(k.k1)
        b, nb = _split_white(k.k2)
        noise = None if na is None and nb is None else (na or 0.0) + (nb or 0.0)
        if a is None:
            return b, noise
        if b is None:
            return a, noise
        return Sum(a, b), noise
    return k, None


def to_spec(kernel, n_features):
    """``(KernelSpec dict, white noise or None)`` of a scikit-learn kernel tree."""
    k, noise = _split_white(kernel)
    if k is None:
        raise ValueError("the kernel has no part other than WhiteKernel")
    return _atom(k, n_features), noise


def _walk(spec):
    yield spec
    t = spec["type"]
    if t in ("Sum", "Product"):
        for s in spec["kernels"]:
            yield from _walk(s)
    elif t == "Scale":
        yield from _walk(spec["inner"])


def from_spec(kernel, spec, noise=None):
    """A copy of ``kernel`` with the values of a fitted gprl ``spec`` (same structure as
    :func:`to_spec` made) and, for a WhiteKernel, the fitted ``noise``."""
    from sklearn.base import clone

    new = clone(kernel)
    k, _ = _split_white(new)
    _assign(k, spec)
    whites = [w for w in _whites(new)]
    if whites and noise is not None:
        whites[0].noise_level = float(max(noise, 0.0))
        for w in whites[1:]:
            w.noise_level = 0.0
    return new


def _whites(k):
    if isinstance(k, WhiteKernel):
        yield k
    elif isinstance(k, Sum):
        yield from _whites(k.k1)
        yield from _whites(k.k2)


def _set_ls(k, ls):
    if np.ndim(k.length_scale) == 0:
        k.length_scale = float(np.mean(ls))
    else:
        k.length_scale = np.asarray(ls, dtype=float)


def _assign(k, s):
    t = s["type"]
    if isinstance(k, (RBF, Matern)):
        _set_ls(k, s["lengthscales"])
    elif isinstance(k, ConstantKernel):
        k.constant_value = float(s["variance"])
    elif isinstance(k, Linear):
        k.variance = float(s["variance"])
    elif isinstance(k, DotProduct):
        k.sigma_0 = float(np.sqrt(s["kernels"][0]["variance"]))
    elif isinstance(k, ExpSineSquared):
        k.length_scale = 2.0 * float(np.mean(s["lengthscales"]))
        k.periodicity = float(s["period"])
    elif isinstance(k, Sum):
        if t == "Sum":
            _assign(k.k1, s["kernels"][0])
            _assign(k.k2, s["kernels"][1])
    elif isinstance(k, Product):
        if t == "Scale":
            c, inner = (k.k1, k.k2) if isinstance(k.k1, ConstantKernel) else (k.k2, k.k1)
            c.constant_value = float(s["variance"])
            _assign(inner, s["inner"])
        else:
            _assign(k.k1, s["kernels"][0])
            _assign(k.k2, s["kernels"][1])
