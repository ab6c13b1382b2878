"""Planners from Python: black-box optimisation of a Python cost, MPC on gprl's envs in Rust."""

import numpy as np
import pytest

from gprl import control


@pytest.mark.parametrize("method", control.METHODS)
def test_minimize_a_python_function(method):
    calls = []

    def f(X):
        calls.append(X.shape)
        return ((X - np.array([1.5, -0.5])) ** 2).sum(axis=1)

    res = control.minimize(f, x0=[0.0, 0.0], method=method, samples=64, iters=40, seed=0)
    assert res["best_cost"] < 0.05, (method, res["best_cost"])
    assert calls and calls[0][1] == 2
    again = control.minimize(f, x0=[0.0, 0.0], method=method, samples=64, iters=40, seed=0)
    assert np.array_equal(res["x"], again["x"])  # seeded


def test_minimize_errors_from_python_reach_the_caller():
    with pytest.raises(ZeroDivisionError):
        control.minimize(lambda X: 1 / 0, x0=[0.0], method="cem", iters=3)
    with pytest.raises(ValueError):
        control.minimize(lambda X: np.zeros(3), x0=[0.0], method="cem", samples=10, iters=2)
    with pytest.raises(ValueError):
        control.minimize(lambda X: np.full(len(X), np.nan), x0=[0.0], method="cem", iters=2)
    with pytest.raises(ValueError):
        control.minimize(lambda X: X[:, 0], x0=[0.0], method="nope")
    with pytest.raises(ValueError):
        control.minimize(lambda X: X[:, 0], x0=[0.0], method="cem", no_such_option=1)


def test_test_function_like_gprl_optimize():
    r = control.optimize_test_function("himmelblau", "cem", dim=2, seed=0)
    assert r["final_cost"] < 1e-3 and len(r["cost_trace"]) == 50


def test_mpc_on_pendulum_in_rust():
    cfg = control.plan_config("Pendulum-v1", "lbps", "gp-se")
    out = control.plan(config=cfg, samples=32, horizon=20, max_steps=40, warmstart_iters=10,
                       seed=1)
    again = control.plan(config=cfg, samples=32, horizon=20, max_steps=40, warmstart_iters=10,
                         seed=1)
    ep, ep2 = out["episodes"][0], again["episodes"][0]
    assert ep["length"] == 40 and ep["episode_return"] == ep2["episode_return"]  # seeded, in Rust
    with pytest.raises(ValueError):
        control.plan(config=cfg, no_such_field=1)
    with pytest.raises(ValueError):
        control.plan(config=cfg, samples=0)
