#!/usr/bin/env python3
"""Our DQN (a `gprl compare` report.json) against Stable-Baselines3's DQN (JSON lines from
tools/bench_sb3_dqn.py): per-seed evaluation means, a two-sided Wilcoxon rank-sum
(Mann-Whitney U) test on the per-seed means and on the pooled evaluation episodes, a two-sample
Kolmogorov-Smirnov test on the pooled episodes, solve counts and times to solve.

"Equal evaluation return" is read as: the rank-sum test does not reject equality (p > 0.05).
`--greater` adds the one-sided test "gprl's per-seed means are larger" (a tuned configuration
against SB3's); `--sb3-means A,B,...` takes SB3's per-seed means as numbers (seed order), e.g.
those docs/results.md records, instead of (or after) a JSON-lines file.
Prints markdown.

Run: tools/.venv/bin/python tools/sb3_dqn_compare.py --ours runs/X/report.json
     --preset cartpole-dqn-mlp --sb3 runs/sb3-dqn/Y.jsonl [--threshold 475] [--greater]
     [--sb3-means 172.7,201.4,...]
"""
import argparse
import json

import numpy as np
from scipy import stats


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--ours", required=True)
    p.add_argument("--preset", required=True)
    p.add_argument("--sb3", default=None)
    p.add_argument("--sb3-means", default=None)
    p.add_argument("--threshold", type=float, default=475.0)
    p.add_argument("--greater", action="store_true")
    a = p.parse_args()
    rep = json.load(open(a.ours))
    ours = sorted((r for r in rep["runs"] if r["preset"] == a.preset), key=lambda r: r["seed"])
    sb3 = sorted((json.loads(l) for l in open(a.sb3) if l.strip()), key=lambda r: r["seed"]) if a.sb3 else []
    if a.sb3_means:
        sb3 += [{"seed": i, "eval_mean_return": float(v), "time_to_solve_s": None, "train_wall_s": float("nan")}
                for i, v in enumerate(a.sb3_means.split(","))]
    if not ours or not sb3:
        raise SystemExit(f"no runs: {len(ours)} of preset {a.preset!r}, {len(sb3)} of SB3")
    o_means = np.array([np.mean(r["eval_returns"]) for r in ours])
    s_means = np.array([r["eval_mean_return"] for r in sb3])
    o_pool = np.concatenate([r["eval_returns"] for r in ours])
    s_pool = np.concatenate([r.get("eval_returns", []) for r in sb3])

    print(f"| seed (gprl / SB3) | gprl eval mean | SB3 eval mean | gprl time to solve (s) | SB3 time to solve (s) |")
    print("|---|---|---|---|---|")
    for i in range(max(len(ours), len(sb3))):
        o = ours[i] if i < len(ours) else None
        s = sb3[i] if i < len(sb3) else None
        f = lambda v: "—" if v is None else f"{v:.1f}"
        seed = f"{o['seed'] if o else '—'} / {s['seed'] if s else '—'}"
        print(f"| {seed} | {f(o_means[i] if o else None)} | {f(s['eval_mean_return'] if s else None)} "
              f"| {f(o['time_to_solve_s'] if o else None)} | {f(s['time_to_solve_s'] if s else None)} |")
    print()
    print(f"gprl: {len(o_means)} seeds, mean of seed means {o_means.mean():.1f} ± {o_means.std(ddof=1):.1f}, "
          f"median {np.median(o_means):.1f}, seeds >= {a.threshold:g}: {(o_means >= a.threshold).sum()}")
    print(f"SB3:  {len(s_means)} seeds, mean of seed means {s_means.mean():.1f} ± {s_means.std(ddof=1):.1f}, "
          f"median {np.median(s_means):.1f}, seeds >= {a.threshold:g}: {(s_means >= a.threshold).sum()}")
    u = stats.mannwhitneyu(o_means, s_means, alternative="two-sided")
    print(f"rank-sum (Mann-Whitney U, two-sided) on per-seed means: U = {u.statistic:.1f}, p = {u.pvalue:.3g}")
    if a.greater:
        g = stats.mannwhitneyu(o_means, s_means, alternative="greater")
        print(f"one-sided rank-sum, gprl > SB3, on per-seed means: U = {g.statistic:.1f}, p = {g.pvalue:.3g}")
    if len(s_pool):
        u2 = stats.mannwhitneyu(o_pool, s_pool, alternative="two-sided")
        ks = stats.ks_2samp(o_pool, s_pool)
        print(f"rank-sum on pooled episodes ({len(o_pool)} vs {len(s_pool)}; episodes of one seed are "
              f"not independent, so the per-seed test is the one to read): p = {u2.pvalue:.3g}; "
              f"KS: D = {ks.statistic:.3f}, p = {ks.pvalue:.3g}")
    ot = [r["time_to_solve_s"] for r in ours if r["time_to_solve_s"] is not None]
    st = [r["time_to_solve_s"] for r in sb3 if r["time_to_solve_s"] is not None]
    if ot or st:
        md = lambda v: f"{np.median(v):.1f}" if v else "—"
        print(f"solved (a solve check >= {a.threshold:g}): gprl {len(ot)}/{len(ours)} "
              f"(median time {md(ot)} s), SB3 {len(st)}/{len(sb3)} (median time {md(st)} s)")
    ow = np.array([r["train_wall_s"] for r in ours])
    sw = np.array([r["train_wall_s"] for r in sb3])
    print(f"train wall (s, as recorded by each; solve checks excluded): "
          f"gprl median {np.median(ow):.1f}, SB3 median {np.median(sw):.1f}")


if __name__ == "__main__":
    main()
