"""Stable-Baselines3 trains on gprl's environments unchanged: PPO / DQN on gprl/CartPole-v1 and
SAC on gprl/Pendulum-v1 beside the same runs on Gymnasium's envs, same seeds.

Since the dynamics, spaces, seeding and dtypes are Gymnasium's bit for bit, a CartPole run with
the same seed should be identical step for step on both (same observations → same network
inputs → same actions); the script compares the episode-return sequences and the wall times.

Needs a venv with torch and stable-baselines3 and gprl importable (``pip install .``, or
``PYTHONPATH=crates/py/python`` after ``maturin develop``). No torch in CI: this is a tools/ script.

    python tools/sb3_gprl_envs.py [--steps 20000] [--algos ppo,dqn,sac]
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN, PPO, SAC
from stable_baselines3.common.monitor import Monitor

import gprl  # noqa: F401  (registers gprl/*)

RUNS = {"ppo": (PPO, "CartPole-v1"), "dqn": (DQN, "CartPole-v1"), "sac": (SAC, "Pendulum-v1")}


def run(algo, env_id, steps, seed):
    cls = RUNS[algo][0]
    env = Monitor(gym.make(env_id))
    model = cls("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    return np.asarray(env.get_episode_rewards(), dtype=float), wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--algos", default="ppo,dqn,sac")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    import torch
    torch.set_num_threads(1)
    rows = []
    for algo in args.algos.split(","):
        env_id = RUNS[algo][1]
        r_gym, t_gym = run(algo, env_id, args.steps, args.seed)
        r_gprl, t_gprl = run(algo, f"gprl/{env_id}", args.steps, args.seed)
        same = len(r_gym) == len(r_gprl) and bool(np.array_equal(r_gym, r_gprl))
        row = {"algo": algo, "env": env_id, "steps": args.steps, "episodes_gym": len(r_gym),
               "episodes_gprl": len(r_gprl), "identical_returns": same,
               "last10_gym": float(r_gym[-10:].mean()) if len(r_gym) else None,
               "last10_gprl": float(r_gprl[-10:].mean()) if len(r_gprl) else None,
               "wall_gym_s": t_gym, "wall_gprl_s": t_gprl}
        if not same:
            n = min(len(r_gym), len(r_gprl))
            diff = np.nonzero(r_gym[:n] != r_gprl[:n])[0]
            row["first_differing_episode"] = int(diff[0]) if len(diff) else n
        rows.append(row)
        print(f"{algo.upper()} {env_id}: identical={same} episodes {len(r_gym)}/{len(r_gprl)} "
              f"last-10 mean {row['last10_gym']:.1f} (gym) / {row['last10_gprl']:.1f} (gprl); "
              f"wall {t_gym:.1f} s (gym) / {t_gprl:.1f} s (gprl)", flush=True)
    print(json.dumps({"rows": rows}))


if __name__ == "__main__":
    main()
