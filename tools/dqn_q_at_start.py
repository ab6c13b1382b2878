#!/usr/bin/env python3
"""Q-values of a gprl DQN run's network at LunarLander / CartPole start states: reads the run's
checkpoint.json (the MLP's layer table and flat parameters, `[fan_in, fan_out]` row-major weights
as crates/rl/src/nn.rs stores them; ReLU between layers) and evaluates it at the observations of
Gymnasium resets with the given seeds. Raw observations only (a run with `normalize` stores
running statistics that this script does not apply: it refuses such a run).

Used to tell a diverged DQN (Q far above any return the env can pay) from a broken one.
Run: tools/.venv/bin/python tools/dqn_q_at_start.py --run DIR [--env LunarLander-v3] [--seeds 0-4]
"""
import argparse
import json
import os

import gymnasium as gym
import numpy as np


def forward(q, x):
    p = np.asarray(q["params"])
    h = x
    for i, l in enumerate(q["layers"]):
        w = p[l["w"]:l["w"] + l["fan_in"] * l["fan_out"]].reshape(l["fan_in"], l["fan_out"])
        h = h @ w + p[l["b"]:l["b"] + l["fan_out"]]
        if i < len(q["layers"]) - 1:
            h = np.maximum(h, 0.0)
    return h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--run", required=True)
    ap.add_argument("--env", default="LunarLander-v3")
    ap.add_argument("--seeds", default="0-4", help="a range a-b (inclusive) or a comma list")
    a = ap.parse_args()
    ck = json.load(open(os.path.join(a.run, "checkpoint.json")))["agent"]
    if ck.get("agent") != "dqn":
        raise SystemExit(f"{a.run}: not a DQN checkpoint")
    if ck.get("rms") is not None:
        raise SystemExit(f"{a.run}: the run normalises observations; not supported here")
    if "-" in a.seeds:
        lo, hi = map(int, a.seeds.split("-"))
        seeds = range(lo, hi + 1)
    else:
        seeds = [int(s) for s in a.seeds.split(",")]
    env = gym.make(a.env)
    for s in seeds:
        obs, _ = env.reset(seed=s)
        print(f"reset seed {s}: Q = {np.round(forward(ck['q'], obs), 1).tolist()}")


if __name__ == "__main__":
    main()
