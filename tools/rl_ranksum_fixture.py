#!/usr/bin/env python3
"""Reference values for gprl-rl's one-tailed Wilcoxon rank-sum (Mann-Whitney U) test.

Writes crates/rl/tests/fixtures/ranksum.json with scipy.stats.mannwhitneyu(x, y,
alternative='greater', method=M, use_continuity=True) for exact (no ties, small samples),
asymptotic (tie- and continuity-corrected) and 'auto' cases.
Run: tools/.venv/bin/python tools/rl_ranksum_fixture.py
"""
import json
import os

import numpy as np
import scipy
from scipy.stats import mannwhitneyu

rng = np.random.default_rng(20261212)
cases = []


def add(name, x, y, methods=("exact", "asymptotic", "auto")):
    x = [float(v) for v in x]
    y = [float(v) for v in y]
    has_ties = len(set(x + y)) < len(x + y)
    for m in methods:
        if m == "exact" and has_ties:
            continue
        r = mannwhitneyu(x, y, alternative="greater", method=m, use_continuity=True)
        cases.append({"name": name, "method": m, "x": x, "y": y,
                      "u": float(r.statistic), "p": float(r.pvalue)})


# Exact, no ties: equal sizes (where statrs is wrong), unequal sizes, extremes.
add("equal5", [1.3, 2.2, 5.1, 7.7, 9.0], [0.4, 1.0, 3.3, 4.4, 6.0])
add("equal8_separated", np.arange(8) + 10.5, np.arange(8))
add("equal8_reversed", np.arange(8), np.arange(8) + 10.5)
add("unequal3_7", [2.5, 8.1, 9.9], [0.1, 1.2, 3.4, 4.1, 5.5, 6.2, 7.3])
add("unequal10_4", rng.normal(1.0, 1.0, 10), rng.normal(0.0, 1.0, 4))
add("equal10_random", rng.normal(0.5, 1.0, 10), rng.normal(0.0, 1.0, 10))
add("single", [3.0], [1.0, 2.0, 4.0])
# Ties: asymptotic (and auto) only.
add("ties_small", [1, 2, 2, 3, 5], [2, 3, 3, 4, 1])
add("ties_cartpole", [500, 500, 500, 480, 500, 312, 500], [22, 19, 35, 500, 14, 22, 41])
add("all_500_vs_random", [500.0] * 10, [22.0, 17.0, 31.0, 12.0, 48.0, 22.0, 9.0, 15.0, 27.0, 33.0])
# Larger samples (30 evaluation episodes), continuous.
add("eval30", rng.normal(200.0, 100.0, 30), rng.normal(-180.0, 100.0, 30))
add("eval30_close", rng.normal(0.1, 1.0, 30), rng.normal(0.0, 1.0, 30))
add("eval30_int_ties", rng.integers(10, 40, 30), rng.integers(10, 40, 30))

out = os.path.join(os.path.dirname(__file__), "..", "crates", "rl", "tests", "fixtures", "ranksum.json")
with open(out, "w") as f:
    json.dump({"generator": "tools/rl_ranksum_fixture.py", "scipy": scipy.__version__,
               "alternative": "greater", "use_continuity": True, "cases": cases}, f, indent=1)
print(f"wrote {len(cases)} cases to {os.path.normpath(out)}")
