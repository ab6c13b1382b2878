#!/usr/bin/env python3
"""Side-by-side comparison of gprl's SAC and Stable-Baselines3's SAC on Pendulum-v1 with RL-Zoo's
sac.yml hyperparameters (2e4 steps, learning rate 1e-3, SB3's defaults otherwise: the preset
crates/experiments/configs/pendulum-sac.toml), same seeds, same protocol: train, then 10
deterministic (mode) evaluation episodes of the final policy.

For each seed, interleaved (gprl, SB3, gprl, SB3, ...) so that both see the same machine load:
one `gprl train --preset pendulum-sac --seed S --json` run (a fresh process, single-threaded) and
one SB3 run in this process with one torch thread (`torch.set_num_threads(1)`; OMP / MKL threads
1). Recorded per run: the evaluation mean, the training wall seconds as each measures it (gprl's
summary `train_wall_s`, the training loop without the evaluation; SB3's `learn()` wall), the CPU
seconds (gprl: the whole child process, start-up and evaluation included; SB3: `learn()`'s
process time), the training env steps, and the load average.

Reported: mean ± sd (ddof 1) over the seeds' evaluation means, the one-sided Mann-Whitney p of
"gprl's seed means are stochastically smaller than SB3's" (scipy, alternative='less'; gprl is not
worse at p >= 0.05), and the wall (and CPU) time per env step ratios SB3 / gprl (per seed and
the median).

Run: tools/.venv/bin/python tools/sb3_sac_compare.py --seeds 0-9 --gprl target/release/gprl \\
         --out runs/sac-compare/pendulum.json
     (--sb3-only / --gprl-only run one side; --report FILE re-prints a written JSON.)
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch as th  # noqa: E402
from scipy.stats import mannwhitneyu  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# RL-Zoo sac.yml, Pendulum-v1 (SB3 defaults for everything else).
ZOO = dict(n_timesteps=20000, learning_rate=1e-3)


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip() + f", {os.cpu_count()} cores"
    except OSError:
        pass
    return "unknown CPU"


def run_sb3(seed, episodes):
    from stable_baselines3 import SAC
    from stable_baselines3.common.evaluation import evaluate_policy

    th.set_num_threads(1)
    load0 = os.getloadavg()[0]
    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, learning_rate=ZOO["learning_rate"], seed=seed, device="cpu",
                verbose=0)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=ZOO["n_timesteps"])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    eval_env = gym.make("Pendulum-v1")
    eval_env.reset(seed=10_000 + seed)
    returns, _ = evaluate_policy(model, eval_env, n_eval_episodes=episodes, deterministic=True,
                                 return_episode_rewards=True)
    return dict(seed=seed, who="sb3", eval_mean=float(np.mean(returns)),
                eval_returns=[float(r) for r in returns], train_wall_s=wall, train_cpu_s=cpu,
                steps=int(model.num_timesteps), load1=[load0, os.getloadavg()[0]])


def run_gprl(seed, gprl, out_dir, preset):
    run_dir = os.path.join(out_dir, f"gprl-{preset}-s{seed}")
    shutil.rmtree(run_dir, ignore_errors=True)
    load0 = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([gprl, "--json", "-q", "train", "--preset", preset, "--seed", str(seed),
                          "--out", run_dir], check=True, capture_output=True, text=True,
                         cwd=ROOT).stdout
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    summ = json.loads(out.strip().splitlines()[-1])["summary"]
    ev = summ["eval"]
    # The child's whole CPU time (start-up and its evaluation included: an upper bound).
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return dict(seed=seed, who="gprl", eval_mean=ev["mean_return"], eval_returns=ev["returns"],
                train_wall_s=summ["train_wall_s"], train_cpu_s=cpu, steps=summ["train_steps"],
                load1=[load0, os.getloadavg()[0]], run=os.path.relpath(run_dir, ROOT))


def summarise(rows):
    g = [r for r in rows if r["who"] == "gprl"]
    b = [r for r in rows if r["who"] == "sb3"]
    s = {}
    for name, rs in (("gprl", g), ("sb3", b)):
        if rs:
            m = np.array([r["eval_mean"] for r in rs])
            per_step = np.array([r["train_wall_s"] / r["steps"] for r in rs])
            cpu_step = np.array([r["train_cpu_s"] / r["steps"] for r in rs])
            s[name] = dict(seeds=[r["seed"] for r in rs], mean=float(m.mean()),
                           sd=float(m.std(ddof=1)) if len(m) > 1 else 0.0,
                           seed_means=m.tolist(), wall_s_per_step_median=float(np.median(per_step)),
                           cpu_s_per_step_median=float(np.median(cpu_step)),
                           train_wall_s_mean=float(np.mean([r["train_wall_s"] for r in rs])))
    if g and b:
        gm = [r["eval_mean"] for r in g]
        bm = [r["eval_mean"] for r in b]
        s["mann_whitney_p_gprl_worse"] = float(mannwhitneyu(gm, bm, alternative="less").pvalue)
        by_seed = {r["seed"]: r for r in b}
        ratios = [(by_seed[r["seed"]]["train_wall_s"] / by_seed[r["seed"]]["steps"])
                  / (r["train_wall_s"] / r["steps"]) for r in g if r["seed"] in by_seed]
        s["wall_per_step_ratio_sb3_over_gprl"] = ratios
        s["wall_per_step_ratio_median"] = float(np.median(ratios)) if ratios else None
        cpu = [(by_seed[r["seed"]]["train_cpu_s"] / by_seed[r["seed"]]["steps"])
               / (r["train_cpu_s"] / r["steps"]) for r in g if r["seed"] in by_seed]
        s["cpu_per_step_ratio_sb3_over_gprl"] = cpu
        s["cpu_per_step_ratio_median"] = float(np.median(cpu)) if cpu else None
    return s


def print_report(rep):
    s = rep["summary"]
    print(f"machine: {rep['machine']}; load average (1 min) during the runs: "
          f"{rep['load_range'][0]:.2f}-{rep['load_range'][1]:.2f}")
    for name in ("gprl", "sb3"):
        if name in s:
            x = s[name]
            print(f"{name:5s}: {x['mean']:8.1f} ± {x['sd']:6.1f} over {len(x['seeds'])} seeds; "
                  f"{x['wall_s_per_step_median'] * 1e3:.2f} ms wall, "
                  f"{x['cpu_s_per_step_median'] * 1e3:.2f} ms CPU / env step (medians), "
                  f"{x['train_wall_s_mean']:.0f} s per run")
    if "mann_whitney_p_gprl_worse" in s:
        print(f"one-sided Mann-Whitney p (gprl worse than SB3): {s['mann_whitney_p_gprl_worse']:.3f}")
        print(f"wall time per env step, SB3 / gprl: median {s['wall_per_step_ratio_median']:.2f} "
              f"(per seed {', '.join(f'{r:.2f}' for r in s['wall_per_step_ratio_sb3_over_gprl'])})")
        print(f"CPU time per env step, SB3 / gprl: median {s['cpu_per_step_ratio_median']:.2f}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--gprl", default="target/release/gprl")
    p.add_argument("--preset", default="pendulum-sac")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--out", default="runs/sac-compare/pendulum.json")
    p.add_argument("--sb3-only", action="store_true")
    p.add_argument("--gprl-only", action="store_true")
    p.add_argument("--report", help="print the report of a written JSON and exit")
    a = p.parse_args()
    if a.report:
        print_report(json.load(open(a.report)))
        return
    lo, hi = map(int, a.seeds.split("-")) if "-" in a.seeds else (int(a.seeds), int(a.seeds))
    out_path = os.path.join(ROOT, a.out)
    out_dir = os.path.dirname(out_path)
    os.makedirs(out_dir, exist_ok=True)
    rows = []
    for s in range(lo, hi + 1):
        if not a.sb3_only:
            rows.append(run_gprl(s, a.gprl, out_dir, a.preset))
            print(json.dumps({k: v for k, v in rows[-1].items() if k != "eval_returns"}), flush=True)
        if not a.gprl_only:
            rows.append(run_sb3(s, a.episodes))
            print(json.dumps({k: v for k, v in rows[-1].items() if k != "eval_returns"}), flush=True)
    loads = [x for r in rows for x in r["load1"]]
    rep = dict(made_by="tools/sb3_sac_compare.py", machine=cpu_name(),
               protocol="Pendulum-v1, RL-Zoo sac.yml (2e4 steps, lr 1e-3), final policy, "
                        f"{a.episodes} deterministic evaluation episodes, one thread each",
               load_range=[min(loads), max(loads)], torch=th.__version__,
               rows=rows, summary=summarise(rows))
    with open(out_path, "w") as f:
        json.dump(rep, f, indent=1)
    print_report(rep)
    print("wrote", os.path.relpath(out_path, ROOT))


if __name__ == "__main__":
    sys.exit(main())
