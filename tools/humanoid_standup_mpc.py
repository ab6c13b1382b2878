#!/usr/bin/env python3
"""The reference thesis's MPC experiment on MuJoCo HumanoidStandup-v5, through gprl's Python
package: LBPS with a GP action prior against MPPI and iCEM with coloured noise (Watson & Peters,
"Inferring smooth control: Monte Carlo posterior policy iteration with Gaussian processes",
CoRL 2022), planning on the true simulator.

Each planning iteration rolls its K sampled action sequences out on the env itself from MuJoCo's
saved integration state (`mj_getState` / `mj_setState`, `gprl.control.MujocoState`); the
planner (the iterations, the priors, the time shift) is gprl's Rust core through
`gprl.control.MPC`. Per method and seed one 250-step episode (the reference's episode length),
K = 64 samples, horizon H = 30 steps, 50 warm-start iterations, 1 iteration per step (LBPS 2,
anneal 0.5): the reference's MPC defaults. Reported per run: the return, smoothness Sm (lower is
smoother), power (mean ‖a_t‖), seconds per planning step.

Run (the gprl package and MuJoCo in the venv; `tools/setup_venv.sh`, then
`tools/.venv/bin/pip install .`):
    tools/.venv/bin/python tools/humanoid_standup_mpc.py --seeds 0-2 --out runs/humanoid-mpc
    (--steps / --samples / --horizon shorten it; --report DIR re-prints a written summary;
    rerunning into a folder with a summary.json.partial resumes it, skipping finished episodes)
Writes DIR/summary.json (every episode's return, Sm, power, timings, actions, rewards) and
DIR/humanoid_standup_mpc.png (reward per step and action norm per step, per method).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

METHODS = {
    # label: (method, prior, method options)
    "LBPS + GP (SE) prior": ("lbps", "gp-se", {}),
    "MPPI + coloured noise": ("mppi", "coloured", {}),
    "iCEM + coloured noise": ("icem", "coloured", {}),
}


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip() + f", {os.cpu_count()} cores"
    except OSError:
        pass
    return "unknown CPU"


def seeds_of(text):
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def table(summary):
    rows = ["| method | return (mean ± sd) | Sm | power | s / planning step | seeds |",
            "|---|---:|---:|---:|---:|---|"]
    for label, runs in summary["methods"].items():
        r = np.array([x["return"] for x in runs])
        sm = np.array([x["smoothness"] for x in runs])
        pw = np.array([x["power"] for x in runs])
        sps = np.median([np.median(x["plan_seconds"]) for x in runs])
        sd = r.std(ddof=1) if len(r) > 1 else 0.0
        rows.append(f"| {label} | {r.mean():.1f} ± {sd:.1f} | {sm.mean():.2f} | {pw.mean():.3f} "
                    f"| {sps:.3f} | {', '.join(str(x['seed']) for x in runs)} |")
    return "\n".join(rows)


def figure(summary, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for label, runs in summary["methods"].items():
        rew = np.array([x["rewards"] for x in runs if len(x["rewards"]) == len(runs[0]["rewards"])])
        norms = np.array([np.linalg.norm(np.asarray(x["actions"]), axis=1) for x in runs
                          if len(x["actions"]) == len(runs[0]["actions"])])
        t = np.arange(rew.shape[1])
        ax[0].plot(t, rew.mean(axis=0), label=label)
        ax[1].plot(t, norms[0], label=f"{label} (seed {runs[0]['seed']})", lw=0.8)
    ax[0].set(xlabel="step", ylabel="reward (mean over seeds)", title="HumanoidStandup-v5, MPC")
    ax[1].set(xlabel="step", ylabel="‖a_t‖", title="action norm (smoothness)")
    ax[0].legend(fontsize=8)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", default="0-2")
    p.add_argument("--steps", type=int, default=250)
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--horizon", type=int, default=30)
    p.add_argument("--warmstart", type=int, default=50)
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--out", default="runs/humanoid-mpc")
    p.add_argument("--report", default=None, help="re-print DIR/summary.json and redraw")
    a = p.parse_args()
    if a.report:
        s = json.load(open(os.path.join(a.report, "summary.json")))
        print(table(s))
        figure(s, os.path.join(a.report, "humanoid_standup_mpc.png"))
        return
    import gymnasium as gym

    import gprl  # noqa: F401  (the package; gprl.control below)
    from gprl.control import MPC

    if os.path.exists(os.path.join(a.out, "summary.json")):
        sys.exit(f"{a.out}/summary.json exists: choose another --out")
    os.makedirs(a.out, exist_ok=True)
    labels = [m for m in a.methods.split(",") if m]
    for m in labels:
        if m not in METHODS:
            sys.exit(f"unknown method {m!r} (known: {list(METHODS)})")
    summary = {"env": "HumanoidStandup-v5", "cpu": cpu_name(), "steps": a.steps,
               "samples": a.samples, "horizon": a.horizon, "warmstart_iters": a.warmstart,
               "started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), "methods": {}}
    partial_path = os.path.join(a.out, "summary.json.partial")
    if os.path.exists(partial_path):
        # Resume: keep the finished (seed, method) episodes of an interrupted run with the same
        # settings; a partial file written with other settings is an error, not a silent mix.
        old = json.load(open(partial_path))
        for key in ("env", "steps", "samples", "horizon", "warmstart_iters"):
            if old.get(key) != summary[key]:
                sys.exit(f"{partial_path} was written with {key} = {old.get(key)!r}, not "
                         f"{summary[key]!r}: choose another --out")
        summary["methods"] = old["methods"]
        summary["started"] = old["started"]
        summary.setdefault("cpus", [old["cpu"]])
        if summary["cpu"] not in summary["cpus"]:
            summary["cpus"].append(summary["cpu"])
        done = sum(len(v) for v in summary["methods"].values())
        print(f"resuming {partial_path}: {done} episodes already done", flush=True)
    for seed in seeds_of(a.seeds):
        for label in labels:
            if any(r["seed"] == seed for r in summary["methods"].get(label, [])):
                continue
            method, prior, opts = METHODS[label]
            env = gym.make("HumanoidStandup-v5")
            mpc = MPC(env, method, prior, samples=a.samples, horizon=a.horizon,
                      warmstart_iters=a.warmstart, **opts)
            t0 = time.perf_counter()
            ep = mpc.run_episode(seed=seed, steps=a.steps)
            wall = time.perf_counter() - t0
            env.close()
            rec = {"seed": seed, "return": ep["return"], "smoothness": ep["smoothness"],
                   "power": ep["power"], "plan_seconds": ep["plan_seconds"],
                   "warmstart_seconds": ep["warmstart_seconds"], "wall_s": wall,
                   "rollout_steps": ep["rollout_steps"], "steps": ep["steps"],
                   "rewards": ep["rewards"], "actions": np.asarray(ep["actions"]).tolist(),
                   "load": os.getloadavg()[0]}
            summary["methods"].setdefault(label, []).append(rec)
            print(f"seed {seed} {label}: return {ep['return']:.1f} Sm {ep['smoothness']:.2f} "
                  f"power {ep['power']:.3f} {np.median(ep['plan_seconds']):.3f} s/step "
                  f"({wall:.0f} s)", flush=True)
            tmp = os.path.join(a.out, "summary.json.tmp")
            with open(tmp, "w") as f:
                json.dump(summary, f)
            os.replace(tmp, os.path.join(a.out, "summary.json.partial"))
    summary["finished"] = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    tmp = os.path.join(a.out, "summary.json.tmp")
    with open(tmp, "w") as f:
        json.dump(summary, f)
    os.replace(tmp, os.path.join(a.out, "summary.json"))
    partial = os.path.join(a.out, "summary.json.partial")
    if os.path.exists(partial):
        os.remove(partial)
    print(table(summary))
    figure(summary, os.path.join(a.out, "humanoid_standup_mpc.png"))
    print(f"wrote {a.out}/summary.json and humanoid_standup_mpc.png ({summary['cpu']})")


if __name__ == "__main__":
    main()
