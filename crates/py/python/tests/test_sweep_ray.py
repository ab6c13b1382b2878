"""The Ray backend of ``gprl sweep run`` (docs/design/sweeps.md, issue 15 items 3 and 6), on a
local Ray cluster that this module starts on the loopback address only and stops at the end.

Needs ``ray`` (skipped without it) and the ``gprl`` binary (``$GPRL_BIN``, else the repository's
``target/release/gprl`` or ``target/debug/gprl``; skipped without it). The driver is the
installed package's ``python -m gprl.sweep`` (``GPRL_PYTHON`` = this interpreter).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gprl
from gprl import _gprl

REPO = Path(__file__).resolve().parents[4]

# A sweep whose runs last a few seconds each, long enough to kill a worker in the middle of one.
SLOW_SWEEP = """
name = "slow"
presets = ["cartpole-dqn-mlp"]
seeds = 4

[set]
episodes = 2000
max_steps = 50000
eval_episodes = 2

[preset."cartpole-dqn-mlp".set]
"agent.learning_starts" = 1000
"agent.total_timesteps" = 50000
"agent.net_arch" = [64, 64]
"""


def _has_ray() -> bool:
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


needs_ray = pytest.mark.skipif(not _has_ray(), reason="ray is not installed")


def _gprl_bin() -> Path | None:
    for p in (
        os.environ.get("GPRL_BIN"),
        REPO / "target" / "release" / "gprl",
        REPO / "target" / "debug" / "gprl",
    ):
        if p and Path(p).is_file():
            return Path(p)
    return None


def test_importing_the_driver_needs_no_ray_and_does_nothing():
    code = (
        "import sys; sys.modules['ray'] = None\n"  # `import ray` raises ImportError
        "import gprl.sweep as s\n"
        "assert 'ray' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
        "print(s.PLAN_FORMAT)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"


def test_the_wrappers_refuse_bad_input(tmp_path):
    with pytest.raises(ValueError, match="json"):
        _gprl.run_planned_json("{not json")
    with pytest.raises(ValueError, match="json"):
        _gprl.write_run_files_json(str(tmp_path), '{"id": "x"}')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_env() -> dict[str, str]:
    """The environment of the cluster, the CLI and the driver: no usage stats; loopback only
    (Ray >= 2.5x turns `--node-ip-address=127.0.0.1` into the machine's outward address unless
    multi-node clusters are switched off, as they are on macOS and Windows); no token
    authentication (recent Ray turns it on by default; this cluster is reachable from this
    machine only)."""
    env = dict(os.environ)
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    env["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    env["RAY_AUTH_MODE"] = "disabled"
    env.pop("RAY_ADDRESS", None)
    return env


class Cluster:
    """A one-node Ray cluster on 127.0.0.1, started by ``ray start --head --block`` in its own
    process group (so that this test stops exactly the processes it started, never others')."""

    def __init__(self, tmp: Path, num_cpus: int = 2) -> None:
        self.port = _free_port()
        self.temp_dir = tmp
        self.address = f"127.0.0.1:{self.port}"
        ray_cli = Path(sys.executable).with_name("ray")
        cmd = [str(ray_cli)] if ray_cli.exists() else [sys.executable, "-m", "ray.scripts.scripts"]
        ports = {
            "--dashboard-agent-listen-port": _free_port(),
            "--dashboard-agent-grpc-port": _free_port(),
            "--runtime-env-agent-port": _free_port(),
            "--metrics-export-port": _free_port(),
        }
        base = _free_port() % 20000 + 20000
        cmd += [
            "start",
            "--head",
            "--block",
            "--node-ip-address=127.0.0.1",
            f"--port={self.port}",
            "--include-dashboard=false",
            "--disable-usage-stats",
            f"--num-cpus={num_cpus}",
            f"--temp-dir={tmp}",
            f"--min-worker-port={base}",
            f"--max-worker-port={base + 200}",
        ] + [f"{k}={v}" for k, v in ports.items()]
        self.log = open(tmp.parent / "ray-start.log", "w")
        self.proc = subprocess.Popen(
            cmd, env=_ray_env(), stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True
        )
        deadline = time.monotonic() + 90
        while True:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=1):
                    break
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(
                        "ray start failed: " + (tmp.parent / "ray-start.log").read_text()[-2000:]
                    )
                time.sleep(0.5)
        time.sleep(2)  # the raylet registers after the GCS listens

    def descendants(self) -> list[tuple[int, str]]:
        """(pid, command line) of every process below ``ray start``."""
        parent: dict[int, int] = {}
        cmdline: dict[int, str] = {}
        for d in os.listdir("/proc"):
            if not d.isdigit():
                continue
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
                ppid = int(stat.rsplit(")", 1)[1].split()[1])
                cmdline[int(d)] = (
                    Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8", "replace")
                )
            except (OSError, ValueError, IndexError):
                continue
            parent[int(d)] = ppid
        out = []
        for pid in parent:
            p = pid
            while p in parent and p not in (0, 1):
                p = parent[p]
                if p == self.proc.pid:
                    out.append((pid, cmdline.get(pid, "")))
                    break
        return out

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # our own group only
        except (ProcessLookupError, PermissionError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        self.log.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    if not _has_ray():
        pytest.skip("ray is not installed")
    tmp = tmp_path_factory.mktemp("raycluster") / "t"
    tmp.mkdir()
    c = Cluster(tmp)
    yield c
    c.stop()


@pytest.fixture(scope="module")
def gprl_bin():
    b = _gprl_bin()
    if b is None:
        pytest.skip("no gprl binary (cargo build --release -p gprl-cli, or set GPRL_BIN)")
    return b


def _sweep(gprl_bin, sweep, out, *extra, timeout=240):
    env = _ray_env()
    env["GPRL_PYTHON"] = sys.executable
    return subprocess.run(
        [str(gprl_bin), "sweep", "run", str(sweep), "--out", str(out), "--json", "-q", *extra],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _summary(proc) -> dict:
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no JSON summary; stdout={proc.stdout!r} stderr={proc.stderr[-3000:]!r}"
    return json.loads(lines[-1])


def _counts(v: dict) -> tuple[int, int, int]:
    return v["runs_done"], v["runs_skipped"], v["runs_failed"]


def _without_wall_times(csv: Path) -> list[list[str]]:
    rows = [line.split(",") for line in csv.read_text().splitlines()]
    keep = [i for i, h in enumerate(rows[0]) if not h.startswith("wall")]
    return [[r[i] for i in keep] for r in rows]


def _same_runs(a: Path, b: Path) -> int:
    """Assert that every run folder of sweep ``a`` equals ``b``'s: the checkpoint, config and
    updates bit for bit, the episodes but for their wall times, the training and evaluation
    returns. Returns the number of runs compared."""
    names = sorted(p.name for p in (a / "runs").iterdir() if not p.name.startswith("."))
    assert names == sorted(p.name for p in (b / "runs").iterdir() if not p.name.startswith("."))
    for n in names:
        ra, rb = a / "runs" / n, b / "runs" / n
        assert sorted(p.name for p in ra.iterdir()) == sorted(p.name for p in rb.iterdir()), n
        for f in ("checkpoint.json", "run.json", "config.toml", "updates.csv"):
            if (ra / f).exists():
                assert (ra / f).read_bytes() == (rb / f).read_bytes(), (n, f)
        assert _without_wall_times(ra / "episodes.csv") == _without_wall_times(rb / "episodes.csv"), n
        sa = json.loads((ra / "summary.json").read_text())
        sb = json.loads((rb / "summary.json").read_text())
        for s in (sa, sb):
            s["eval"].pop("wall_s", None)
        for k in ("eval", "train_steps", "train_mean_return", "q_at_start", "steps_to_solve"):
            assert sa.get(k) == sb.get(k), (n, k)
    return len(names)


@needs_ray
def test_the_smoke_sweep_on_ray_equals_the_local_backend_and_resumes(cluster, gprl_bin, tmp_path):
    local = _sweep(gprl_bin, "smoke", tmp_path / "local", "--backend", "local")
    assert local.returncode == 0, local.stderr
    assert _counts(_summary(local)) == (6, 0, 0)
    t0 = time.monotonic()
    on_ray = _sweep(gprl_bin, "smoke", tmp_path / "ray", "--backend", "ray", "--address", cluster.address)
    wall = time.monotonic() - t0
    assert on_ray.returncode == 0, on_ray.stderr[-3000:]
    v = _summary(on_ray)
    assert _counts(v) == (6, 0, 0), v
    assert v["backend"] == "ray"
    assert _same_runs(tmp_path / "ray", tmp_path / "local") == 6
    # the report's rows: the same numbers but for wall times and peak memory (of another process)
    measured = ("train_wall_s", "eval_wall_s", "peak_mem_mib", "time_to_solve_s", "energy_kj")

    def rows(d):
        runs = json.loads((d / "report" / "report.json").read_text())["runs"]
        return [{k: v for k, v in r.items() if k not in measured} for r in runs]

    assert rows(tmp_path / "ray") == rows(tmp_path / "local")
    # no temporary folder is left behind
    assert not [p for p in (tmp_path / "ray" / "runs").iterdir() if p.name.startswith(".")]
    print(f"smoke sweep on Ray: {wall:.1f} s wall for 6 runs (CLI, driver start and connection included)")
    # a second invocation runs nothing (the driver is not even started)
    again = _sweep(gprl_bin, "smoke", tmp_path / "ray", "--backend", "ray", "--address", cluster.address)
    assert again.returncode == 0, again.stderr[-3000:]
    assert _counts(_summary(again)) == (0, 6, 0)


@needs_ray
def test_killing_a_worker_mid_sweep_loses_no_run(cluster, gprl_bin, tmp_path):
    sweep = tmp_path / "slow.toml"
    sweep.write_text(SLOW_SWEEP)
    env = _ray_env()
    env["GPRL_PYTHON"] = sys.executable
    proc = subprocess.Popen(
        [str(gprl_bin), "sweep", "run", str(sweep), "--out", str(tmp_path / "ray"), "--json", "-q",
         "--backend", "ray", "--address", cluster.address],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    killed = None
    deadline = time.monotonic() + 120
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        busy = [pid for pid, cmd in cluster.descendants() if cmd.startswith("ray::run_task")]
        if busy:
            time.sleep(0.3)  # into the run (of about 3 s)
            try:
                os.kill(busy[0], signal.SIGKILL)
                killed = busy[0]
            except ProcessLookupError:
                continue
        time.sleep(0.1)
    out, err = proc.communicate(timeout=240)
    assert killed is not None, f"no busy Ray worker was seen; stderr={err[-3000:]}"
    assert proc.returncode == 0, err[-3000:]
    lines = [ln for ln in out.splitlines() if ln.startswith("{")]
    v = json.loads(lines[-1])
    assert _counts(v) == (4, 0, 0), v
    # the retried run equals a run that was never interrupted
    local = _sweep(gprl_bin, sweep, tmp_path / "local", "--backend", "local")
    assert local.returncode == 0, local.stderr
    assert _same_runs(tmp_path / "ray", tmp_path / "local") == 4


@needs_ray
def test_the_driver_reports_a_failing_run_and_goes_on(cluster, gprl_bin, tmp_path):
    # the CLI writes the plan (a sweep of the random preset, 3 seeds); run the driver directly
    # on a copy in which one run's id does not match its config: refused in the worker
    first = _sweep(gprl_bin, "smoke", tmp_path / "s", "--backend", "ray", "--address", cluster.address)
    assert first.returncode == 0, first.stderr[-3000:]
    plan = json.loads((tmp_path / "s" / "ray-plan.json").read_text())
    runs_dir = tmp_path / "other" / "runs"
    runs_dir.mkdir(parents=True)
    plan["runs_dir"] = str(runs_dir)
    plan["runs"] = plan["runs"][:3]
    plan["runs"][1]["id"] = "0123456789abcdef"
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(json.dumps(plan))
    env = _ray_env()
    # and ship the package through runtime_env, as for a remote cluster
    env["GPRL_RAY_RUNTIME_ENV"] = "ship"
    drv = subprocess.run(
        [sys.executable, "-m", "gprl.sweep", "run", "--plan", str(plan_file), "--address",
         cluster.address, "--quiet"],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert drv.returncode == 0, drv.stderr[-3000:]
    events = [json.loads(ln) for ln in drv.stdout.splitlines()]  # every stdout line is an event
    failed = [e for e in events if e["event"] == "run_failed"]
    assert len(failed) == 1 and failed[0]["id"] == "0123456789abcdef", events
    assert "does not match the run's config" in failed[0]["error"], failed
    assert events[-1] == {"event": "end", "runs_done": 2, "runs_failed": 1, "interrupted": False}
    assert len(list(runs_dir.iterdir())) == 2
    # the workers imported the copy Ray unpacked from the runtime_env's py_modules
    shipped = list(cluster.temp_dir.glob("session_*/runtime_resources/py_modules_files/*/gprl/sweep.py"))
    assert shipped, sorted(str(p) for p in cluster.temp_dir.glob("session_*/runtime_resources/*/*"))


@needs_ray
def test_an_unreachable_address_is_one_clear_error(gprl_bin, tmp_path):
    port = _free_port()  # nothing listens there
    p = _sweep(gprl_bin, "smoke", tmp_path / "s", "--backend", "ray", "--address", f"127.0.0.1:{port}",
               timeout=120)
    assert p.returncode == 1, p.stderr
    msg = _summary(p)["error"]
    assert "the Ray driver stopped: cannot reach the Ray cluster at 127.0.0.1:" in msg, msg
    # nothing ran
    assert not list((tmp_path / "s").glob("runs/*"))


def test_a_plan_of_another_format_or_version_is_refused(tmp_path):
    from gprl import sweep

    p = tmp_path / "plan.json"
    p.write_text(json.dumps({"format": 2, "runs": []}))
    with pytest.raises(sweep.DriverError, match="format 2"):
        sweep.load_plan(str(p))
    p.write_text(json.dumps({"format": 1, "gprl_version": "0.0.0", "runs_dir": "x", "runs": []}))
    with pytest.raises(sweep.DriverError, match="gprl 0.0.0"):
        sweep.load_plan(str(p))
    out = subprocess.run(
        [sys.executable, "-m", "gprl.sweep", "run", "--plan", str(tmp_path / "missing.json")],
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 1
    ev = json.loads(out.stdout.strip().splitlines()[-1])
    assert ev["event"] == "error" and "cannot read the plan file" in ev["error"]
    assert gprl.__version__ == _gprl.__version__


def _interrupt_after_the_first_run(args, env, out):
    """Start ``args`` (the CLI and its driver in one process group, as in a terminal), send the
    group SIGINT once the first run folder is in ``out/runs``, and return its (stdout, stderr)
    after checking that it exited 130."""
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if [p for p in out.glob("runs/*") if not p.name.startswith(".")]:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-3000:]
    return stdout, stderr


def _ray_sweep_command(gprl_bin, cluster, tmp_path, name, text, out_name):
    """`gprl sweep run` of the sweep file `text` on the test's cluster: (sweep, args, env, out)."""
    sweep = tmp_path / name
    sweep.write_text(text)
    env = _ray_env()
    env["GPRL_PYTHON"] = sys.executable
    out = tmp_path / out_name
    args = [str(gprl_bin), "sweep", "run", str(sweep), "--out", str(out), "--json", "-q",
            "--backend", "ray", "--address", cluster.address]
    return sweep, args, env, out


@needs_ray
def test_ctrl_c_keeps_the_finished_runs_and_the_next_invocation_runs_the_rest(cluster, gprl_bin, tmp_path):
    sweep, args, env, out = _ray_sweep_command(
        gprl_bin, cluster, tmp_path, "slow.toml", SLOW_SWEEP, "ray")
    _interrupt_after_the_first_run(args, env, out)
    kept = [p for p in (out / "runs").iterdir()]
    assert 1 <= len(kept) < 4, kept
    assert not [p for p in kept if p.name.startswith(".")], "a temporary folder was left behind"
    again = _sweep(gprl_bin, sweep, out, "--backend", "ray", "--address", cluster.address)
    assert again.returncode == 0, again.stderr[-3000:]
    done, skipped, failed = _counts(_summary(again))
    assert (done + skipped, failed) == (4, 0) and skipped >= len(kept), _summary(again)


# ---- the Optuna search (issue 15 item 4; docs/design/sweeps.md, "The Optuna search") ----


def _has_optuna() -> bool:
    try:
        import optuna  # noqa: F401
    except ImportError:
        return False
    return True


needs_optuna = pytest.mark.skipif(not _has_optuna(), reason="optuna is not installed")

SMOKE_SEARCH = REPO / "crates" / "experiments" / "configs" / "sweeps" / "smoke-optuna.toml"


def _trial_run(lr: float = 3e-3, batch: int = 32, seed: int = 0) -> dict:
    plan = json.loads(
        _gprl.sweep_plan_trials_json(
            "smoke-optuna", json.dumps([{"agent.learning_rate": lr, "agent.batch_size": batch}])
        )
    )
    return next(r for r in plan["runs"] if r["seed"] == seed)


def test_a_check_hook_sees_the_checks_and_stops_the_run():
    run = json.dumps(_trial_run())
    plain = json.loads(_gprl.run_planned_json(run))
    seen = []
    hooked = json.loads(_gprl.run_planned_json(run, lambda s, e, v: seen.append((s, e, v)) and False))
    assert hooked["files"]["checkpoint.json"] == plain["files"]["checkpoint.json"]
    assert len(seen) == len(plain["files"]["checks.csv"].splitlines()) - 1 >= 3
    cut = json.loads(_gprl.run_planned_json(run, lambda s, e, v: s >= seen[1][0]))
    assert json.loads(cut["files"]["pruned.json"])["steps"] == seen[1][0]
    assert len(cut["files"]["checks.csv"].splitlines()) == 3

    def boom(*_):
        raise KeyError("from the hook")

    with pytest.raises(KeyError, match="from the hook"):
        _gprl.run_planned_json(run, boom)
    with pytest.raises(ValueError, match="outside"):
        _gprl.sweep_plan_trials_json("smoke-optuna", json.dumps([{"agent.learning_rate": 1.0, "agent.batch_size": 32}]))
    with pytest.raises(ValueError, match="no \\[search\\]"):
        _gprl.sweep_search_space_json("smoke")


@needs_optuna
def test_the_keeper_reports_the_seed_mean_and_prunes_the_losers(tmp_path):
    from gprl.tune import StudyKeeper

    space = json.loads(_gprl.sweep_search_space_json("smoke-optuna"))
    space["search"]["pruner"].update(min_resource=100, reduction_factor=2)
    k = StudyKeeper(space, str(tmp_path / "j.journal"))
    n0, p0 = k.ask()
    assert set(p0) == {"agent.learning_rate", "agent.batch_size"}
    assert 1e-4 <= p0["agent.learning_rate"] <= 1e-2 and p0["agent.batch_size"] in (32, 64)
    # a value is reported once both seeds have checked: the mean of their latest checks, at the
    # smaller of their steps, whenever that advances
    assert k.report(n0, 0, 120, 50.0) is False
    assert k.study.trials[n0].intermediate_values == {}
    assert k.report(n0, 1, 150, 30.0) is False
    assert k.study.trials[n0].intermediate_values == {120: 40.0}
    assert k.report(n0, 0, 300, 90.0) is False and k.report(n0, 1, 310, 70.0) is False
    assert k.study.trials[n0].intermediate_values == {120: 40.0, 150: 60.0, 300: 80.0}
    assert k.tell(n0, 80.0, False, {"point": p0}) == "COMPLETE"
    # a worse trial is pruned at the first rung, and both of its seeds are told to stop
    n1, _ = k.ask()
    k.report(n1, 0, 110, 5.0)
    assert k.report(n1, 1, 130, 5.0) is True
    assert k.report(n1, 0, 200, 500.0) is True
    assert k.tell(n1, 5.0, False, {}) == "PRUNED"
    assert k.finished() == 2
    # a trial left running by a stopped driver is failed and enqueued again with its params
    n2, p2 = k.ask()
    k2 = StudyKeeper(space, str(tmp_path / "j.journal"))
    assert k2.recover() == 1
    n3, p3 = k2.ask()
    assert p3 == p2 and n3 != n2
    assert [t["state"] for t in k2.table()][:3] == ["COMPLETE", "PRUNED", "FAIL"]


def _tune(args, timeout=240):
    env = _ray_env()
    return subprocess.run(
        [sys.executable, "-m", "gprl.tune", "run", *[str(a) for a in args]],
        env=env, capture_output=True, text=True, timeout=timeout,
    )


@needs_ray
@needs_optuna
def test_the_optuna_search_runs_on_ray_resumes_extends_and_reports(cluster, gprl_bin, tmp_path):
    out = tmp_path / "tune"
    p = _sweep(gprl_bin, "smoke-optuna", out, "--backend", "ray", "--address", cluster.address)
    assert p.returncode == 0, p.stderr[-3000:]
    v = _summary(p)
    assert (v["trials_finished"], v["runs_done"], v["runs_failed"]) == (4, 8, 0), v
    search = json.loads((out / "search.json").read_text())
    assert len(search["trials"]) == 4
    best = search["best"]
    assert best["value"] == max(t["value"] for t in search["trials"] if t["state"] == "COMPLETE")
    assert v["best_trial"]["number"] == best["number"]
    # the report is gprl compare's, over every finished trial's runs
    report = json.loads((out / "report" / "report.json").read_text())
    assert len(report["runs"]) == 8
    # a trial's run equals the same planned run outside Ray, bit for bit
    plan = json.loads((out / "search-plan.json").read_text())
    r0 = plan["runs"][0]
    if not (out / "runs" / r0["folder"] / "pruned.json").exists():
        again = json.loads(_gprl.run_planned_json(json.dumps(r0)))
        assert (out / "runs" / r0["folder"] / "checkpoint.json").read_text() == again["files"]["checkpoint.json"]
    # best.toml is a run file of the best trial's values
    text = (out / "best.toml").read_text()
    assert f"learning_rate = {best['point']['agent.learning_rate']}" in text
    # a second invocation has nothing to do; --trials 6 extends the study by two trials
    again = _sweep(gprl_bin, "smoke-optuna", out, "--backend", "ray", "--address", cluster.address)
    assert again.returncode == 0, again.stderr[-3000:]
    assert (_summary(again)["trials_finished"], _summary(again)["runs_done"]) == (4, 0)
    more = _tune([SMOKE_SEARCH, "--out", out, "--address", cluster.address, "--trials", "6", "--quiet"])
    assert more.returncode == 0, more.stderr[-3000:]
    end = json.loads(more.stdout.splitlines()[-1])
    assert (end["trials_finished"], end["runs_done"]) == (6, 4), end
    assert len(json.loads((out / "search.json").read_text())["trials"]) == 6
    # the folder belongs to this search: another one, or a changed file, is refused
    other = tmp_path / "other.toml"
    other.write_text(SMOKE_SEARCH.read_text().replace("log_uniform = [1e-4, 1e-2]", "log_uniform = [1e-4, 1e-1]"))
    bad = _sweep(gprl_bin, other, out, "--backend", "ray", "--address", cluster.address)
    assert bad.returncode == 1
    assert "changed since" in _summary(bad)["error"], _summary(bad)
    local = _sweep(gprl_bin, "smoke-optuna", tmp_path / "l", "--backend", "local")
    assert local.returncode == 1 and "--backend ray" in _summary(local)["error"]
    assert not (tmp_path / "l").exists()


SLOW_SEARCH = """
name = "slow-optuna"
presets = ["cartpole-dqn-mlp"]
seeds = 2

[set]
episodes = 2000
max_steps = 30000
eval_episodes = 2
"agent.learning_starts" = 1000
"agent.total_timesteps" = 30000
"agent.net_arch" = [64, 64]
solve_check = { every_episodes = 20, episodes = 2, threshold = 475.0 }

[random]
"agent.learning_rate" = { log_uniform = [1e-4, 1e-2] }

[search]
trials = 3
startup_trials = 3
concurrency = 1
pruner = { kind = "none" }
"""


@needs_ray
@needs_optuna
def test_ctrl_c_stops_a_search_and_the_next_invocation_finishes_it(cluster, gprl_bin, tmp_path):
    sweep, args, env, out = _ray_sweep_command(
        gprl_bin, cluster, tmp_path, "slow-optuna.toml", SLOW_SEARCH, "tune")
    stdout, stderr = _interrupt_after_the_first_run(args, env, out)
    assert "run the same command again" in _summary(subprocess.CompletedProcess(args, 130, stdout, stderr))["error"]
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
    kept = len(list((out / "runs").iterdir()))
    assert kept >= 1
    first = json.loads((out / "search.json").read_text())["trials"]
    finished_first = sum(t["state"] == "COMPLETE" for t in first)
    again = _sweep(gprl_bin, sweep, out, "--backend", "ray", "--address", cluster.address)
    assert again.returncode == 0, again.stderr[-3000:]
    v = _summary(again)
    assert v["trials_finished"] == 3, v
    # the runs of the trial cut short are reused (runs_skipped), not rerun; in all 3 x 2 runs
    assert v["runs_skipped"] == kept - 2 * finished_first, (v, kept, finished_first)
    assert v["runs_done"] + v["runs_skipped"] + 2 * finished_first == 6, v
    states = [t["state"] for t in json.loads((out / "search.json").read_text())["trials"]]
    assert states.count("COMPLETE") == 3 and states.count("FAIL") <= 1, states
