"""Stable-Baselines3 trains on gprl's environments unchanged: PPO / DQN on gprl/CartPole-v1 and
SAC on gprl/Pendulum-v1 beside the same runs on Gymnasium's envs, same seeds.

Since the dynamics, spaces, seeding and dtypes are Gymnasium's bit for bit, a CartPole run with
the same seed should be identical step for step on both (same observations → same network
inputs → same actions); the script compares the episode-return sequences and the wall times.

Needs a venv with torch and stable-baselines3 and gprl importable (``pip install .``, or
``PYTHONPATH=crates/py/python`` after ``maturin develop``). No torch in CI: this is a tools/ script.

    python tools/sb3_gprl_envs.py [--steps 20000] [--algos ppo,dqn,sac] [--out DIR]

With ``--out DIR`` it writes DIR/sb3_gprl_envs.json (every episode return of every run, the CPU,
the versions) and DIR/sb3_gprl_envs.png (episode return against env steps, gprl's env beside
Gymnasium's, one panel per algorithm); DIR must not exist yet.
"""

import argparse
import json
import os
import platform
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
    return (np.asarray(env.get_episode_rewards(), dtype=float),
            np.cumsum(np.asarray(env.get_episode_lengths(), dtype=int)), wall)


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def figure(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(rows), figsize=(5 * len(rows), 3.6), squeeze=False)
    for ax, row in zip(axes[0], rows):
        ax.plot(row["ends_gym"], row["returns_gym"], lw=2.5, alpha=0.5, label="Gymnasium env")
        ax.plot(row["ends_gprl"], row["returns_gprl"], lw=1.0, ls="--", label="gprl env")
        ax.set_title(f"SB3 {row['algo'].upper()} on {row['env']} (seed {row['seed']})")
        ax.set_xlabel("env steps")
        ax.set_ylabel("episode return")
        ax.legend(loc="lower right")
    fig.tight_layout()
    tmp = path + ".tmp"
    fig.savefig(tmp, dpi=110, format="png")
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--algos", default="ppo,dqn,sac")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if args.out is not None:
        if os.path.exists(args.out):
            raise SystemExit(f"{args.out} exists: choose another --out")
        import matplotlib  # noqa: F401  (fail before the runs, not after)
    import torch
    torch.set_num_threads(1)
    rows = []
    for algo in args.algos.split(","):
        env_id = RUNS[algo][1]
        r_gym, e_gym, t_gym = run(algo, env_id, args.steps, args.seed)
        r_gprl, e_gprl, t_gprl = run(algo, f"gprl/{env_id}", args.steps, args.seed)
        same = len(r_gym) == len(r_gprl) and bool(np.array_equal(r_gym, r_gprl))
        row = {"algo": algo, "env": env_id, "steps": args.steps, "episodes_gym": len(r_gym),
               "episodes_gprl": len(r_gprl), "identical_returns": same,
               "last10_gym": float(r_gym[-10:].mean()) if len(r_gym) else None,
               "last10_gprl": float(r_gprl[-10:].mean()) if len(r_gprl) else None,
               "wall_gym_s": t_gym, "wall_gprl_s": t_gprl, "seed": args.seed,
               "max_abs_return_diff": float(np.max(np.abs(r_gym[:min(len(r_gym), len(r_gprl))]
                                                          - r_gprl[:min(len(r_gym), len(r_gprl))])))
               if min(len(r_gym), len(r_gprl)) else None,
               "returns_gym": r_gym.tolist(), "returns_gprl": r_gprl.tolist(),
               "ends_gym": e_gym.tolist(), "ends_gprl": e_gprl.tolist()}
        if not same:
            n = min(len(r_gym), len(r_gprl))
            diff = np.nonzero(r_gym[:n] != r_gprl[:n])[0]
            row["first_differing_episode"] = int(diff[0]) if len(diff) else n
        rows.append(row)
        print(f"{algo.upper()} {env_id}: identical={same} episodes {len(r_gym)}/{len(r_gprl)} "
              f"first {r_gym[0]:.1f} / {r_gprl[0]:.1f}, episodes 10-20 mean {r_gym[10:20].mean():.1f} / "
              f"{r_gprl[10:20].mean():.1f}, last-10 mean {row['last10_gym']:.1f} (gym) / "
              f"{row['last10_gprl']:.1f} (gprl); "
              f"wall {t_gym:.1f} s (gym) / {t_gprl:.1f} s (gprl)", flush=True)
    import stable_baselines3
    import torch
    doc = {"cpu": cpu_name(), "versions": {"stable_baselines3": stable_baselines3.__version__,
                                           "torch": torch.__version__, "gymnasium": gym.__version__,
                                           "gprl": gprl.__version__}, "rows": rows}
    if args.out is None:
        print(json.dumps({k: v for k, v in doc.items() if k != "rows"} |
                         {"rows": [{k: v for k, v in r.items() if not k.startswith(("returns_", "ends_"))}
                                   for r in rows]}))
        return
    os.makedirs(args.out)
    tmp = os.path.join(args.out, "sb3_gprl_envs.json.tmp")
    with open(tmp, "w") as f:
        json.dump(doc, f)
    os.replace(tmp, os.path.join(args.out, "sb3_gprl_envs.json"))
    figure(rows, os.path.join(args.out, "sb3_gprl_envs.png"))
    print(f"wrote {args.out}/sb3_gprl_envs.json and .png")


if __name__ == "__main__":
    main()
