#!/usr/bin/env python3
"""Side by side over many seeds: the reference code (tools/mcppi_ref/run_ref.py --seeds N) and
gprl-control (cargo run --release -p gprl-experiments --example blackbox_seeds -- N FILE).

For each function x method: median over seeds of f(mu_final) and of the reference's logged figure
(mean cost of the last iteration's samples), the fraction of seeds below the issue's threshold,
the fraction of consecutive 5-seed blocks whose median is below it, and a two-sided Mann-Whitney U
test of "same distribution of f(mu_final)". Writes the summary JSON (small; committed as
crates/control/tests/fixtures/blackbox_many_seeds.json).

Run: tools/.venv/bin/python tools/mcppi_ref/compare_seeds.py REF.json RUST.json OUT.json
"""
import json
import sys

import numpy as np
from scipy.stats import mannwhitneyu

THRESH = {"rosenbrock": 0.05, "rastrigin": 5.0}
NAMES = {"Cem": "cem", "Reps": "reps", "Lbps": "lbps", "Essps": "essps"}


def blocks(v, thr):
    b = [np.median(v[i : i + 5]) for i in range(0, len(v) - 4, 5)]
    return float(np.mean(np.array(b) < thr))


def main():
    ref = json.load(open(sys.argv[1]))
    rust = json.load(open(sys.argv[2]))["rows"]
    out = []
    print(
        f"{'function':11s} {'method':6s} | {'ref f(mu)':>9s} {'ref smpl':>9s} {'ref <thr':>8s} {'ref blk':>7s} |"
        f" {'our f(mu)':>9s} {'our smpl':>9s} {'our <thr':>8s} {'our blk':>7s} | MWU p"
    )
    for key, cell in ref.items():
        fn, alg = key.split("/")
        f, m = fn.lower(), NAMES[alg]
        thr = THRESH[f]
        ours = next(r for r in rust if r["function"] == f and r["method"] == m)
        rf = np.array([r["f_mean_final"] for r in cell["runs"]])
        rs = np.array([r["trace_mean_last"] for r in cell["runs"]])
        of = np.array(ours["final_costs"])
        os_ = np.array(ours["final_mean_sample_costs"])
        p = float(mannwhitneyu(rf, of, alternative="two-sided").pvalue)
        row = dict(
            function=f,
            method=m,
            threshold=thr,
            seeds=len(rf),
            reference=dict(
                median_final_cost=float(np.median(rf)),
                median_final_mean_sample_cost=float(np.median(rs)),
                fraction_below=float(np.mean(rf < thr)),
                fraction_of_5_seed_blocks_below=blocks(rf, thr),
                seeds_0_4_final_cost=rf[:5].tolist(),
                seeds_0_4_mean_sample_cost=rs[:5].tolist(),
            ),
            ours=dict(
                median_final_cost=float(np.median(of)),
                median_final_mean_sample_cost=float(np.median(os_)),
                fraction_below=float(np.mean(of < thr)),
                fraction_of_5_seed_blocks_below=blocks(of, thr),
                seeds_0_4_final_cost=of[:5].tolist(),
            ),
            mann_whitney_p=p,
        )
        out.append(row)
        R, O = row["reference"], row["ours"]
        print(
            f"{f:11s} {m:6s} | {R['median_final_cost']:9.4f} {R['median_final_mean_sample_cost']:9.4f}"
            f" {R['fraction_below']:8.2f} {R['fraction_of_5_seed_blocks_below']:7.2f} |"
            f" {O['median_final_cost']:9.4f} {O['median_final_mean_sample_cost']:9.4f}"
            f" {O['fraction_below']:8.2f} {O['fraction_of_5_seed_blocks_below']:7.2f} | {p:.3f}"
        )
    with open(sys.argv[3], "w") as fh:
        json.dump(dict(rows=out), fh, indent=1)


if __name__ == "__main__":
    main()
