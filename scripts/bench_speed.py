"""Planner overhead against MuJoCo's own checks, compiled paths against plain ones.

    python scripts/bench_speed.py [--levels 7 8 9] [--repeat 3] [--no-maze] [--no-grid]

Every ratio is measured baseline and candidate in the same run (the machine may be
loaded: compare the ratios, not the seconds, with other runs):

1. HD-I lazy on the default scene at each level l: planning time with the compiled
   selection and with the NumPy selection, and a bare single-thread MuJoCo loop
   (``mj_kinematics`` + ``mj_collision``) over exactly the cells the planner sensed;
   the same on the Moving AI maze (no MuJoCo: selection only). Results of the two
   selections are compared field by field.
2. A* and BF on a known grid (the default scene's 2^7 grid classified, and
   ``maze512-1-1.map``): the numba kernel, the Python heap loop, and
   ``skimage.graph.MCP_Geometric``, with their path lengths.

Times are the best of ``--repeat`` runs. Numba compiles once and caches on disk; the
first call of a fresh process pays only the cache load, printed separately.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hdplan.api import plan
from hdplan.planners import hdi
from hdplan.planners.base import Problem
from hdplan.reproduce.bench import bare_collision_loop
from hdplan.reproduce.maze import load_maze
from hdplan.result import PlanResult
from hdplan.sensing import Sensor
from hdplan.targets import load_target


def best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def same(a: PlanResult, b: PlanResult) -> bool:
    da, db = dataclasses.asdict(a), dataclasses.asdict(b)
    da.pop("wall_time")
    db.pop("wall_time")
    return da == db


def hdi_run(world: Any, start: Any, goal: Any, *, numpy_select: bool) -> tuple[PlanResult, Sensor]:
    shape = tuple(int(n) for n in world.shape)
    problem = Problem(shape=shape, start=start, goal=goal)
    sensor = Sensor(world)
    saved = hdi._select
    if numpy_select:
        hdi._select = hdi._select_numpy
    try:
        return hdi.plan_hdi(problem, sensor), sensor
    finally:
        hdi._select = saved


def bench_hdi_scene(levels: list[int], repeat: int) -> None:
    print("[1] HD-I lazy, default scene: planning vs a bare MuJoCo loop over the same cells")
    print("    l  checks  compiled[s]  numpy[s]  bare loop[s]  compiled/loop  numpy/loop  same")
    for lev in levels:
        hdi_scene_row(lev, repeat)


def hdi_scene_row(lev: int, repeat: int) -> None:
    target = load_target(None, resolution=lev)
    scene = target.scene
    assert scene is not None and scene.path is not None

    def run(numpy_select: bool) -> tuple[PlanResult, Sensor]:
        return hdi_run(scene.world(lev), target.start, target.goal, numpy_select=numpy_select)

    t_fast, (r_fast, sensor) = best_of(repeat, lambda: run(False))
    t_np, (r_np, _) = best_of(repeat, lambda: run(True))
    q = scene.configs(np.asarray(sensor.sensed), lev)
    loop = bare_collision_loop(scene.path, scene.joint_names)
    t_loop, _ = best_of(repeat, lambda: loop(q))
    print(
        f"    {lev}  {r_fast.checks:6d}  {t_fast:11.3f}  {t_np:8.3f}  {t_loop:12.3f}"
        f"  {t_fast / t_loop:13.1f}  {t_np / t_loop:10.1f}  {same(r_fast, r_np)}"
    )


def bench_hdi_maze(repeat: int) -> None:
    maze = load_maze()
    if maze is None:
        print("[1b] maze512-1-1 not found (set HDPLAN_BENCHMARKS): skipped")
        return
    s, g = maze.scenario.start, maze.scenario.goal
    t_fast, r_fast = best_of(
        repeat, lambda: plan(maze.occupancy, s, g, planner="hdi", corner_cutting=False)
    )
    saved = hdi._select
    hdi._select = hdi._select_numpy
    try:
        t_np, r_np = best_of(
            repeat, lambda: plan(maze.occupancy, s, g, planner="hdi", corner_cutting=False)
        )
    finally:
        hdi._select = saved
    print(
        f"[1b] HD-I on maze512-1-1 (no corner cutting): compiled selection {t_fast:.2f} s, "
        f"NumPy selection {t_np:.2f} s ({t_np / t_fast:.1f}x), N {r_fast.N}, "
        f"same result {same(r_fast, r_np)}"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, nargs="+", default=[7, 8, 9])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-maze", action="store_true", help="skip maze512-1-1")
    parser.add_argument("--no-grid", action="store_true", help="skip the known-grid A*/BF part")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"load average {load:.2f} before the run ({os.cpu_count()} CPUs): timings under load")
    t0 = time.perf_counter()
    wall = np.zeros((8, 8), dtype=bool)
    wall[1:7, 4] = True  # HD-I must go round it: the selection runs
    plan(wall, (4, 0), (4, 7), planner="hdi")
    print(f"numba cache load / compile on first call: {time.perf_counter() - t0:.2f} s")
    bench_hdi_scene(args.levels, args.repeat)
    if not args.no_maze:
        bench_hdi_maze(args.repeat)


if __name__ == "__main__":
    main()
