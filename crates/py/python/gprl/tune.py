"""Hyperparameter search with Optuna whose trials run as Ray tasks (docs/design/sweeps.md,
"The Optuna search").

A sweep file with a ``[search]`` table describes the study: its one preset, its ``[random]``
axes (the search space: ``uniform`` / ``log_uniform`` → ``suggest_float``, ``int`` →
``suggest_int``, ``choice`` → ``suggest_categorical``), its seeds (every trial runs each), the
objective (the report's metric, ``eval_mean`` by default: the mean over the trial's seeds of
each run's evaluation mean, maximised), the sampler (Optuna's ``TPESampler`` seeded by
``sampler_seed``) and the pruner (``SuccessiveHalvingPruner`` on env steps, fed by the solve
checks' mean returns).

Each (trial, seed) is one Ray task running one planned run in process through the extension
(``_gprl.run_planned_json`` with a check hook, one thread, the GIL released between checks), the
same task and hand-off as ``gprl sweep run --backend ray``. The study lives in a Ray actor pinned
to the driver's node, with Optuna's journal storage in the output folder; after every solve
check a task reports ``(steps, mean return)`` to it and learns whether to stop. A trial's
intermediate value is the mean over its seeds of each seed's latest check, reported at the
smallest of their steps whenever that advances (so once every seed has checked). A pruned run stops after that check, is
evaluated as usual and is kept with a ``pruned.json`` file.

The driver writes (all atomically): ``runs/<folder>`` for every run (the ordinary run folder),
``search.json`` (every trial: number, state, params, value, runs; the best trial),
``trials.csv``, ``best.toml`` (the preset's config with the best trial's values: a run file for
``gprl train`` / ``gprl compare`` / a sweep on fresh seeds), ``search-plan.json`` (the plan of the
finished trials' runs, from which ``gprl sweep run`` makes the same report as ``gprl compare``)
and ``optuna.journal``. Resumable: a second invocation reloads the study, re-enqueues the trials
that were running when it stopped (their finished runs are reused, not rerun) and runs trials
until ``trials`` have finished (complete or pruned). A folder of another search is refused.

Run it with ``gprl sweep run FILE --backend ray [--address A] --out DIR`` (which also writes the
report) or ``python -m gprl.tune run FILE --out DIR``. Events go to stdout as JSON lines
(``trial_started``, ``run_done``, ``run_failed``, ``trial_done``, ``end``), progress to stderr.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import signal
import sys
from typing import Any, Callable, Optional, TextIO

from gprl.sweep import (
    EXIT_INTERRUPTED,
    DriverError,
    _connect,
    _task_error,
    import_ray,
    one_line,
    runtime_env_for,
)

MANIFEST = "search-manifest.json"
JOURNAL = "optuna.journal"


def _atomic_write(path: str, text: str) -> None:
    tmp = f"{os.path.join(os.path.dirname(path), '.' + os.path.basename(path))}.tmp-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _encode_choice(v: Any) -> Any:
    """Optuna's categorical values are None, bool, int, float or str: a list or table (a network
    shape) goes in as its JSON text."""
    return v if v is None or isinstance(v, (bool, int, float, str)) else json.dumps(v)


def suggest(trial: Any, path: str, dist: dict[str, Any]) -> Any:
    """The value of axis ``path`` for an Optuna trial, from its sweep-file distribution."""
    (kind, arg), = dist.items()
    if kind == "uniform":
        return trial.suggest_float(path, float(arg[0]), float(arg[1]))
    if kind == "log_uniform":
        return trial.suggest_float(path, float(arg[0]), float(arg[1]), log=True)
    if kind == "int":
        return trial.suggest_int(path, int(arg[0]), int(arg[1]))
    if kind == "choice":
        coded = [_encode_choice(v) for v in arg]
        pick = trial.suggest_categorical(path, coded)
        return arg[coded.index(pick)]
    raise DriverError(f"axis {path}: unknown distribution {kind}")


def point_of_params(space: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
    """A trial's point (dotted path → config value) from its Optuna params."""
    out = {}
    for path, dist in space["axes"].items():
        (kind, arg), = dist.items()
        v = params[path]
        if kind == "choice":
            coded = [_encode_choice(c) for c in arg]
            v = arg[coded.index(v)]
        out[path] = v
    return out


class StudyKeeper:
    """The Optuna study and the pruning state of the running trials (a Ray actor on the driver's
    node; a plain object in the tests)."""

    def __init__(self, space: dict[str, Any], journal: str) -> None:
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.optuna = optuna
        self.space = space
        s = space["search"]
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend

        storage = JournalStorage(JournalFileBackend(journal))
        # The sampler's seed: sampler_seed for a new study; for a resumed one, mixed with the
        # number of trials it holds, so that a resumed search does not draw its first points
        # again (its random stream would otherwise restart where the first invocation began).
        try:
            held = len(optuna.load_study(study_name=space["name"], storage=storage).trials)
        except KeyError:
            held = 0
        seed = int(space["sampler_seed"])
        if held:
            seed = (seed * 1_000_003 + held) % 2**32
        sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=int(s["startup_trials"]))
        p = s["pruner"]
        if p["kind"] == "none":
            pruner: Any = optuna.pruners.NopPruner()
        else:
            pruner = optuna.pruners.SuccessiveHalvingPruner(
                min_resource=int(p["min_resource"]),
                reduction_factor=int(p["reduction_factor"]),
                min_early_stopping_rate=int(p["min_early_stopping_rate"]),
            )
        self.study = optuna.create_study(
            study_name=space["name"],
            storage=storage,
            sampler=sampler,
            pruner=pruner,
            direction="maximize",
            load_if_exists=True,
        )
        self.seeds: list[int] = [int(x) for x in space["seeds"]]
        self.live: dict[int, Any] = {}  # number -> optuna Trial
        self.checks: dict[int, dict[int, list[tuple[int, float]]]] = {}
        self.reported: dict[int, int] = {}
        self.pruned: set[int] = set()

    def recover(self) -> int:
        """Fail the trials an earlier invocation left running and enqueue their params again
        (their finished runs are then reused); returns how many."""
        T = self.optuna.trial.TrialState
        stale = [t for t in self.study.get_trials(deepcopy=False) if t.state == T.RUNNING]
        for t in stale:
            self.study.tell(t.number, state=T.FAIL)
            self.study.enqueue_trial(t.params, skip_if_exists=False)
        return len(stale)

    def finished(self) -> int:
        T = self.optuna.trial.TrialState
        return sum(
            1 for t in self.study.get_trials(deepcopy=False) if t.state in (T.COMPLETE, T.PRUNED)
        )

    def ask(self) -> tuple[int, dict[str, Any]]:
        t = self.study.ask()
        point = {path: suggest(t, path, d) for path, d in self.space["axes"].items()}
        self.live[t.number] = t
        self.checks[t.number] = {s: [] for s in self.seeds}
        self.reported[t.number] = -1
        return t.number, point

    def report(self, number: int, seed: int, steps: int, value: float) -> bool:
        """A seed's solve check; True: stop this run (the trial is pruned)."""
        if number in self.pruned:
            return True
        t = self.live.get(number)
        if t is None:
            return False
        per = self.checks[number]
        per[seed].append((int(steps), float(value)))
        if any(not c for c in per.values()):
            return False
        frontier = min(c[-1][0] for c in per.values())
        if frontier <= self.reported[number]:
            return False
        value = sum(c[-1][1] for c in per.values()) / len(per)
        if not math.isfinite(value):
            return False
        t.report(value, frontier)
        self.reported[number] = frontier
        if t.should_prune():
            self.pruned.add(number)
            return True
        return False

    def tell(
        self, number: int, value: Optional[float], failed: bool, attrs: dict[str, Any]
    ) -> str:
        """End a trial: its objective (the mean over its seeds), pruned, or failed, with user
        attributes (its run folders, point, per-seed values); returns its state's name."""
        T = self.optuna.trial.TrialState
        t = self.live.pop(number, None)
        if t is not None:
            for k, v in attrs.items():
                t.set_user_attr(k, v)
        if failed:
            self.study.tell(number, state=T.FAIL)
            state = "FAIL"
        elif number in self.pruned:
            self.study.tell(number, state=T.PRUNED)
            state = "PRUNED"
        else:
            self.study.tell(number, value)
            state = "COMPLETE"
        self.pruned.discard(number)
        return state

    def table(self) -> list[dict[str, Any]]:
        out = []
        for t in self.study.get_trials(deepcopy=False):
            out.append(
                {
                    "number": t.number,
                    "state": t.state.name,
                    "value": t.value,
                    "params": t.params,
                    "intermediate": sorted(t.intermediate_values.items()),
                    "user_attrs": t.user_attrs,
                }
            )
        return out


def tune_task(planned_json: str, keeper: Any, number: int, seed: int) -> str:
    """The body of one Ray task: run one trial's seed, reporting each solve check to the
    study's keeper (an actor handle), and return its run folder's files as JSON."""
    import ray

    from gprl import _gprl

    def on_check(steps: int, episode: int, mean_return: float) -> bool:
        return bool(ray.get(keeper.report.remote(number, seed, steps, mean_return)))

    return _gprl.run_planned_json(planned_json, on_check)


def _objective(files_json: str, metric: str) -> float:
    res = json.loads(json.loads(files_json)["files"]["result.json"])
    vals = res["eval_returns"] if metric == "eval_mean" else res["train_returns"]
    return sum(vals) / len(vals) if vals else float("nan")


def _finished_files(runs_dir: str, folder: str) -> Optional[str]:
    """The files of a finished run folder (as a task returns them), or None."""
    d = os.path.join(runs_dir, folder)
    if not os.path.isfile(os.path.join(d, "result.json")):
        return None
    files = {}
    for name in os.listdir(d):
        p = os.path.join(d, name)
        if os.path.isfile(p):
            with open(p, encoding="utf-8") as f:
                files[name] = f.read()
    return json.dumps({"folder": folder, "files": files})


def _checks_of(files_json: str) -> list[tuple[int, float]]:
    text = json.loads(files_json)["files"].get("checks.csv", "")
    rows = list(csv.DictReader(io.StringIO(text)))
    return [(int(r["total_steps"]), float(r["mean_return"])) for r in rows]


def _check_folder(out: str, space: dict[str, Any]) -> None:
    os.makedirs(out, exist_ok=True)
    p = os.path.join(out, MANIFEST)
    want = {"format": 1, "search": space["name"], "space": space}
    if os.path.exists(p):
        try:
            with open(p, encoding="utf-8") as f:
                have = json.load(f)
        except (OSError, ValueError) as e:
            raise DriverError(f"{p} does not parse ({e}): not a search folder") from None
        if have.get("search") != space["name"]:
            raise DriverError(
                f"{out} belongs to search {have.get('search')!r}, not {space['name']!r}: "
                "use another --out"
            )
        if json.dumps(have.get("space"), sort_keys=True) != json.dumps(space, sort_keys=True):
            raise DriverError(
                f"the search {space['name']!r} changed since {out} was started (its space, seeds "
                "or [search] table differ): use another --out, or restore the file"
            )
        return
    entries = [e for e in os.listdir(out) if not e.startswith(".")]
    if entries:
        raise DriverError(f"{out} is not empty and holds no search: use another --out")
    _atomic_write(p, json.dumps(want, indent=2, sort_keys=True))


def run(
    sweep: str,
    out: str,
    address: Optional[str] = None,
    trials: Optional[int] = None,
    quiet: bool = False,
    emit: Optional[Callable[[dict[str, Any]], None]] = None,
    stderr: TextIO = sys.stderr,
) -> int:
    """Run (or resume) the Optuna search of sweep file ``sweep`` into ``out`` (module docs);
    ``trials`` overrides ``[search] trials``. Returns 0, or 130 after Ctrl-C (the trials in
    flight are dropped and rerun by the next invocation). Fatal errors raise DriverError."""
    if emit is None:

        def emit(ev: dict[str, Any]) -> None:
            sys.stdout.write(json.dumps(ev) + "\n")
            sys.stdout.flush()

    from gprl import _gprl

    try:
        import optuna  # noqa: F401
    except ImportError as e:
        raise DriverError(f"Optuna is not installed here ({e}): pip install optuna") from None
    try:
        space = json.loads(_gprl.sweep_search_space_json(sweep))
    except (ValueError, OSError) as e:
        raise DriverError(one_line(str(e))) from None
    target = int(trials if trials is not None else space["search"]["trials"])
    if target < 1:
        raise DriverError(f"--trials {target}: must be at least 1")
    metric = space["metric"]
    seeds = [int(s) for s in space["seeds"]]
    out = os.path.abspath(out)
    _check_folder(out, space)
    runs_dir = os.path.join(out, "runs")
    os.makedirs(runs_dir, exist_ok=True)

    ray = import_ray(address)
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    stop = {"requested": False}

    def on_sigint(signum: int, frame: Any) -> None:
        if stop["requested"]:
            raise KeyboardInterrupt
        stop["requested"] = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    interrupted = False
    done = failed = reused = 0
    try:
        _connect(ray, address, quiet, runtime_env_for(address))
        node = ray.get_runtime_context().get_node_id()
        keeper = (
            ray.remote(num_cpus=0, max_restarts=0)(StudyKeeper)
            .options(scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False))
            .remote(space, os.path.join(out, JOURNAL))
        )
        recovered = ray.get(keeper.recover.remote())
        conc = space["search"].get("concurrency")
        if conc is None:
            cpus = int(ray.cluster_resources().get("CPU", 1))
            conc = max(1, cpus // max(1, len(seeds)))
        task = ray.remote(num_cpus=1, max_retries=3, retry_exceptions=False)(tune_task)
        finished = ray.get(keeper.finished.remote())
        if not quiet:
            stderr.write(
                f"[tune] {space['name']}: {finished}/{target} trials finished before"
                f"{f', {recovered} re-enqueued' if recovered else ''}; {conc} at a time, "
                f"{len(seeds)} seeds each -> {out}\n"
            )
        live: dict[int, dict[str, Any]] = {}
        pending: dict[Any, tuple[int, int]] = {}

        def start_trial() -> None:
            nonlocal reused
            number, point = ray.get(keeper.ask.remote())
            plan = json.loads(_gprl.sweep_plan_trials_json(sweep, json.dumps([point])))
            tr = {"point": point, "runs": {}, "files": {}, "errors": {}}
            live[number] = tr
            emit({"event": "trial_started", "trial": number, "point": point})
            for r in plan["runs"]:
                seed = int(r["seed"])
                tr["runs"][seed] = r
                have = _finished_files(runs_dir, r["folder"])
                if have is not None:
                    # reused from an earlier invocation: replay its checks to the pruner
                    for steps, v in _checks_of(have):
                        ray.get(keeper.report.remote(number, seed, steps, v))
                    tr["files"][seed] = have
                    reused += 1
                    continue
                pending[task.remote(json.dumps(r), keeper, number, seed)] = (number, seed)
            maybe_end(number)

        def maybe_end(number: int) -> None:
            nonlocal finished
            tr = live[number]
            if len(tr["files"]) + len(tr["errors"]) < len(tr["runs"]):
                return
            live.pop(number)
            seed_values = {s: _objective(f, metric) for s, f in sorted(tr["files"].items())}
            attrs = {
                "folders": [tr["runs"][s]["folder"] for s in sorted(tr["runs"])],
                "point": tr["point"],
                "seed_values": {str(s): v for s, v in seed_values.items()},
            }
            if tr["errors"]:
                attrs["errors"] = {str(s): e for s, e in tr["errors"].items()}
                state = ray.get(keeper.tell.remote(number, None, True, attrs))
                value = None
            else:
                value = sum(seed_values.values()) / len(seed_values)
                state = ray.get(keeper.tell.remote(number, value, False, attrs))
            if state != "FAIL":
                finished += 1
            emit({"event": "trial_done", "trial": number, "state": state, "value": value})
            if not quiet:
                v = "" if value is None else f" {metric} {value:.2f}"
                stderr.write(f"[tune] trial {number}: {state}{v} ({finished}/{target})\n")

        def collect(ref: Any) -> None:
            nonlocal done, failed
            number, seed = pending.pop(ref)
            tr = live[number]
            r = tr["runs"][seed]
            try:
                files = ray.get(ref)
                _gprl.write_run_files_json(runs_dir, files)
            except ray.exceptions.TaskCancelledError:
                return
            except Exception as e:
                failed += 1
                err = _task_error(ray, e)
                tr["errors"][seed] = err
                emit({"event": "run_failed", "id": r["id"], "trial": number, "error": err})
                maybe_end(number)
                return
            done += 1
            tr["files"][seed] = files
            emit({"event": "run_done", "id": r["id"], "trial": number, "seed": seed})
            maybe_end(number)

        while not stop["requested"]:
            while len(live) < conc and finished + len(live) < target and not stop["requested"]:
                start_trial()
            if not pending:
                if finished >= target or not live:
                    break
                continue
            refs = list(pending)
            ready, _ = ray.wait(refs, num_returns=1, timeout=0.25)
            if ready:
                ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
            for ref in ready:
                collect(ref)
        if stop["requested"]:
            interrupted = True
            for ref in list(pending):
                try:
                    ray.cancel(ref, force=True)
                except Exception:
                    pass
            pending.clear()
        table = ray.get(keeper.table.remote())
        _write_outputs(out, sweep, space, table, _gprl)
    finally:
        # (our handler stays until the end event is out: a late Ctrl-C only sets the flag)
        try:
            if "ray" in sys.modules and ray.is_initialized():
                ray.shutdown()
        except Exception:
            pass
    interrupted = interrupted or stop["requested"]
    try:
        emit(
            {
                "event": "end",
                "runs_done": done,
                "runs_reused": reused,
                "runs_failed": failed,
                "trials_finished": finished,
                "interrupted": interrupted,
            }
        )
    finally:
        signal.signal(signal.SIGINT, previous)
    return EXIT_INTERRUPTED if interrupted else 0


def _write_outputs(out: str, sweep: str, space: dict[str, Any], table: list, _gprl: Any) -> None:
    """search.json, trials.csv, search-plan.json and best.toml from the study's trials."""
    ended = [t for t in table if t["state"] in ("COMPLETE", "PRUNED")]
    complete = [t for t in ended if t["state"] == "COMPLETE" and t["value"] is not None]
    best = max(complete, key=lambda t: t["value"], default=None)
    points: list[dict[str, Any]] = []
    for t in ended:
        # a point drawn twice shares its runs (the same ids): plan it once
        p = t["user_attrs"].get("point") or point_of_params(space, t["params"])
        if all(json.dumps(p, sort_keys=True) != json.dumps(q, sort_keys=True) for q in points):
            points.append(p)
    doc = {
        "format": 1,
        "search": space["name"],
        "preset": space["preset"],
        "metric": space["metric"],
        "seeds": space["seeds"],
        "trials": table,
        "best": None
        if best is None
        else {
            "number": best["number"],
            "value": best["value"],
            "point": best["user_attrs"].get("point") or point_of_params(space, best["params"]),
            "seed_values": best["user_attrs"].get("seed_values"),
        },
    }
    _atomic_write(os.path.join(out, "search.json"), json.dumps(doc, indent=2))
    buf = io.StringIO()
    axes = sorted(space["axes"])
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["number", "state", "value", *axes, "last_step"])
    for t in table:
        last = t["intermediate"][-1][0] if t["intermediate"] else ""
        w.writerow([t["number"], t["state"], t["value"], *[t["params"].get(a) for a in axes], last])
    _atomic_write(os.path.join(out, "trials.csv"), buf.getvalue())
    if points:
        plan = json.loads(_gprl.sweep_plan_trials_json(sweep, json.dumps(points)))
        _atomic_write(os.path.join(out, "search-plan.json"), json.dumps(plan, indent=2))
    if best is not None:
        plan = json.loads(_gprl.sweep_plan_trials_json(sweep, json.dumps([doc["best"]["point"]])))
        _atomic_write(
            os.path.join(out, "best.toml"),
            _gprl.run_config_toml(json.dumps(plan["runs"][0]["config"])),
        )


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gprl.tune", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run or resume an Optuna search")
    r.add_argument("sweep", help="a sweep file with a [search] table (.toml) or a built-in name")
    r.add_argument("--out", required=True, help="the search folder (created or resumed)")
    r.add_argument("--address", default=None, help="a Ray cluster (HOST:PORT, ray://..., auto)")
    r.add_argument("--trials", type=int, default=None, help="override [search] trials")
    r.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        return run(a.sweep, a.out, a.address, a.trials, a.quiet)
    except DriverError as e:
        sys.stdout.write(json.dumps({"event": "error", "error": one_line(str(e))}) + "\n")
        sys.stderr.write(f"error: {one_line(str(e))}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
