"""Compare two gprl report JSONs (`gprl compare ... --out DIR`: DIR/report.json, DIR/blackbox.json),
ignoring wall-time / memory / energy / path fields; exit 1 on any other difference.

    python3 tools/compare_reports.py runs/a/report.json runs/b/report.json

Used to show that a refactoring leaves every figure identical (docs/design/architecture.md)."""
import json, sys
SKIP = ("wall", "mem", "energy", "machine", "figures")
def skip(k):
    return k.endswith("_s") or k.startswith("ms_") or k.endswith("_ms") or k in ("out",) or any(s in k for s in SKIP)
def strip(x, key=""):
    if isinstance(x, dict):
        return {k: strip(v, k) for k, v in x.items() if not skip(k)}
    if isinstance(x, list):
        return [strip(v, key) for v in x]
    return x
a, b = (strip(json.load(open(p))) for p in sys.argv[1:3])
def diff(x, y, path="$"):
    n = 0
    if type(x) != type(y):
        print("type", path); return 1
    if isinstance(x, dict):
        for k in set(x) | set(y):
            if k not in x or k not in y: print("key", path, k); n += 1
            else: n += diff(x[k], y[k], path + "." + k)
    elif isinstance(x, list):
        if len(x) != len(y): print("len", path, len(x), len(y)); return 1
        for i, (u, v) in enumerate(zip(x, y)): n += diff(u, v, f"{path}[{i}]")
    elif x != y:
        print("value", path, x, y); n += 1
    return n
n = diff(a, b)
print("differences:", n)
sys.exit(1 if n else 0)
