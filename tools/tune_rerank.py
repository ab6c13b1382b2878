#!/usr/bin/env python3
"""Re-evaluate the best trials of a finished Optuna search on more seeds (the winner's curse:
a search that ranks trials by 2 seeds picks the luckiest of them; docs/results.md, "Hyperparameter
search with Optuna on Ray").

Writes, into OUT: one run file per trial (`trial-N.toml`, the search's best.toml with that
trial's values) for the `top` complete trials of SEARCH_DIR/search.json, and `rerank.toml`, a
planned sweep of those run files on `--seeds` (fresh for the search). Then run it:

    python3 tools/tune_rerank.py --search runs/tune-lunar-dqn --top 6 --seeds 2,3,4 --out runs/tune-lunar-dqn-rerank
    gprl sweep run runs/tune-lunar-dqn-rerank/rerank.toml --out runs/tune-lunar-dqn-rerank/sweep --threads 2

Only the standard library: the run files are best.toml with the `[agent]` keys of each trial
replaced (every search axis of lunarlander-dqn-optuna is an `agent.` key).
"""
import argparse
import json
import os
import re


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return json.dumps(v)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--search", required=True, help="a finished search folder (search.json, best.toml)")
    p.add_argument("--top", type=int, default=6)
    p.add_argument("--seeds", required=True, help="comma-separated seeds, e.g. 2,3,4")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    doc = json.load(open(os.path.join(a.search, "search.json")))
    best = open(os.path.join(a.search, "best.toml")).read()
    trials = sorted((t for t in doc["trials"] if t["state"] == "COMPLETE"), key=lambda t: -t["value"])[: a.top]
    if not trials:
        raise SystemExit("no complete trial in search.json")
    os.makedirs(a.out, exist_ok=False)
    files = []
    for t in trials:
        point = t["user_attrs"]["point"]
        text = re.sub(r'^name = ".*"$', f'name = "trial-{t["number"]}"', best, count=1, flags=re.M)
        for path, v in point.items():
            table, key = path.split(".", 1)
            assert table == "agent", path
            text, n = re.subn(rf"^{re.escape(key)} = .*$", f"{key} = {toml_value(v)}", text, count=1, flags=re.M)
            assert n == 1, (path, t["number"])
        f = os.path.join(a.out, f"trial-{t['number']}.toml")
        header = f"# trial {t['number']} of {doc['search']}: {doc['metric']} {t['value']:.2f} on seeds {doc['seeds']}\n"
        open(f, "w").write(header + text)
        files.append(os.path.abspath(f))
        print(f"trial {t['number']}: {t['value']:.2f} -> {f}")
    seeds = [int(s) for s in a.seeds.split(",")]
    sweep = (
        f'# The top {len(files)} complete trials of {doc["search"]} on seeds {seeds} (tools/tune_rerank.py).\n'
        f'name = "{doc["search"]}-rerank"\n'
        f"presets = {json.dumps(files)}\n"
        f"seeds = {json.dumps(seeds)}\n\n[report]\nsuite = \"lunarlander\"\n"
    )
    open(os.path.join(a.out, "rerank.toml"), "w").write(sweep)
    print(f"wrote {os.path.join(a.out, 'rerank.toml')}")


if __name__ == "__main__":
    main()
