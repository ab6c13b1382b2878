"""gprl.gp: scikit-learn's estimator API, checked against scikit-learn's GaussianProcessRegressor."""

import pickle

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn")
from sklearn.datasets import load_diabetes  # noqa: E402
from sklearn.gaussian_process import GaussianProcessRegressor as SkGPR  # noqa: E402
from sklearn.gaussian_process import kernels as SK  # noqa: E402
from sklearn.utils.estimator_checks import check_estimator  # noqa: E402

from gprl.gp import DeepGPRegressor, GaussianProcessRegressor, SVGPRegressor  # noqa: E402
from gprl.gp import kernels as K  # noqa: E402


def diabetes_kernel(d):
    return K.ConstantKernel(1.0) * K.RBF(np.ones(d)) + K.WhiteKernel(1.0)


@pytest.fixture(scope="module")
def diabetes():
    X, y = load_diabetes(return_X_y=True)
    X = (X - X.mean(0)) / X.std(0)
    return X, y


@pytest.fixture(scope="module")
def sk_fitted(diabetes):
    X, y = diabetes
    sk = SkGPR(diabetes_kernel(X.shape[1]), normalize_y=True, random_state=0).fit(X, y)
    return sk


def test_at_sklearns_hyperparameters_lml_and_predictions_agree(diabetes, sk_fitted):
    X, y = diabetes
    ours = GaussianProcessRegressor(sk_fitted.kernel_, normalize_y=True, optimizer=None).fit(X, y)
    lml_sk = sk_fitted.log_marginal_likelihood_value_
    assert abs(ours.log_marginal_likelihood_value_ - lml_sk) <= 1e-6 * abs(lml_sk)
    Xs = X[:50] + 0.1
    m1, s1 = sk_fitted.predict(Xs, return_std=True)
    m2, s2 = ours.predict(Xs, return_std=True)
    np.testing.assert_allclose(m2, m1, rtol=1e-6, atol=1e-6 * np.abs(m1).max())
    np.testing.assert_allclose(s2, s1, rtol=1e-6)
    _, c1 = sk_fitted.predict(Xs[:10], return_cov=True)
    _, c2 = ours.predict(Xs[:10], return_cov=True)
    np.testing.assert_allclose(c2, c1, rtol=1e-6, atol=1e-6 * np.abs(c1).max())
    # log_marginal_likelihood(theta) at sklearn's theta
    theta = sk_fitted.kernel_.theta
    assert abs(ours.log_marginal_likelihood(theta) - lml_sk) <= 1e-6 * abs(lml_sk)


def test_same_start_same_optimum(diabetes, sk_fitted):
    X, y = diabetes
    ours = GaussianProcessRegressor(diabetes_kernel(X.shape[1]), normalize_y=True).fit(X, y)
    lml_sk = sk_fitted.log_marginal_likelihood_value_
    assert abs(ours.log_marginal_likelihood_value_ - lml_sk) <= 5e-3 * abs(lml_sk), (
        ours.log_marginal_likelihood_value_, lml_sk)
    # the fitted kernel is scikit-learn's class with gprl's values
    assert isinstance(ours.kernel_, SK.Sum)
    assert abs(ours.log_marginal_likelihood(ours.kernel_.theta)
               - ours.log_marginal_likelihood_value_) < 1e-6 * abs(lml_sk)


def test_api_surface():
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (40, 1))
    y = np.sin(X[:, 0]) + 0.05 * rng.standard_normal(40)
    k = K.ConstantKernel() * K.Matern(length_scale=1.0, nu=2.5) + K.WhiteKernel(0.1)
    gp = GaussianProcessRegressor(k).fit(X, y)
    assert gp.score(X, y) > 0.95
    Xs = np.linspace(-3, 3, 7)[:, None]
    m, s = gp.predict(Xs, return_std=True)
    m2, c = gp.predict(Xs, return_cov=True)
    np.testing.assert_allclose(m, m2)
    np.testing.assert_allclose(np.sqrt(np.diag(c)), s, rtol=1e-8)
    draws = gp.sample_y(Xs, n_samples=5, random_state=1)
    assert draws.shape == (7, 5)
    assert np.array_equal(draws, gp.sample_y(Xs, n_samples=5, random_state=1))
    back = pickle.loads(pickle.dumps(gp))
    assert np.array_equal(back.predict(Xs), gp.predict(Xs))
    p = gp.get_params()
    assert "kernel__k1__k2__nu" in p
    gp.set_params(alpha=1e-8)
    assert gp.alpha == 1e-8
    for kern in [K.Linear() + K.WhiteKernel(), K.DotProduct() + K.WhiteKernel(),
                 K.ExpSineSquared(1.0, 3.0) + K.WhiteKernel(), K.RBF() * K.Periodic() + K.WhiteKernel()]:
        GaussianProcessRegressor(kern).fit(X, y).predict(Xs)
    with pytest.raises(ValueError):
        GaussianProcessRegressor(K.Matern(nu=0.7)).fit(X, y)
    with pytest.raises(ValueError):
        gp.predict(np.ones((2, 3)))
    with pytest.raises(ValueError):
        GaussianProcessRegressor().fit(X, np.full(40, np.nan))


def test_periodic_kernel_matches_sklearns_function():
    rng = np.random.default_rng(1)
    X = rng.uniform(0, 5, (30, 1))
    y = np.sin(2 * X[:, 0]) + 0.1 * rng.standard_normal(30)
    k = K.ExpSineSquared(0.8, 2.5) + K.WhiteKernel(0.1)
    sk = SkGPR(k, optimizer=None).fit(X, y)
    ours = GaussianProcessRegressor(k, optimizer=None).fit(X, y)
    assert abs(sk.log_marginal_likelihood_value_ - ours.log_marginal_likelihood_value_) < 1e-8


def test_variational_models_fit_and_pickle():
    rng = np.random.default_rng(0)
    X = rng.uniform(-3, 3, (200, 1))
    y = np.sin(X[:, 0]) + 0.1 * rng.standard_normal(200)
    for est in [SVGPRegressor(num_inducing=16, max_iter=300, learning_rate=0.05),
                DeepGPRegressor(num_layers=2, hidden_units=2, num_inducing=16, max_iter=200,
                                learning_rate=0.05)]:
        est.fit(X, y)
        assert est.score(X, y) > 0.8, type(est).__name__
        m, s = est.predict(X[:5], return_std=True)
        assert (s > 0).all()
        back = pickle.loads(pickle.dumps(est))
        assert np.array_equal(back.predict(X[:5]), m)


@pytest.mark.parametrize("est", [
    GaussianProcessRegressor(),
    SVGPRegressor(num_inducing=16, max_iter=300, learning_rate=0.05),
    DeepGPRegressor(num_layers=2, hidden_units=2, num_inducing=16, max_iter=200, num_samples=2,
                    learning_rate=0.05),
], ids=["exact", "svgp", "dgp"])
def test_check_estimator(est):
    check_estimator(est)
