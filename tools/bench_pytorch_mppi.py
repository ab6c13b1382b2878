#!/usr/bin/env python3
"""Peer benchmark for gprl-control's MPC: pytorch-mppi (PyPI `pytorch-mppi`) doing MPPI on
Gymnasium's Pendulum-v1 with the true dynamics as the model.

Settings (issue 5): K = 64 samples, horizon H = 30, lambda = 1, noise sigma = 1, one torch thread,
u in [-2, 2]; 10 episodes with seeds 0..9 (`env.reset(seed=s)`), 200 steps each (the registered
time limit). The model is Gymnasium's `pendulum.py` step written in batched torch (same constants,
angle normalisation, speed clip), and the running cost is Gymnasium's negative reward.

Writes crates/control/tests/fixtures/pytorch_mppi_pendulum.json: per-episode returns, initial
states, mean return, mean wall time per `command()` call (ms), machine info.

Run: tools/.venv/bin/python tools/bench_pytorch_mppi.py [--episodes 10] [--out PATH]
"""
import argparse
import json
import math
import os
import platform
import time

import gymnasium as gym
import numpy as np
import torch
from pytorch_mppi import MPPI

G, M, L, DT, MAX_SPEED, MAX_TORQUE = 10.0, 1.0, 1.0, 0.05, 8.0, 2.0


def angle_normalize(x):
    return ((x + math.pi) % (2 * math.pi)) - math.pi


def dynamics(state, action):
    th = state[:, 0:1]
    thdot = state[:, 1:2]
    u = torch.clamp(action, -MAX_TORQUE, MAX_TORQUE)
    newthdot = thdot + (3 * G / (2 * L) * torch.sin(th) + 3.0 / (M * L**2) * u) * DT
    newthdot = torch.clamp(newthdot, -MAX_SPEED, MAX_SPEED)
    newth = th + newthdot * DT
    return torch.cat((newth, newthdot), dim=1)


def running_cost(state, action):
    th = state[:, 0]
    thdot = state[:, 1]
    u = action[:, 0]
    return angle_normalize(th) ** 2 + 0.1 * thdot**2 + 0.001 * u**2


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--samples", type=int, default=64)
    ap.add_argument("--horizon", type=int, default=30)
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument(
        "--out",
        default=os.path.join(here, "..", "crates", "control", "tests", "fixtures", "pytorch_mppi_pendulum.json"),
    )
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    dtype = torch.double
    returns, states, step_times = [], [], []
    for seed in range(args.episodes):
        env = gym.make("Pendulum-v1")
        env.reset(seed=seed)
        state0 = [float(v) for v in env.unwrapped.state]
        states.append(state0)
        ctrl = MPPI(
            dynamics,
            running_cost,
            2,
            torch.tensor([[1.0]], dtype=dtype),
            num_samples=args.samples,
            horizon=args.horizon,
            lambda_=1.0,
            u_min=torch.tensor([-MAX_TORQUE], dtype=dtype),
            u_max=torch.tensor([MAX_TORQUE], dtype=dtype),
            device="cpu",
        )
        ret = 0.0
        done = False
        while not done:
            s = torch.tensor(env.unwrapped.state, dtype=dtype)
            tic = time.perf_counter()
            a = ctrl.command(s)
            step_times.append(time.perf_counter() - tic)
            _, r, term, trunc, _ = env.step(a.cpu().numpy().astype(np.float32))
            ret += float(r)
            done = term or trunc
        returns.append(ret)
        print(f"seed {seed}: return {ret:.1f}", flush=True)
    out = {
        "script": "tools/bench_pytorch_mppi.py",
        "package": "pytorch-mppi " + __import__("importlib.metadata").metadata.version("pytorch-mppi"),
        "torch": torch.__version__,
        "gymnasium": gym.__version__,
        "settings": {"samples": args.samples, "horizon": args.horizon, "lambda": 1.0, "noise_sigma": 1.0, "threads": 1},
        "seeds": list(range(args.episodes)),
        "initial_states": states,
        "returns": returns,
        "mean_return": float(np.mean(returns)),
        "std_return": float(np.std(returns)),
        "mean_step_ms": 1e3 * float(np.mean(step_times)),
        "median_step_ms": 1e3 * float(np.median(step_times)),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.platform()}",
    }
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    print(json.dumps({k: out[k] for k in ["mean_return", "std_return", "mean_step_ms", "median_step_ms"]}))


if __name__ == "__main__":
    main()
