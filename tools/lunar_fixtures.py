#!/usr/bin/env python3
"""Reference fixtures for gprl-envs' LunarLander-v3 (Gymnasium 1.x, Box2D 2.3.10 via pybox2d).

Writes
  crates/envs/tests/fixtures/lunar_steps.json  per seed and config: the raw terrain heights drawn
      in reset, the initial force, the wind/torque indices, every dispersion pair (reset's no-op
      step first; these draws as exact repr strings), and a controlled landing ("drop": the
      bodies' state set after reset, then no-op steps until the lander sleeps), and the first STEPS steps (obs, reward, terminated) under a fixed action list;
  crates/envs/tests/fixtures/lunar_stats.json  Gymnasium's heuristic controller over 100 seeded
      episodes (discrete, continuous, discrete with wind) and a uniformly random discrete policy
      over RANDOM_EPISODES episodes (action = int(default_rng(10000 + seed).random() * 4) each step):
      per-episode returns and lengths and their means.

The random draws are reproduced by replaying `gymnasium.utils.seeding.np_random(seed)` in the
same order as LunarLander.reset/step draw them; the script checks that the replayed generator
ends in the env's generator state, so the recorded draws are exactly the env's.

Usage: tools/.venv/bin/python tools/lunar_fixtures.py
"""
import json
import math
import os

import numpy as np
import gymnasium as gym
from gymnasium.utils import seeding
from gymnasium.envs.box2d import lunar_lander as ll

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "crates", "envs", "tests", "fixtures")
STEPS = 40
# The random policy's return has sd ~100: with 100 episodes its standard error (~10) exceeds the
# 5% band (~9), so it runs 1000 (short) episodes.
RANDOM_EPISODES = 1000
H = ll.VIEWPORT_H / ll.SCALE

DISCRETE_ACTIONS = [2, 2, 1, 0, 3, 2, 2, 1, 3, 0, 2, 1, 1, 2, 3, 3, 0, 2, 2, 2,
                    1, 0, 0, 3, 2, 1, 2, 3, 0, 2, 2, 2, 1, 3, 2, 0, 1, 2, 3, 2]
CONTINUOUS_ACTIONS = [[0.5, 0.0], [1.0, -0.75], [-0.25, 0.75], [0.25, -0.625], [0.0, 1.0],
                      [0.75, 0.5], [-1.0, -1.0], [0.125, 0.875], [1.0, 0.0], [0.5, -0.5]] * 4


def replay_draws(seed, wind, n_steps):
    """The env's draws for reset(seed) and n_steps steps, from a replayed generator."""
    rng, _ = seeding.np_random(seed)
    heights = rng.uniform(0, H / 2, size=(12,))
    force = [rng.uniform(-ll.INITIAL_RANDOM, ll.INITIAL_RANDOM) for _ in range(2)]
    idx = [int(rng.integers(-9999, 9999)), int(rng.integers(-9999, 9999))] if wind else [0, 0]
    disp = [[rng.uniform(-1.0, 1.0) / ll.SCALE for _ in range(2)] for _ in range(n_steps + 1)]
    return rng, heights.tolist(), force, idx, disp


def rollout(seed, continuous, wind):
    env = gym.make("LunarLander-v3", continuous=continuous, enable_wind=wind)
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    rec = {"seed": seed, "continuous": continuous, "enable_wind": wind,
           "reset_obs": [float(x) for x in obs], "actions": [], "obs": [], "reward": [], "terminated": []}
    if wind:
        rec["wind_idx_after_reset"] = [int(u.wind_idx), int(u.torque_idx)]
    acts = CONTINUOUS_ACTIONS if continuous else DISCRETE_ACTIONS
    n = 0
    for a in acts[:STEPS]:
        act = np.array(a, dtype=np.float64) if continuous else a
        obs, r, term, trunc, _ = env.step(act)
        n += 1
        rec["actions"].append(a)
        rec["obs"].append([float(x) for x in obs])
        rec["reward"].append(float(r))
        rec["terminated"].append(bool(term))
        if term:
            break
    rng, heights, force, idx, disp = replay_draws(seed, wind, n)
    assert rng.bit_generator.state == u.np_random.bit_generator.state, "replayed draws diverged"
    # Exact draws as repr strings: serde_json without `float_roundtrip` may parse 1 ulp off.
    rec.update({"heights": [repr(x) for x in heights], "force": [repr(x) for x in force],
                "wind_torque_idx": idx, "dispersion": [[repr(x) for x in d] for d in disp]})
    env.close()
    return rec


def drop(seed=0, lower=9.42, n_steps=100):
    """A controlled landing: after reset(seed), move the lander and legs down by `lower` (the legs
    0.05 above the pad), zero their velocities, then step no-ops. Isolates contact and joint
    behaviour from the engines and the random draws."""
    env = gym.make("LunarLander-v3")
    env.reset(seed=seed)
    u = env.unwrapped
    state = []
    for b in [u.lander] + u.legs:
        b.position = (b.position[0], b.position[1] - lower)
        b.linearVelocity = (0.0, 0.0)
        b.angularVelocity = 0.0
        b.awake = True
        state += [float(b.position[0]), float(b.position[1]), float(b.angle), 0.0, 0.0, 0.0]
    rec = {"seed": seed, "state": [repr(x) for x in state], "obs": [], "reward": [], "terminated": []}
    for _ in range(n_steps):
        obs, r, term, trunc, _ = env.step(0)
        rec["obs"].append([float(x) for x in obs])
        rec["reward"].append(float(r))
        rec["terminated"].append(bool(term))
        if term:
            break
    env.close()
    return rec


def episodes(continuous, wind, policy, n=100):
    env = gym.make("LunarLander-v3", continuous=continuous, enable_wind=wind)
    rets, lens = [], []
    for seed in range(n):
        obs, _ = env.reset(seed=seed)
        arng = np.random.default_rng(10000 + seed)
        ret, length = 0.0, 0
        while True:
            a = ll.heuristic(env, obs) if policy == "heuristic" else int(arng.random() * 4)
            obs, r, term, trunc, _ = env.step(a)
            ret += float(r)
            length += 1
            if term or trunc:
                break
        rets.append(ret)
        lens.append(length)
    env.close()
    r, l = np.array(rets), np.array(lens)
    return {"policy": policy, "continuous": continuous, "enable_wind": wind, "episodes": n,
            "seeds": "0..n", "mean_return": float(r.mean()), "std_return": float(r.std(ddof=1)),
            "mean_length": float(l.mean()), "std_length": float(l.std(ddof=1)),
            "returns": rets, "lengths": lens}


def main():
    os.makedirs(OUT, exist_ok=True)
    meta = {"script": "tools/lunar_fixtures.py", "gymnasium": gym.__version__, "numpy": np.__version__,
            "box2d": __import__("Box2D").__version__, "time_limit": 1000}
    runs = [rollout(s, False, False) for s in (0, 1, 2)]
    runs += [rollout(s, True, False) for s in (0, 3)]
    runs += [rollout(s, False, True) for s in (5,)]
    runs += [rollout(s, True, True) for s in (6,)]
    with open(os.path.join(OUT, "lunar_steps.json"), "w") as f:
        json.dump({"meta": meta, "runs": runs, "drop": drop()}, f)
    stats = [episodes(False, False, "heuristic"), episodes(True, False, "heuristic"),
             episodes(False, True, "heuristic"), episodes(False, False, "random", RANDOM_EPISODES)]
    for s in stats:
        print(f"{s['policy']:9s} continuous={s['continuous']!s:5s} wind={s['enable_wind']!s:5s} "
              f"return {s['mean_return']:9.3f} (sd {s['std_return']:.1f}) length {s['mean_length']:.2f}")
    with open(os.path.join(OUT, "lunar_stats.json"), "w") as f:
        json.dump({"meta": meta, "stats": stats}, f)


if __name__ == "__main__":
    main()
