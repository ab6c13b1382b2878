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


# --- MPC on any Gymnasium env whose state can be saved and restored (gprl.control.MPC) ---

import gymnasium as gym  # noqa: E402


def _zero_action_return(env_id, seed, steps):
    env = gym.make(env_id)
    env.reset(seed=seed)
    total = 0.0
    for _ in range(steps):
        _, r, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        total += r
        if term or trunc:
            break
    return total


def test_mpc_swings_up_gymnasiums_own_pendulum():
    env = gym.make("Pendulum-v1")
    mpc = control.MPC(env, "mppi", "gp-se", samples=32, horizon=20, warmstart_iters=10)
    ep = mpc.run_episode(seed=3, steps=120)
    final = env.unwrapped.state  # (θ, θ̇), θ = 0 upright
    wrapped = (final[0] + np.pi) % (2 * np.pi) - np.pi
    assert abs(wrapped) < 0.3, final  # upright at the end
    assert ep["return"] > _zero_action_return("Pendulum-v1", 3, 120) + 200
    assert ep["actions"].shape == (120, 1) and ep["steps"] == 120
    assert ep["smoothness"] > 0 and ep["power"] > 0
    assert ep["rollout_steps"] > 120 * 32
    again = control.MPC(env, "mppi", "gp-se", samples=32, horizon=20,
                        warmstart_iters=10).run_episode(seed=3, steps=120)
    assert again["rewards"] == ep["rewards"]  # seeded and the state restored exactly


def test_mpc_rollouts_leave_the_env_state_unchanged():
    env = gym.make("Pendulum-v1")
    env.reset(seed=0)
    mpc = control.MPC(env, "mppi", "independent", samples=8, horizon=5, warmstart_iters=1)
    mpc._state = control.AttributeState(env)
    before = env.unwrapped.state.copy()
    seqs = np.random.default_rng(0).uniform(-2, 2, size=(8, 5, 1))
    c1 = mpc.rollout_costs(seqs)
    assert np.array_equal(env.unwrapped.state, before)
    assert np.array_equal(c1, mpc.rollout_costs(seqs)) and np.all(c1 > 0)


def test_mpc_on_a_gprl_env_through_gymnasium():
    import gprl  # noqa: F401  (registers gprl/...)

    env = gym.make("gprl/Pendulum-v1")
    mpc = control.MPC(env, "lbps", "gp-se", samples=16, horizon=10, warmstart_iters=2)
    ep = mpc.run_episode(seed=0, steps=5)
    assert ep["steps"] == 5 and np.isfinite(ep["return"])


def test_mpc_refuses_what_it_cannot_plan():
    with pytest.raises(TypeError):
        control.MPC(gym.make("CartPole-v1"))  # discrete actions
    env = gym.make("Pendulum-v1")
    with pytest.raises(ValueError):
        control.MPC(env, "nope")
    with pytest.raises(ValueError):
        control.MPC(env, prior="nope")
    with pytest.raises(ValueError):
        control.MPC(env, samples=0)
    with pytest.raises(TypeError):
        control.CallableState(1, 2)
    planner = control._gprl.Planner(json_cfg(), [-2.0], [2.0], 0.05, 0)
    with pytest.raises(ValueError):
        planner.step(lambda X: np.zeros(3))  # wrong number of costs
    with pytest.raises(ZeroDivisionError):
        planner.step(lambda X: 1 / 0)  # the callback's own error reaches the caller
    with pytest.raises(TypeError):
        planner.step(42)
    with pytest.raises(ValueError):
        control._gprl.Planner(json_cfg(), [2.0], [-2.0], 0.05, 0)
    with pytest.raises(ValueError):
        control._gprl.Planner(json_cfg(), [-2.0], [2.0], 0.0, 0)


def json_cfg():
    import json

    cfg = control.plan_config("Pendulum-v1", "mppi", "independent")
    cfg["samples"], cfg["horizon"] = 8, 4
    return json.dumps(cfg)


def test_mujoco_state_round_trips_bit_for_bit():
    pytest.importorskip("mujoco")
    env = gym.make("InvertedPendulum-v5")
    env.reset(seed=0)
    st = control.MujocoState(env)
    saved = st.get()
    a = np.array([0.3], np.float32)
    o1 = [env.unwrapped.step(a)[0] for _ in range(5)]
    st.set(saved)
    o2 = [env.unwrapped.step(a)[0] for _ in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(o1, o2))
    mpc = control.MPC(env, "icem", "coloured", samples=16, horizon=10, warmstart_iters=2)
    ep = mpc.run_episode(seed=0, steps=20)
    assert ep["steps"] == 20  # balanced for the whole (short) episode
