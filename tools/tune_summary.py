#!/usr/bin/env python3
"""The figures docs quote about a finished Optuna search folder (`gprl sweep run SEARCH --backend
ray --out DIR`): trials by state, the complete trials' values, how many runs were pruned, the env
steps trained against a search without pruning, the workers' summed training wall time, and the
training wall time of the runs that were not pruned. Standard library only.

Run: python3 tools/tune_summary.py --search runs/tune-lunar-dqn
"""
import argparse
import collections
import glob
import json
import os


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--search", required=True)
    a = p.parse_args()
    doc = json.load(open(os.path.join(a.search, "search.json")))
    states = collections.Counter(t["state"] for t in doc["trials"])
    print(f"search {doc['search']}: {len(doc['trials'])} trials {dict(states)}, seeds {doc['seeds']}")
    done = sorted((t for t in doc["trials"] if t["state"] == "COMPLETE"), key=lambda t: -t["value"])
    print("complete: " + ", ".join(f"{t['value']:.1f} (trial {t['number']})" for t in done))
    if doc.get("best"):
        print(f"best: trial {doc['best']['number']}, {doc['best']['value']:.1f}, per seed {doc['best']['seed_values']}")
    budget = steps = 0
    wall = 0.0
    pruned, full = 0, []
    for r in glob.glob(os.path.join(a.search, "runs", "*", "result.json")):
        d = os.path.dirname(r)
        res = json.load(open(r))
        cfg = json.load(open(os.path.join(d, "run.json")))["config"]
        budget += cfg["max_steps"]
        steps += res["train_steps"]
        wall += res["train_wall_s"]
        if os.path.exists(os.path.join(d, "pruned.json")):
            pruned += 1
        else:
            full.append(res["train_wall_s"])
    n = len(glob.glob(os.path.join(a.search, "runs", "*", "result.json")))
    print(f"runs: {n}, pruned {pruned}; env steps trained {steps} of {budget} "
          f"({100 * (1 - steps / budget):.0f} % saved by the pruner); training wall summed {wall:.0f} s")
    print("training wall of the runs not pruned (s): " + ", ".join(f"{w:.0f}" for w in sorted(full)))


if __name__ == "__main__":
    main()
