#!/usr/bin/env python3
"""Reference episodes of Gymnasium's classic-control envs for the `gprl-envs` tests.

Writes crates/envs/tests/fixtures/classic_<env>.json. For each env:
  * "episodes": from an explicit starting state (set on `env.unwrapped.state` after a reset) and
    an action sequence (seeded `action_space.sample()` or a simple controller), run until the
    episode ends under `gymnasium.make`'s registered TimeLimit; every step's float32 observation,
    reward and terminated / truncated flags are recorded.
  * "resets": `env.reset(seed=s)` observations and the first steps after them (checks the NumPy
    PCG64 reset stream and the dtype of the reset state).

Run: tools/.venv/bin/python tools/env_fixtures.py   (gymnasium 1.x, numpy 2.x)
The Rust side: crates/envs/tests/classic_fixtures.rs.
"""

import json
import math
import os
import sys

import gymnasium as gym
import numpy as np

OUT = os.path.join(os.path.dirname(__file__), "..", "crates", "envs", "tests", "fixtures")
RESET_SEEDS = [0, 1, 42, 12345, 2**32 + 7]
RESET_STEPS = 20


def cartpole_ctrl(obs):
    x, xd, th, thd = obs
    return int(x + 1.5 * xd + 18.0 * th + 3.0 * thd > 0.0)


def acrobot_ctrl(obs):
    return 2 if obs[5] > 0 else 0


def mountain_car_ctrl(obs):
    return 2 if obs[1] >= 0 else 0


def mc_continuous_ctrl(obs):
    return np.array([0.9 if obs[1] >= 0 else -0.9], dtype=np.float32)


def pendulum_ctrl(obs):
    c, s, thd = obs
    th = math.atan2(s, c)
    if c > 0.85:
        u = -(10.0 * th + 2.0 * thd)
    else:
        e = 0.5 * thd * thd + 15.0 * c
        u = (1.0 if thd >= 0 else -1.0) * (15.0 - e)
    return np.array([min(max(u, -2.0), 2.0)], dtype=np.float32)


def to_list(obs):
    return [float(x) for x in np.asarray(obs).ravel()]


def action_json(a):
    if isinstance(a, (int, np.integer)):
        return int(a)
    return to_list(a)


def run_episode(name, state, dtype, policy, seed, max_steps=None):
    env = gym.make(name)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    env.unwrapped.state = np.array(state, dtype=dtype)
    obs = np.array(env.unwrapped._get_ob() if hasattr(env.unwrapped, "_get_ob") else
                   (env.unwrapped._get_obs() if hasattr(env.unwrapped, "_get_obs") else
                    np.array(env.unwrapped.state, dtype=np.float32)))
    rec = {"state": [float(x) for x in state], "policy": policy, "actions": [], "obs": [], "rewards": [],
           "terminated": [], "truncated": []}
    while True:
        if policy == "random":
            a = env.action_space.sample()
        else:
            a = CONTROLLERS[name](obs)
        obs, r, term, trunc, _ = env.step(a)
        rec["actions"].append(action_json(a))
        rec["obs"].append(to_list(obs))
        rec["rewards"].append(float(r))
        rec["terminated"].append(bool(term))
        rec["truncated"].append(bool(trunc))
        if term or trunc or (max_steps and len(rec["actions"]) >= max_steps):
            break
    env.close()
    return rec


def resets(name):
    out = []
    for s in RESET_SEEDS:
        env = gym.make(name)
        obs, _ = env.reset(seed=s)
        env.action_space.seed(s)
        r = {"seed": s, "obs": to_list(obs), "actions": [], "step_obs": [], "rewards": []}
        # a second reset without a seed continues the stream
        for _ in range(RESET_STEPS):
            a = env.action_space.sample()
            o, rew, term, trunc, _ = env.step(a)
            r["actions"].append(action_json(a))
            r["step_obs"].append(to_list(o))
            r["rewards"].append(float(rew))
            if term or trunc:
                break
        obs2, _ = env.reset()
        r["obs_next_reset"] = to_list(obs2)
        out.append(r)
        env.close()
    return out


CONTROLLERS = {
    "CartPole-v1": cartpole_ctrl,
    "Acrobot-v1": acrobot_ctrl,
    "MountainCar-v0": mountain_car_ctrl,
    "MountainCarContinuous-v0": mc_continuous_ctrl,
    "Pendulum-v1": pendulum_ctrl,
}

# (env, file stem, [(state, policy, seed)], state dtype)
PLAN = [
    ("CartPole-v1", "cartpole", [([0.01, -0.02, 0.03, 0.04], "random", 0),
                                 ([-0.3, 0.2, -0.05, 0.1], "random", 1),
                                 ([0.02, 0.0, -0.01, 0.0], "controller", 0)], np.float64),
    ("Acrobot-v1", "acrobot", [([0.05, -0.03, 0.02, -0.01], "random", 0),
                               ([0.1, 0.05, -0.08, 0.02], "controller", 0)], np.float64),
    ("MountainCar-v0", "mountain_car", [([-0.5, 0.0], "random", 0),
                                        ([-0.45, 0.01], "controller", 0),
                                        ([-1.19, -0.05], "random", 3)], np.float64),
    ("MountainCarContinuous-v0", "mountain_car_continuous", [([-0.5, 0.0], "random", 0),
                                                             ([-0.52, 0.0], "controller", 0),
                                                             ([-1.19, -0.06], "random", 3)], np.float64),
    ("Pendulum-v1", "pendulum", [([2.5, 0.3], "random", 0),
                                 ([math.pi, 0.0], "controller", 0),
                                 ([-0.4, -7.5], "random", 2)], np.float64),
]


def main():
    os.makedirs(OUT, exist_ok=True)
    for name, stem, eps, dtype in PLAN:
        data = {
            "env": name,
            "gymnasium": gym.__version__,
            "numpy": np.__version__,
            "max_episode_steps": gym.spec(name).max_episode_steps,
            "episodes": [run_episode(name, st, dtype, pol, seed) for st, pol, seed in eps],
            "resets": resets(name),
        }
        path = os.path.join(OUT, f"classic_{stem}.json")
        with open(path, "w") as f:
            json.dump(data, f, separators=(",", ":"))
        lens = [len(e["actions"]) for e in data["episodes"]]
        print(f"{path}: episode lengths {lens}, {os.path.getsize(path) // 1024} KB", file=sys.stderr)


if __name__ == "__main__":
    main()
