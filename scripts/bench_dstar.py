"""D* Lite's search speed: compiled against its Python loop, and against hdplan's A*.

D* Lite runs compiled (:mod:`hdplan.kernels.dstar`) where it applies and as
the Python loop of :mod:`hdplan.planners.dstar_lite` otherwise; here both run on the
same problems in the same process, one after the other (the best of ``--repeat``
runs each), and must give the same result field by field (and sense the same cells
in the same order). Vertex expansions per second for each, and A*'s (compiled or not
as ``hdplan.plan`` picks it) for scale. Problems:

1. Known map: the Table-1 map ``models/maps/paper512.png`` classified first
   (eager), corner cutting: D* Lite's first plan is one backward search, A* one
   forward search; the search alone.
2. The same problem sensed lazily (Table 1's rule): D* Lite replans as it senses;
   its time includes sensing and moving, A*'s its lazy sensing.
3. The 128^3 random-box map of ``scripts/bench_planners.py`` (seed 7), eager.
4. The no-path scene ``scene_ring`` at l = 5, 6 (32^3, 64^3) and, compiled only
   unless ``--python-128``, l = 7 (128^3; the Python loop needs about 2 minutes), as
   ``hdplan compare scene_ring --planners hdi,dstar_lite --resolution l
   --time-limit 600`` runs it (lazy, corner cutting, lookahead 1).

Expansions: A* counts nodes moved to CLOSED, D* Lite its vertex expansions (over-
and under-consistent). Usage: python scripts/bench_dstar.py [--repeat 1] [--python-128]
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

import hdplan
from hdplan.planners import dstar_lite
from hdplan.planners.base import Problem
from hdplan.reproduce.paper_map import PAPER_MAP_GOAL, PAPER_MAP_START, load_paper_map
from hdplan.sensing import Sensor
from hdplan.targets import load_target

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planners import boxes_map_3d, far_apart

Run = tuple[hdplan.PlanResult, tuple]  # the result and the cells sensed, in order


# What the runs pass as hdplan's ``compiled`` (python_loop() makes it False).
COMPILED = [True]


@contextlib.contextmanager
def python_loop() -> Iterator[None]:
    """D* Lite on its Python loop (``compiled=False``) inside."""
    COMPILED[0] = False
    try:
        yield
    finally:
        COMPILED[0] = True


def best_of(repeat: int, run: Callable[[], Run]) -> Run:
    """The fastest of ``repeat`` runs."""
    return min((run() for _ in range(repeat)), key=lambda r: r[0].wall_time)


def on_map(
    occ: np.ndarray, start: tuple, goal: tuple, planner: str, eager: bool
) -> Callable[[], Run]:
    def run() -> Run:
        sensor = Sensor(hdplan.ArrayWorld(occ), eager=eager)
        problem = Problem(occ.shape, start, goal, True)
        return hdplan.PLANNERS[planner].run(problem, sensor, compiled=COMPILED[0]), sensor.sensed

    return run


def rate(r: hdplan.PlanResult) -> float:
    """Vertex expansions per second."""
    return r.expansions / r.wall_time if r.wall_time > 0 else float("inf")


def line(name: str, r: hdplan.PlanResult) -> str:
    return (
        f"  {name:<17} {r.status.value:<8} P = {r.P:9.3f}  N {r.N:>8d}  expansions "
        f"{r.expansions:>8d}  time {r.wall_time:7.3f} s  {rate(r):>11,.0f} expansions/s"
    )


def same(a: Run, b: Run) -> bool:
    """The same result field by field but the clocks, and the same cells sensed."""
    return a[0].outcome() == b[0].outcome() and a[1] == b[1]


def dstar_pair(title: str, run: Callable[[], Run], k: int, python: bool = True) -> Run:
    """D* Lite compiled and (with ``python``) on its Python loop: lines, speed-up, same result."""
    print(f"== {title}")
    fast = best_of(k, run)
    print(line("D* Lite compiled", fast[0]))
    if python:
        with python_loop():
            slow = best_of(k, run)
        print(line("D* Lite Python", slow[0]))
        speed_up = rate(fast[0]) / rate(slow[0])
        print(f"  compiled / Python expansions per second: {speed_up:.1f}x, "
              f"same result: {same(fast, slow)}")  # fmt: skip
    return fast


def on_map_problem(
    title: str, occ: np.ndarray, start: tuple, goal: tuple, eager: bool, k: int
) -> None:
    title = (f"{title}: shape {occ.shape}, start {start}, goal {goal}, "
             f"{'known map (eager)' if eager else 'sensed lazily'}")  # fmt: skip
    d = dstar_pair(title, on_map(occ, start, goal, "dstar_lite", eager), k)[0]
    a = best_of(k, on_map(occ, start, goal, "astar", eager))[0]
    print(line("A*", a))
    print(f"  D* Lite compiled / A* expansions per second: "
          f"{rate(d) / rate(a):.2f}")  # fmt: skip


def on_scene(level: int) -> Callable[[], Run]:
    target = load_target("scene_ring", resolution=level)

    def run() -> Run:
        sensor = Sensor(target.world)
        # A time limit as hdplan compare's, far enough for the Python loop (2 min at 128^3).
        problem = Problem(tuple(target.world.shape), target.start, target.goal, True,
                          time_limit=600.0)  # fmt: skip
        return dstar_lite.DSTAR_LITE.run(problem, sensor, compiled=COMPILED[0]), sensor.sensed

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per planner; the best counts")
    ap.add_argument("--python-128", action="store_true",
                    help="run the Python loop on scene_ring at 128^3 too (minutes)")  # fmt: skip
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    occ = load_paper_map()
    on_map_problem("Table-1 map", occ, PAPER_MAP_START, PAPER_MAP_GOAL, True, args.repeat)
    on_map_problem("Table-1 map", occ, PAPER_MAP_START, PAPER_MAP_GOAL, False, args.repeat)
    occ3, _ = boxes_map_3d(7, 128, 300, 24)
    s3, g3, _ = far_apart(occ3)
    on_map_problem("128^3 random boxes", occ3, s3, g3, True, args.repeat)
    for level in (5, 6, 7):
        title = f"scene_ring l = {level} ({2**level}^3), lazy, lookahead 1, no path"
        dstar_pair(title, on_scene(level), args.repeat, python=level < 7 or args.python_128)
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
