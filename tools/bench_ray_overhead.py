"""Ray's per-task overhead for gprl sweeps (docs/design/sweeps.md, "Scale on paper").

Starts a private local Ray instance on the loopback address (no dashboard, no usage stats) with
``--num-cpus`` CPUs and measures:

1. latency: ``--tasks`` no-op tasks one after another (submit, get, next), each taking a
   ~2 kB argument (a PlannedRun's size) and returning ``--payload-kb`` of text;
2. throughput: the same tasks submitted at once, wall / task;
3. with ``--plan DIR/ray-plan.json`` (written by ``gprl sweep run ... --backend ray``): each
   planned run in this process (``_gprl.run_planned_json``) and then as a Ray task, one at a time;
   the difference is the overhead a real run pays (scheduling, argument, a result of its real size).

    python tools/bench_ray_overhead.py --tasks 50 --payload-kb 2 --plan runs/s/ray-plan.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time


def noop(arg: str, payload_kb: int) -> str:
    return "x" * (payload_kb * 1024)


def run_planned(planned: str) -> str:
    from gprl import _gprl

    return _gprl.run_planned_json(planned)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--payload-kb", type=int, nargs="+", default=[2, 1024, 4096])
    ap.add_argument("--num-cpus", type=int, default=2)
    ap.add_argument("--plan", default=None)
    ap.add_argument("--repeat", type=int, default=2, help="passes over the plan's runs")
    args = ap.parse_args()

    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    # keep Ray on 127.0.0.1 (Ray 2.6x rewrites a loopback node address otherwise; sweeps.md)
    os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    import logging

    import ray

    t0 = time.perf_counter()
    ray.init(
        _node_ip_address="127.0.0.1",
        include_dashboard=False,
        num_cpus=args.num_cpus,
        logging_level=logging.WARNING,
        log_to_driver=False,
    )
    print(f"ray {ray.__version__}: init {time.perf_counter() - t0:.2f} s")
    task = ray.remote(num_cpus=1, max_retries=3, retry_exceptions=False)(noop)
    arg = "a" * 2048
    ray.get([task.remote(arg, 1) for _ in range(2 * args.num_cpus)])  # warm the workers
    for kb in args.payload_kb:
        lat = []
        for _ in range(args.tasks):
            t = time.perf_counter()
            ray.get(task.remote(arg, kb))
            lat.append(time.perf_counter() - t)
        t = time.perf_counter()
        ray.get([task.remote(arg, kb) for _ in range(args.tasks)])
        batch = (time.perf_counter() - t) / args.tasks
        print(
            f"no-op, {kb} kB result: latency median {1e3 * statistics.median(lat):.1f} ms "
            f"(p90 {1e3 * sorted(lat)[int(0.9 * len(lat))]:.1f} ms), "
            f"{args.tasks} at once: {1e3 * batch:.1f} ms wall / task on {args.num_cpus} CPUs"
        )

    if args.plan:
        from gprl import _gprl

        plan = json.load(open(args.plan))
        rtask = ray.remote(num_cpus=1, max_retries=3, retry_exceptions=False)(run_planned)
        # warm: the first task in each worker imports gprl (and Gymnasium)
        ray.get([rtask.remote(json.dumps(plan["runs"][0])) for _ in range(2 * args.num_cpus)])
        local, remote, sizes = [], [], []
        for _ in range(args.repeat):
            for r in plan["runs"]:
                s = json.dumps(r)
                t = time.perf_counter()
                out = _gprl.run_planned_json(s)
                local.append(time.perf_counter() - t)
                sizes.append(len(out))
                t = time.perf_counter()
                out2 = ray.get(rtask.remote(s))
                remote.append(time.perf_counter() - t)
                same = json.loads(out2)["files"]["checkpoint.json"] == json.loads(out)["files"]["checkpoint.json"]
                assert same, "a Ray task must give the in-process run's checkpoint"
        diff = [b - a for a, b in zip(local, remote)]
        ms = lambda x: f"{1e3 * x:.1f}"  # noqa: E731
        print(
            f"{len(local)} planned runs ({args.plan}): in process median "
            f"{ms(statistics.median(local))} ms, as a Ray task median "
            f"{ms(statistics.median(remote))} ms; overhead median {ms(statistics.median(diff))} ms "
            f"(min {ms(min(diff))}, max {ms(max(diff))}); "
            f"results {min(sizes) // 1024}-{max(sizes) // 1024} kB"
        )
    ray.shutdown()


if __name__ == "__main__":
    main()
