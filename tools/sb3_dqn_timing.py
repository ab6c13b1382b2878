#!/usr/bin/env python3
"""Back-to-back training-time comparison of gprl's DQN and Stable-Baselines3's DQN on
CartPole-v1 with the RL-Zoo hyperparameters (crates/experiments/configs/experiments/cartpole-dqn-mlp-5e4.toml: the
preset, ending with its learning budget of 50 176 steps, which is what SB3's learn(5e4) trains).

For each seed, interleaved (gprl, SB3, gprl, SB3, ...): one `gprl train --json` run and one
`tools/bench_sb3_dqn.py` run (one torch thread), each a fresh process. Reported per run:
training wall seconds as each measures it (gprl's summary `train_wall_s`; SB3's `learn()` wall)
and the child process CPU seconds (user + sys, whole process: gprl's includes start-up and its 30
evaluation episodes, SB3's includes importing torch; SB3's own `learn()` CPU time is printed too).
Ratios are SB3 / gprl per seed, then the median.

Run: nice -n 5 tools/.venv/bin/python tools/sb3_dqn_timing.py --seeds 0-4 --gprl target-dqn/release/gprl
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed(cmd):
    c0, t0 = child_cpu(), time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT).stdout
    return out, time.perf_counter() - t0, child_cpu() - c0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--gprl", default="target-dqn/release/gprl")
    p.add_argument("--config", default="crates/experiments/configs/experiments/cartpole-dqn-mlp-5e4.toml")
    p.add_argument("--out", default="runs/dqn-timing")
    a = p.parse_args()
    lo, hi = map(int, a.seeds.split("-")) if "-" in a.seeds else (int(a.seeds), int(a.seeds))
    os.makedirs(os.path.join(ROOT, a.out), exist_ok=True)
    rows = []
    for s in range(lo, hi + 1):
        run_dir = os.path.join(ROOT, a.out, f"gprl-s{s}")
        shutil.rmtree(run_dir, ignore_errors=True)
        out, wall, cpu = timed([a.gprl, "--json", "-q", "train", "--config", a.config,
                                "--seed", str(s), "--out", run_dir])
        summ = json.loads(out.strip().splitlines()[-1])["summary"]
        g = dict(seed=s, who="gprl", train_wall_s=summ["train_wall_s"], proc_wall_s=wall,
                 proc_cpu_s=cpu, steps=summ["train_steps"], eval_mean=summ["eval"]["mean_return"])
        out, wall, cpu = timed([sys.executable, os.path.join(HERE, "bench_sb3_dqn.py"),
                                "--seeds", str(s), "--threads", "1"])
        j = json.loads(out.strip().splitlines()[-1])
        b = dict(seed=s, who="sb3", train_wall_s=j["train_wall_s"], proc_wall_s=wall, proc_cpu_s=cpu,
                 learn_cpu_s=j["train_cpu_s"], steps=j["steps"], eval_mean=j["eval_mean_return"])
        for r in (g, b):
            print(json.dumps(r), flush=True)
        rows.append((g, b))
    wr = [b["train_wall_s"] / g["train_wall_s"] for g, b in rows]
    cr = [b["proc_cpu_s"] / g["proc_cpu_s"] for g, b in rows]
    lr = [b["learn_cpu_s"] / g["proc_cpu_s"] for g, b in rows]
    print(json.dumps({"ratio_train_wall_median": float(np.median(wr)), "ratio_train_wall": wr,
                      "ratio_proc_cpu_median": float(np.median(cr)), "ratio_proc_cpu": cr,
                      "ratio_sb3_learn_cpu_over_gprl_proc_cpu_median": float(np.median(lr))}))


if __name__ == "__main__":
    main()
