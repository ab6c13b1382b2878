#!/usr/bin/env python3
"""Steps per second of Gymnasium's envs, the loop of crates/envs/benches/envs.rs:
gymnasium.make(name) (registered TimeLimit), env.action_space.sample() each step, reset on
episode end. Median of 5 repeats; prints one JSON object {name: steps_per_second, ...}.

Run: tools/.venv/bin/python tools/bench_gym_envs.py [--steps N] [--only NAME,NAME]
"""

import argparse
import json
import statistics
import sys
import time

import gymnasium as gym

ENVS = [
    "CartPole-v1",
    "Acrobot-v1",
    "MountainCar-v0",
    "MountainCarContinuous-v0",
    "Pendulum-v1",
    "LunarLander-v3",
    "LunarLanderContinuous-v3",
]


def steps_per_second(name, steps):
    env = gym.make(name)
    env.reset(seed=0)
    env.action_space.seed(0)
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    dt = time.perf_counter() - t0
    env.close()
    return steps / dt


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--only", default="", help="comma-separated env names (default: all)")
    args = ap.parse_args()
    envs = [e for e in ENVS if not args.only or e in args.only.split(",")]
    out = {"gymnasium": gym.__version__, "steps": args.steps, "repeats": args.repeats, "steps_per_second": {}}
    for name in envs:
        n = args.steps // 4 if name.startswith("LunarLander") else args.steps
        runs = [steps_per_second(name, n) for _ in range(args.repeats)]
        out["steps_per_second"][name] = statistics.median(runs)
        print(f"{name}: {out['steps_per_second'][name]:.0f} steps/s", file=sys.stderr)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
