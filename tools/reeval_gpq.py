#!/usr/bin/env python3
"""Re-evaluate a GP-Q run folder with another evaluation policy or prediction sample count,
without retraining: copies the run, edits `eval_exploration` (and, for a deep GP, `mc_samples`,
the prediction samples of every model) in config.toml and checkpoint.json, then runs
`gprl eval`. Used for the greedy-vs-Thompson figures of docs/design/gpq.md ("LunarLander probes").

Run: python3 tools/reeval_gpq.py RUN_DIR --policy greedy|thompson [--mc-samples S]
     [--episodes 30] [--gprl target/release/gprl]
Standard library only.
"""
import argparse
import json
import re
import shutil
import subprocess
import tempfile


def main():
    p = argparse.ArgumentParser()
    p.add_argument("run")
    p.add_argument("--policy", choices=["greedy", "thompson"], required=True)
    p.add_argument("--mc-samples", type=int, default=None)
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--gprl", default="target/release/gprl")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = f"{tmp}/run"
        shutil.copytree(a.run, d)
        ck = json.load(open(f"{d}/checkpoint.json"))
        ck["agent"]["config"]["eval_exploration"] = a.policy
        if a.mc_samples is not None:
            ck["agent"]["config"]["mc_samples"] = a.mc_samples
            for m in ck["agent"]["models"]:
                m["config"]["num_samples"] = a.mc_samples
        json.dump(ck, open(f"{d}/checkpoint.json", "w"))
        t = open(f"{d}/config.toml").read()
        t = re.sub(r'eval_exploration = "\w+"', f'eval_exploration = "{a.policy}"', t)
        if a.mc_samples is not None:
            t = re.sub(r"\nmc_samples = \d+", f"\nmc_samples = {a.mc_samples}", t)
        open(f"{d}/config.toml", "w").write(t)
        out = subprocess.run([a.gprl, "eval", "--run", d, "--episodes", str(a.episodes), "--json"],
                             check=True, capture_output=True, text=True).stdout
        r = json.loads(out.strip().splitlines()[-1])
        r["run"] = a.run
        r["policy"] = a.policy
        r["mc_samples"] = a.mc_samples
        print(json.dumps(r))


if __name__ == "__main__":
    main()
