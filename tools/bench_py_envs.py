"""Steps per second through Python: gprl's envs vs Gymnasium's own, single and vectorised.

Single env: ``gymnasium.make("gprl/<id>")`` vs ``gymnasium.make("<id>")`` (both with Gymnasium's
wrappers), random actions from a pre-drawn list. Vectorised: ``gymnasium.make_vec("gprl/<id>", N)``
(stepped in Rust) vs ``gymnasium.vector.SyncVectorEnv`` of Gymnasium's envs, N = 8, 64; steps/s
counts env steps (N per call). Prints a table of ratios (gprl / Gymnasium) and a JSON line.

Run (in a venv with gprl installed, gymnasium, and ``box2d`` for LunarLander):
    python tools/bench_py_envs.py [--seconds 1.0] [--ids CartPole-v1,Pendulum-v1]
"""

import argparse
import json
import platform
import subprocess
import time

import gymnasium as gym
import numpy as np

import gprl  # noqa: F401  (registers gprl/*)

DEFAULT_IDS = ["CartPole-v1", "Acrobot-v1", "MountainCar-v0", "MountainCarContinuous-v0",
               "Pendulum-v1", "LunarLander-v3", "LunarLanderContinuous-v3"]


def cpu_name():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def single(env, seconds):
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(4096)]
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while True:
        for a in acts[:512]:
            _, _, term, trunc, _ = env.step(acts[n % 4096])
            n += 1
            if term or trunc:
                env.reset()
        if time.perf_counter() - t0 > seconds:
            break
    return n / (time.perf_counter() - t0)


def vector(env, seconds):
    env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(256)]
    env.reset(seed=0)
    calls, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(16):
            env.step(acts[calls % 256])
            calls += 1
    return calls * env.num_envs / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--ids", default=",".join(DEFAULT_IDS))
    args = ap.parse_args()
    rows = []
    for name in args.ids.split(","):
        try:
            theirs = gym.make(name)
        except Exception as e:  # LunarLander without box2d
            print(f"{name}: Gymnasium's env unavailable ({type(e).__name__}); skipped")
            continue
        row = {"env": name}
        row["single_gprl"] = single(gym.make(f"gprl/{name}"), args.seconds)
        row["single_gym"] = single(theirs, args.seconds)
        for n in (8, 64):
            ours = gym.make_vec(f"gprl/{name}", num_envs=n)
            sync = gym.vector.SyncVectorEnv([lambda: gym.make(name) for _ in range(n)])
            row[f"vec{n}_gprl"] = vector(ours, args.seconds)
            row[f"vec{n}_gym_sync"] = vector(sync, args.seconds)
        rows.append(row)
        print(f"{name:26s} single {row['single_gprl']:>10.0f} vs {row['single_gym']:>9.0f} "
              f"({row['single_gprl'] / row['single_gym']:5.2f}x) | "
              + " | ".join(f"N={n} {row[f'vec{n}_gprl']:>10.0f} vs {row[f'vec{n}_gym_sync']:>9.0f} "
                           f"({row[f'vec{n}_gprl'] / row[f'vec{n}_gym_sync']:5.1f}x)" for n in (8, 64)),
              flush=True)
    print(json.dumps({"cpu": cpu_name(), "gymnasium": gym.__version__, "steps_per_s": rows}))


if __name__ == "__main__":
    main()
