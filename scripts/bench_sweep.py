"""Sweep throughput on a Dask LocalCluster against the same tasks in one process.

    python scripts/bench_sweep.py [--workers 2] [--problems 200] [--planner astar]
                                  [--no-classify] [--json PATH]

1. Throughput: ``--problems`` Moving AI problems of ``maze512-1-1`` (every other
   problem of buckets 30 to 69: tasks of 20-300 ms), one planner each, run in this
   process (``workers=0``) and then on a LocalCluster of ``--workers`` worker
   processes started beforehand; the ratio of the wall times. The rows of both runs
   are checked equal (less time and worker).
2. Scheduler overhead per task in CPU seconds, which the machine's load does not
   change: (CPU of the workers + CPU of the client and scheduler - CPU of the run
   in one process) / tasks, with warm workers (hdplan imported, the map loaded);
   and the wall time per task of 160 tiny tasks (arena.map, ~1 ms), one per Dask task.
3. Classification: ``hdplan sample``'s grid of the default scene at l = 7 (128^3)
   with the local batch (mujoco.batch on all cores) and on the cluster, both into
   fresh cache folders, checked bit for bit equal.

Timings on a shared machine are taken under whatever load it has: both sides of
each ratio run in this one process, one after the other.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from hdplan.sweeps import (
    RUN_FIELDS,
    ProblemSource,
    build_tasks,
    option_grid,
    read_rows,
    run_tasks,
    scenario_problems,
)
from hdplan.sweeps.cluster import classify_on_cluster, dask_client
from hdplan.targets import benchmarks_dir


def _rows(path: Path) -> dict[str, dict[str, Any]]:
    return {
        r["key"]: {k: v for k, v in r.items() if k not in RUN_FIELDS} for r in read_rows(path).rows
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--problems", type=int, default=200)
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--no-classify", action="store_true", help="skip the classification part")
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args()

    bench = benchmarks_dir()
    maze = bench / "maze512-1-1.map"
    probs = scenario_problems(maze, "30:69")[::2][: args.problems]
    tasks = build_tasks(
        [maze], ProblemSource(problems=tuple(probs)), option_grid([args.planner], {})
    )
    tiny = build_tasks(
        [bench / "arena.map"], ProblemSource(scenarios="all"), option_grid(["astar"], {})
    )[:200]
    out: dict[str, Any] = {"load": os.getloadavg(), "workers": args.workers}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        c0, t0 = _cpu(), time.perf_counter()
        run_tasks(tasks, d / "serial.jsonl", workers=0, progress=False)
        serial, serial_cpu = time.perf_counter() - t0, _cpu() - c0
        with dask_client(workers=args.workers) as client:
            client.wait_for_workers(args.workers)
            pids = list(client.run(os.getpid).values())
            t0 = time.perf_counter()
            run_tasks(tiny, d / "tiny.jsonl", client=client, batch=1, progress=False)
            tiny_wall = time.perf_counter() - t0  # also imports hdplan on the workers
            run_tasks(
                tasks[:: len(tasks) // 4][:4],
                d / "warm.jsonl",
                client=client,
                batch=1,
                progress=False,
            )  # loads the maze on every worker
            w0, c0, t0 = _cpu(pids), _cpu(), time.perf_counter()
            run_tasks(tasks, d / "dask.jsonl", client=client, progress=False)
            dask = time.perf_counter() - t0
            client_cpu, workers_cpu = _cpu() - c0, _cpu(pids) - w0
            if not args.no_classify:
                out.update(_classify(client, d))
        same = _rows(d / "serial.jsonl") == _rows(d / "dask.jsonl")
        times = [r["time"] for r in read_rows(d / "serial.jsonl").rows]
    n = len(tasks)
    overhead = (client_cpu + workers_cpu - serial_cpu) / n
    out.update(
        tasks=n,
        planner=args.planner,
        serial_s=serial,
        dask_s=dask,
        speedup=serial / dask,
        same_rows=same,
        serial_cpu_s=serial_cpu,
        client_cpu_s=client_cpu,
        workers_cpu_s=workers_cpu,
        median_task_s=statistics.median(times),
        overhead_cpu_per_task_s=overhead,
        tiny_tasks=len(tiny),
        tiny_wall_per_task_s=tiny_wall / len(tiny),
    )
    print(
        f"load average at the start: {', '.join(f'{x:.2f}' for x in out['load'])} "
        f"(on {os.cpu_count()} cores)"
    )
    print(
        f"{n} maze512 problems, {args.planner}, batches sized to ~0.5 s: one "
        f"process {serial:.1f} s wall, {args.workers} Dask workers {dask:.1f} s wall: "
        f"{serial / dask:.2f}x; rows equal: {same}"
    )
    print(
        f"CPU: one process {serial_cpu:.1f} s; Dask workers {workers_cpu:.1f} s + client "
        f"and scheduler {client_cpu:.1f} s (the wall ratio is what the CPU share gave; "
        f"CPU seconds say the overhead)"
    )
    print(
        f"median task {1e3 * out['median_task_s']:.0f} ms wall (planning, one process, "
        f"under load), {1e3 * serial_cpu / n:.1f} ms CPU on average; Dask overhead "
        f"{1e3 * overhead:.1f} ms CPU per task ({100 * overhead / out['median_task_s']:.1f} % "
        f"of the median task time, {100 * overhead * n / serial_cpu:.1f} % of the mean "
        "task CPU)"
    )
    print(
        f"{len(tiny)} tiny tasks (arena.map, A*, ~1 ms), one per Dask task: "
        f"{1e3 * tiny_wall / len(tiny):.1f} ms wall per task on {args.workers} workers"
    )
    if "classify_local_s" in out:
        print(
            f"classify scene at l=7 ({out['cells']} cells): local batch "
            f"{out['classify_local_s']:.1f} s, {args.workers} workers "
            f"{out['classify_dask_s']:.1f} s: {out['classify_speedup']:.2f}x; "
            f"bit for bit equal: {out['classify_equal']}"
        )
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


def _cpu(pids: list[int] | None = None) -> float:
    """CPU seconds (user + system) of this process, or of the given processes."""
    import psutil

    procs = [psutil.Process()] if pids is None else [psutil.Process(p) for p in pids]
    return sum(p.cpu_times().user + p.cpu_times().system for p in procs)


def _classify(client: Any, d: Path) -> dict[str, Any]:
    from hdplan.mujoco.scene import Scene
    from hdplan.targets import default_scene

    scene = Scene.from_file(default_scene())
    t0 = time.perf_counter()
    local = scene.world(7, lazy=True, cache_dir=d / "c1").occupancy()
    t_local = time.perf_counter() - t0
    world = scene.world(7, lazy=True, cache_dir=d / "c2")
    t0 = time.perf_counter()
    grid = world.occupancy(classify=lambda w: classify_on_cluster(w, client))
    t_dask = time.perf_counter() - t0
    return {
        "cells": int(grid.size),
        "classify_local_s": t_local,
        "classify_dask_s": t_dask,
        "classify_speedup": t_local / t_dask,
        "classify_equal": bool(np.array_equal(local, grid)),
    }


if __name__ == "__main__":
    main()
