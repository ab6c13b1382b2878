"""The Ray backend of ``gprl sweep run``: ``python -m gprl.sweep run --plan DIR/ray-plan.json``.

``gprl sweep run FILE --backend ray [--address A] --out DIR`` plans the sweep, checks ``DIR``,
writes the manifest and the pending runs to ``DIR/ray-plan.json``, and starts this driver, which
follows the hand-off contract of docs/design/sweeps.md:

- every pending run becomes one Ray task (``num_cpus=1``, ``max_retries=3``,
  ``retry_exceptions=False``: a worker that dies is retried, a run that fails is not) calling
  :func:`gprl._gprl.run_planned_json` in the worker process, single-threaded; the task returns the
  run folder's files in memory (a cluster has no shared file system);
- results stream back with ``ray.wait``; the driver publishes each folder atomically with
  :func:`gprl._gprl.write_run_files_json` and prints one JSON event line on stdout per run
  (``run_done`` / ``run_failed``) and ``end`` at the end, a progress bar on stderr;
- a fatal error (an unreachable address, a plan of another format or gprl version) is one
  ``{"event": "error", ...}`` line and exit status 1; Ctrl-C cancels the pending tasks, publishes
  the results already returned, prints ``end`` with ``"interrupted": true`` and exits 130.

The CLI reads the folders afterwards and writes the report; this driver never decides what is
finished and never writes a report.

**Where the runs go.** ``--address auto`` (or ``HOST:PORT`` of a cluster's head, or
``ray://HOST:10001`` through Ray Client) connects to a running cluster; no address starts a
private local Ray instance on the loopback address (``$RAY_ADDRESS`` is honoured when set), as
does ``--address local``.

**How the package reaches the workers.** On a cluster on this machine (a loopback address or
``auto``) the workers run the interpreter that started the cluster, which has the installed
package. For any other address the driver ships this package — the ``gprl`` folder with its
compiled extension (abi3: any CPython >= 3.9 on the same OS and architecture) — through Ray's
``runtime_env`` (``{"py_modules": [<gprl folder>]}``; Ray uploads it once per content hash). The
workers' Python still needs gprl's dependencies, ``numpy`` and ``gymnasium``. ``$GPRL_RAY_RUNTIME_ENV``
overrides the choice: ``ship`` (always ship the package), ``none`` (never), or a JSON object used
as the whole ``runtime_env`` (e.g. ``{"py_modules": ["/path/gprl"], "pip": ["gymnasium"]}``).

Importing this module has no side effects and does not import Ray (the CLI checks that
``import gprl.sweep`` works before it hands over); Ray is imported by :func:`run` only.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import sys
import time
from typing import Any, Callable, Optional, TextIO

PLAN_FORMAT = 1
EXIT_INTERRUPTED = 130


class DriverError(Exception):
    """A fatal error of the driver: reported as one ``{"event": "error"}`` line, exit status 1."""


def one_line(text: str, limit: int = 2000) -> str:
    """``text`` on one line (white space collapsed), at most ``limit`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def run_task(planned_json: str) -> str:
    """The body of one Ray task: run one planned run in this process (single-threaded, GIL
    released) and return its run folder's files as JSON. A failing run raises (``ValueError``,
    ``RuntimeError``, ``OSError``), which Ray hands back to the driver without retrying."""
    from gprl import _gprl

    return _gprl.run_planned_json(planned_json)


def load_plan(path: str) -> dict[str, Any]:
    """Read and check ``ray-plan.json`` (format 1, written by this gprl version)."""
    try:
        with open(path, encoding="utf-8") as f:
            plan = json.load(f)
    except OSError as e:
        raise DriverError(f"cannot read the plan file {path}: {e.strerror or e}") from None
    except ValueError as e:
        raise DriverError(f"the plan file {path} is not JSON: {e}") from None
    if not isinstance(plan, dict) or plan.get("format") != PLAN_FORMAT:
        fmt = plan.get("format") if isinstance(plan, dict) else None
        raise DriverError(
            f"the plan file {path} has format {fmt!r}; this driver reads format {PLAN_FORMAT}"
        )
    from gprl import _gprl

    if plan.get("gprl_version") != _gprl.__version__:
        raise DriverError(
            f"the plan file {path} was written by gprl {plan.get('gprl_version')}, "
            f"this driver is gprl {_gprl.__version__}"
        )
    for key in ("runs_dir", "runs"):
        if key not in plan:
            raise DriverError(f"the plan file {path} has no `{key}`")
    if not isinstance(plan["runs"], list):
        raise DriverError(f"the plan file {path}: `runs` is not a list")
    return plan


def _is_local_address(address: Optional[str]) -> bool:
    if address in (None, "", "auto", "local"):
        return True
    if address.startswith("ray://"):
        return False
    host = address.rsplit(":", 1)[0].strip("[]")
    return host in ("127.0.0.1", "localhost", "::1")


def runtime_env_for(address: Optional[str]) -> Optional[dict[str, Any]]:
    """The ``runtime_env`` of the sweep's tasks (module docs): ``None`` on a cluster of this
    machine, the ``gprl`` folder as a ``py_modules`` entry for any other address, or what
    ``$GPRL_RAY_RUNTIME_ENV`` says."""
    choice = os.environ.get("GPRL_RAY_RUNTIME_ENV", "").strip()
    pkg = os.path.dirname(os.path.abspath(__file__))
    if choice == "none":
        return None
    if choice == "ship":
        return {"py_modules": [pkg]}
    if choice:
        try:
            env = json.loads(choice)
        except ValueError as e:
            raise DriverError(f"GPRL_RAY_RUNTIME_ENV is neither ship, none nor JSON: {e}") from None
        if not isinstance(env, dict):
            raise DriverError("GPRL_RAY_RUNTIME_ENV must be a JSON object")
        return env
    return None if _is_local_address(address) else {"py_modules": [pkg]}


def _check_reachable(address: Optional[str], timeout_s: float = 5.0) -> None:
    """Fail fast, with one clear line, when ``HOST:PORT`` (or ``ray://HOST:PORT``) does not accept
    a TCP connection (Ray itself retries for a long while before it gives up)."""
    if address in (None, "", "auto", "local"):
        return
    hostport = address[len("ray://") :] if address.startswith("ray://") else address
    host, sep, port = hostport.rpartition(":")
    if not sep or not port.isdigit():
        raise DriverError(
            f"cannot reach the Ray cluster at {address}: expected HOST:PORT, ray://HOST:PORT or auto"
        )
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as e:
        raise DriverError(
            f"cannot reach the Ray cluster at {address}: {e.strerror or e} "
            f"(is a cluster running there? `ray start --head` starts one)"
        ) from None


def _connect(
    ray: Any, address: Optional[str], quiet: bool, runtime_env: Optional[dict[str, Any]]
) -> None:
    import logging

    _check_reachable(address)
    kwargs: dict[str, Any] = {
        "logging_level": logging.WARNING if quiet else logging.INFO,
        "log_to_driver": not quiet,
    }
    if runtime_env is not None:
        # the job's runtime_env (local folders are uploaded only at the job level)
        kwargs["runtime_env"] = runtime_env
    if address in (None, "", "local"):
        if address != "local" and os.environ.get("RAY_ADDRESS"):
            kwargs["address"] = os.environ["RAY_ADDRESS"]
        else:
            # a private local instance, on the loopback address only
            kwargs["_node_ip_address"] = "127.0.0.1"
            kwargs["include_dashboard"] = False
    else:
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except Exception as e:  # ConnectionError, RuntimeError, ValueError, ...
        where = address or os.environ.get("RAY_ADDRESS") or "a new local instance"
        raise DriverError(f"cannot reach the Ray cluster at {where}: {one_line(e, 500)}") from None


class _Progress:
    """A progress bar on stderr: tqdm when installed, else one plain line rewritten in place."""

    def __init__(self, total: int, enabled: bool, stream: TextIO) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.enabled, self.stream = enabled, stream
        self.bar = None
        self.t0 = time.monotonic()
        self.last = 0.0
        if enabled:
            try:
                from tqdm import tqdm  # type: ignore[import-not-found]

                self.bar = tqdm(total=total, unit="run", desc="ray sweep", file=stream)
            except ImportError:
                self.bar = None
                self._plain(force=True)

    def step(self, ok: bool) -> None:
        if ok:
            self.done += 1
        else:
            self.failed += 1
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        else:
            self._plain()

    def _plain(self, force: bool = False) -> None:
        now = time.monotonic()
        n = self.done + self.failed
        if not force and n < self.total and now - self.last < 0.2:
            return
        self.last = now
        self.stream.write(
            f"\r[ray] {n}/{self.total} runs (failed {self.failed}) {now - self.t0:.1f} s"
        )
        self.stream.flush()

    def close(self) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.close()
        else:
            self._plain(force=True)
            self.stream.write("\n")
            self.stream.flush()


def import_ray(address: Optional[str]) -> Any:
    """Import Ray for a driver connecting to ``address`` (None / ``local``: a private instance):
    on this machine Ray is kept on the loopback address (recent Ray turns 127.0.0.1 into the
    machine's outward address unless multi-node clusters are off), and a private instance sends
    no usage statistics. Raises DriverError without Ray."""
    private = address == "local" or (address in (None, "") and not os.environ.get("RAY_ADDRESS"))
    if private or (address not in (None, "", "auto", "local") and _is_local_address(address)):
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    if private:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    try:
        import ray
    except ImportError as e:
        raise DriverError(f"Ray is not installed here ({e}): pip install ray") from None
    return ray


def _task_error(ray: Any, e: BaseException) -> str:
    """The one-line error of a task that raised: the run's own message when it failed, Ray's
    when its worker died more often than ``max_retries`` allows."""
    if isinstance(e, ray.exceptions.RayTaskError):
        cause = getattr(e, "cause", None)
        if cause is not None:
            return one_line(f"{type(cause).__name__}: {cause}")
    return one_line(f"{type(e).__name__}: {e}")


def run(
    plan_path: str,
    address: Optional[str] = None,
    quiet: bool = False,
    emit: Optional[Callable[[dict[str, Any]], None]] = None,
    stderr: TextIO = sys.stderr,
) -> int:
    """Run the plan file's runs on Ray (module docs); return the exit status (0, or 130 after
    Ctrl-C). Fatal errors raise :class:`DriverError`. ``emit`` receives each event (default:
    one JSON line on stdout)."""
    if emit is None:

        def emit(ev: dict[str, Any]) -> None:
            sys.stdout.write(json.dumps(ev) + "\n")
            sys.stdout.flush()

    plan = load_plan(plan_path)
    if address is None:
        address = plan.get("address") or None
    runs: list[dict[str, Any]] = plan["runs"]
    runs_dir = str(plan["runs_dir"])
    num_cpus = float(plan.get("num_cpus_per_task", 1))
    max_retries = int(plan.get("max_retries", 3))
    runtime_env = runtime_env_for(address)
    from gprl import _gprl

    ray = import_ray(address)

    stop = {"requested": False}

    def on_sigint(signum: int, frame: Any) -> None:
        if stop["requested"]:
            raise KeyboardInterrupt  # a second Ctrl-C: stop at once
        stop["requested"] = True

    previous = signal.signal(signal.SIGINT, on_sigint)
    done = failed = 0
    interrupted = False
    try:
        _connect(ray, address, quiet, runtime_env)
        task = ray.remote(num_cpus=num_cpus, max_retries=max_retries, retry_exceptions=False)(
            run_task
        )
        pending: dict[Any, dict[str, Any]] = {}
        for r in runs:
            pending[task.remote(json.dumps(r))] = r
        progress = _Progress(len(runs), not quiet, stderr)

        def collect(ref: Any) -> None:
            nonlocal done, failed
            r = pending.pop(ref)
            try:
                files = ray.get(ref)
            except ray.exceptions.TaskCancelledError:
                return  # cancelled after Ctrl-C: not started or stopped, nothing to report
            except Exception as e:
                failed += 1
                progress.step(False)
                emit({"event": "run_failed", "id": r["id"], "error": _task_error(ray, e)})
                return
            try:
                _gprl.write_run_files_json(runs_dir, files)
            except (OSError, ValueError) as e:
                failed += 1
                progress.step(False)
                emit(
                    {
                        "event": "run_failed",
                        "id": r["id"],
                        "error": one_line(f"cannot publish its folder: {e}"),
                    }
                )
                return
            done += 1
            progress.step(True)
            emit({"event": "run_done", "id": r["id"]})

        while pending and not stop["requested"]:
            refs = list(pending)
            ready, _ = ray.wait(refs, num_returns=1, timeout=0.25)
            if ready:
                ready, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
            for ref in ready:
                collect(ref)
        if stop["requested"] and pending:
            interrupted = True
            # publish what already returned, cancel the rest (force: a run in flight is in Rust
            # with the GIL released and would only see a KeyboardInterrupt when it ends)
            refs = list(pending)
            ready, rest = ray.wait(refs, num_returns=len(refs), timeout=0)
            for ref in rest:
                try:
                    ray.cancel(ref, force=True)
                except Exception:
                    pass
            for ref in ready:
                collect(ref)
            for ref in list(pending):
                pending.pop(ref)
        elif stop["requested"]:
            interrupted = True
        progress.close()
    finally:
        signal.signal(signal.SIGINT, previous)
        try:
            if "ray" in sys.modules and ray.is_initialized():
                ray.shutdown()
        except Exception:
            pass
    emit({"event": "end", "runs_done": done, "runs_failed": failed, "interrupted": interrupted})
    return EXIT_INTERRUPTED if interrupted else 0


def main(argv: Optional[list[str]] = None) -> int:
    """``python -m gprl.sweep run --plan FILE [--address A] [--quiet]``."""
    parser = argparse.ArgumentParser(
        prog="python -m gprl.sweep",
        description="The Ray driver of `gprl sweep run --backend ray` (docs/design/sweeps.md).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run the pending runs of a ray-plan.json on Ray")
    p.add_argument("--plan", required=True, help="DIR/ray-plan.json, written by gprl sweep run")
    p.add_argument("--address", default=None, help="auto, HOST:PORT or ray://HOST:PORT")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no Ray log lines")
    args = parser.parse_args(argv)

    # The events go to the original stdout; everything else that would print there (Ray's log
    # lines, worker output forwarded to the driver) goes to stderr, so no event line is split.
    events = os.fdopen(os.dup(1), "w", buffering=1, encoding="utf-8")
    os.dup2(2, 1)
    sys.stdout = sys.stderr

    def emit(ev: dict[str, Any]) -> None:
        events.write(json.dumps(ev) + "\n")
        events.flush()

    try:
        return run(args.plan, args.address, args.quiet, emit=emit)
    except DriverError as e:
        emit({"event": "error", "error": one_line(str(e))})
        return 1
    except KeyboardInterrupt:
        emit({"event": "end", "runs_done": 0, "runs_failed": 0, "interrupted": True})
        return EXIT_INTERRUPTED
    except Exception as e:  # anything unforeseen is still one error line, not a traceback
        emit({"event": "error", "error": one_line(f"{type(e).__name__}: {e}")})
        return 1


if __name__ == "__main__":
    sys.exit(main())
