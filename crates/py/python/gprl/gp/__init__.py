"""GP regression with scikit-learn's estimator API, fitted in Rust (needs scikit-learn).

- :class:`GaussianProcessRegressor`: exact GP (``fit``, ``predict(return_std, return_cov)``,
  ``sample_y``, ``log_marginal_likelihood``, ``get_params`` / ``set_params``, pickling).
- :class:`SVGPRegressor`, :class:`DeepGPRegressor`: the variational models, same API.
- :mod:`gprl.gp.kernels`: scikit-learn's kernel classes (``RBF``, ``Matern``, ``ConstantKernel``,
  ``WhiteKernel``, ``DotProduct``, ``ExpSineSquared`` / ``Periodic``) plus ``Linear``.
"""

from . import kernels
from ._exact import GaussianProcessRegressor
from ._variational import DeepGPRegressor, SVGPRegressor

__all__ = ["GaussianProcessRegressor", "SVGPRegressor", "DeepGPRegressor", "kernels"]
