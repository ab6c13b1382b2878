"""Re-run the CSIL reference notebook's tabular experiment and print every cell of its table.

The notebook is soft_policy_iteration.ipynb of the CSIL reference repository (google-deepmind/csil,
Apache 2.0). This script runs the notebook's own code cells, from "Setup and define MDPs" to
"Report results", with the plotting stubbed out, once for each of the paper's two environments
(the notebook's flags: Sparse is SPARSE_INITIAL_STATES = True, EASY_REWARD = False; Dense is
SPARSE_INITIAL_STATES = False, EASY_REWARD = True), and prints one JSON object:

    {"jax": version, "table": {row: {"sparse-nominal": ..., "sparse-windy": ..., "dense-...": ...}},
     "demonstrations": {"sparse": {"steps": ..., "visited_pairs": [[s, a, count], ...]}, ...}}

with the rows of the notebook's table ("Greedy Soft Expert ", "Soft Expert ", "BC ", ...), full
precision. crates/imitation/src/tabular/table.rs (`jax_rerun`) holds its output, rounded to six
decimals, and crates/imitation/tests/tabular.rs compares gprl's table with it.

    pip install jax tabulate          # CPU JAX; the output in table.rs came from JAX 0.10.2
    python3 tools/csil_tabular_reference.py --notebook soft_policy_iteration.ipynb
    python3 tools/csil_tabular_reference.py --jax-fixture   # the Threefry draws of jax_random.rs

The two environments take about 10 minutes each on a 2-core machine (the notebook re-compiles
its jitted step at every call of soft_policy_iteration).
"""
import argparse
import json
import re
import sys
import types


class Anything:
    """Stands in for matplotlib / IPython objects: every attribute, call and index is another
    Anything, and unpacking gives two (``fig, ax = plt.subplots(...)``)."""

    def __getattr__(self, name):
        return Anything()

    def __call__(self, *args, **kwargs):
        return Anything()

    def __getitem__(self, key):
        return Anything()

    def __iter__(self):
        return iter([Anything(), Anything()])


def stub_modules():
    for name in ["matplotlib", "matplotlib.pyplot", "IPython", "IPython.display"]:
        module = types.ModuleType(name)
        module.__getattr__ = lambda attr: Anything()
        sys.modules[name] = module
    tqdm = types.ModuleType("tqdm")
    tqdm.tqdm = lambda iterable, *args, **kwargs: iterable
    sys.modules["tqdm"] = tqdm


def notebook_source(path):
    with open(path) as f:
        nb = json.load(f)
    cells = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = "".join(cell["source"])
        cells.append(src)
        if "Report results" in src.split("\n")[0]:
            break
    src = "\n\n".join(cells)
    # IPython magics are not Python.
    return "\n".join(l for l in src.split("\n") if not l.lstrip().startswith("%"))


def run(src, sparse):
    flags = (
        f"SPARSE_INITIAL_STATES = {sparse}\nEASY_REWARD = {not sparse}\n"
    )
    src, n = re.subn(
        r"^SPARSE_INITIAL_STATES = True\nEASY_REWARD = False\n", flags, src, flags=re.M
    )
    assert n == 1, "the notebook's environment flags were not found"
    scope = {"__name__": "notebook"}
    exec(compile(src, "soft_policy_iteration.ipynb", "exec"), scope)
    rows = {str(row[0]): (float(row[1]), float(row[2])) for row in scope["data"]}
    counts = scope["experience"].sum(0)
    pairs = [[int(s), int(a), int(counts[s, a])] for s, a in zip(*counts.nonzero())]
    return rows, {"steps": int(counts.sum()), "visited_pairs": pairs}


def jax_fixture():
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    key = jax.random.PRNGKey(0)
    out = {"jax": jax.__version__, "first_choice": int(jax.random.choice(key, jnp.arange(100), p=jnp.ones(100) / 100)), "steps": []}
    for _ in range(3):
        _, key = jax.random.split(key)
        out["steps"].append(
            {
                "key": [int(k) for k in key],
                "uniform": float(jax.random.uniform(key, dtype=jnp.float64)),
                "choice": int(jax.random.choice(key, jnp.arange(100), p=jnp.ones(100) / 100)),
            }
        )
    print(json.dumps(out))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--notebook", default="soft_policy_iteration.ipynb")
    parser.add_argument("--jax-fixture", action="store_true")
    args = parser.parse_args()
    if args.jax_fixture:
        jax_fixture()
        return
    stub_modules()
    import jax

    src = notebook_source(args.notebook)
    table, demos = {}, {}
    for task, sparse in [("sparse", True), ("dense", False)]:
        rows, demos[task] = run(src, sparse)
        for name, (nominal, windy) in rows.items():
            table.setdefault(name, {})[f"{task}-nominal"] = nominal
            table[name][f"{task}-windy"] = windy
        print(f"{task} done", file=sys.stderr)
    print(json.dumps({"jax": jax.__version__, "table": table, "demonstrations": demos}))


if __name__ == "__main__":
    main()
