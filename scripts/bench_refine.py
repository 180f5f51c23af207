"""The learned path (``--refine``) against the planning it refines, compiled and in Python.

    python scripts/bench_refine.py                    # arm6 (all joints) l = 6, 7; scene l = 7
    python scripts/bench_refine.py --cases arm6:6 capsule6:7 --no-python

For each case HD-I plans lazily (its CPU time is the baseline), then the learned
path is searched on the cells it sensed Free, compiled (``refine_path``'s default)
and with the Python loop (``compiled=False``), in the same process: the two paths
must be the same cell for cell. Cases: ``arm6:L`` (models/arm6, all six joints),
``scene:L`` (the default scene), ``capsuleN:L`` (an N-joint capsule arm before a
wall, as in ``scripts/bench_speed.py``). Times are CPU seconds (the machine may be
loaded), best of ``--repeat``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from typing import Any

import hdplan
from hdplan.planners.refine import refine_path
from hdplan.sensing import Sensor
from hdplan.targets import load_target


def target_for(case: str) -> Any:
    name, _, level = case.partition(":")
    lev = int(level or 7)
    if name.startswith("capsule"):
        from bench_speed import capsule_arm_xml

        folder = Path(tempfile.mkdtemp(prefix="hdplan-bench-refine-"))
        path = folder / f"{name}.xml"
        path.write_text(capsule_arm_xml(int(name[len("capsule") :] or 6)))
        return load_target(str(path), resolution=lev, joints="all")
    return load_target(name, resolution=lev, joints="all" if name == "arm6" else None)


def cpu(fn: Any, repeat: int) -> tuple[float, Any]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--cases", nargs="+", default=["arm6:6", "arm6:7", "scene:7"])
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--no-python", action="store_true", help="skip the Python loop")
    args = p.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} CPUs); CPU seconds")
    wall = hdplan.ArrayWorld([[False] * 4] * 4)
    hdplan.plan(wall, (0, 0), (3, 3), refine=True)  # load the compiled kernels first
    print("case        checks    known free   plan[s]  refine[s]  python[s]  refine/plan  "
          "python/compiled  P        P_refined  same")  # fmt: skip
    for case in args.cases:
        t = target_for(case)
        from hdplan.planners.base import Problem

        problem = Problem(shape=tuple(t.world.shape), start=t.start, goal=t.goal,
                          periodic=tuple(getattr(t.world, "periodic", ())))  # fmt: skip
        if not any(problem.periodic):
            problem = Problem(shape=problem.shape, start=t.start, goal=t.goal)
        sensor = Sensor(t.world, periodic=problem.periodic)
        sensor.is_obs(t.start)  # as plan() checks the endpoints
        sensor.is_obs(t.goal)
        t0 = time.process_time()
        r = hdplan.PLANNERS["hdi"].run(problem, sensor)
        t_plan = time.process_time() - t0
        t_ref, path = cpu(lambda p=problem, s=sensor: refine_path(p, s), args.repeat)
        t_py, same = float("nan"), "-"
        if not args.no_python:
            t_py, ref = cpu(lambda p=problem, s=sensor: refine_path(p, s, compiled=False), 1)
            same = str(ref == path)
        free = len(sensor.known_free_cells())
        p_ref = hdplan.grid.path_length(path) if path else float("nan")
        print(
            f"{case:10s} {sensor.checks:8d}  {free:10d}  {t_plan:8.2f}  {t_ref:9.3f}  {t_py:9.2f}"
            f"  {t_ref / t_plan:11.3f}  {t_py / t_ref:15.1f}  {r.P:7.2f}  {p_ref:9.2f}  {same}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
