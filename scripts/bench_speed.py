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
from pathlib import Path
from typing import Any

import numpy as np

from hdplan.api import plan
from hdplan.grid import path_length
from hdplan.planners import hdi
from hdplan.planners.base import Problem
from hdplan.reproduce.bench import bare_collision_loop, best_of
from hdplan.reproduce.maze import load_maze
from hdplan.result import PlanResult
from hdplan.sensing import Sensor
from hdplan.targets import load_target

REPO = Path(__file__).resolve().parents[1]
_LINES: list[str] = []


def say(line: str) -> None:
    """Print a line of the report and keep it for ``renders/tables/speed.md``."""
    print(line)
    _LINES.append(line)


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
    say("[1] HD-I lazy, default scene: planning vs a bare MuJoCo loop over the same cells")
    say("    wall: best of --repeat; CPU: this process's CPU time (all its threads)")
    say(
        "    l  checks  compiled[s]  numpy[s]  bare loop[s]  compiled/loop  numpy/loop  same"
        "   CPU[s]  loop CPU  CPU ratio"
    )
    for lev in levels:
        hdi_scene_row(lev, repeat)


def hdi_scene_row(lev: int, repeat: int) -> None:
    target = load_target(None, resolution=lev)
    scene = target.scene
    assert scene is not None and scene.path is not None

    def run(numpy_select: bool) -> tuple[PlanResult, Sensor]:
        return hdi_run(scene.world(lev), target.start, target.goal, numpy_select=numpy_select)

    t_fast, (r_fast, sensor) = best_of(repeat, lambda: run(False))
    c_fast, _ = cpu_best_of(repeat, lambda: run(False))
    t_np, (r_np, _) = best_of(repeat, lambda: run(True))
    q = scene.configs(np.asarray(sensor.sensed), lev)
    loop = bare_collision_loop(scene.path, scene.joint_names)
    t_loop, _ = best_of(repeat, lambda: loop(q))
    c_loop, _ = cpu_best_of(repeat, lambda: loop(q))
    say(
        f"    {lev}  {r_fast.checks:6d}  {t_fast:11.3f}  {t_np:8.3f}  {t_loop:12.3f}"
        f"  {t_fast / t_loop:13.1f}  {t_np / t_loop:10.1f}  {same(r_fast, r_np)!s:5s}"
        f"  {c_fast:8.3f}  {c_loop:8.3f}  {c_fast / c_loop:7.1f}"
    )


def bench_hdi_maze(repeat: int) -> None:
    maze = load_maze()
    if maze is None:
        say("[1b] maze512-1-1 not found (set HDPLAN_BENCHMARKS): skipped")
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
    say(
        f"[1b] HD-I on maze512-1-1 (no corner cutting): compiled selection {t_fast:.2f} s, "
        f"NumPy selection {t_np:.2f} s ({t_np / t_fast:.1f}x), N {r_fast.N}, "
        f"same result {same(r_fast, r_np)}"
    )


def bench_grid(repeat: int, plain: bool) -> None:
    from skimage.graph import MCP_Geometric

    from hdplan.planners import astar, bf

    say("[2] A*/BF on a known grid (corner cutting) vs skimage MCP_Geometric, CPU seconds")
    say("    grid            planner  kernel[s]  python loop[s]  MCP[s]  kernel/MCP  P      MCP P")
    problems = []
    target = load_target(None, resolution=7)
    assert target.scene is not None
    occ = target.scene.world(7, lazy=False, progress=False).occupancy()
    problems.append(("scene 128^3", occ, target.start, target.goal))
    maze = load_maze()
    if maze is not None:
        problems.append(("maze512-1-1", maze.occupancy, maze.scenario.start, maze.scenario.goal))
        voxels = maze.path.parent / "Simple.3dmap"
        if voxels.is_file():  # the Moving AI 3-D map, its longest problem
            from hdplan import maps

            scen = max(maps.load_scenarios(f"{voxels}.3dscen"), key=lambda sc: sc.optimal)
            problems.append(("Simple.3dmap", maps.load(voxels), scen.start, scen.goal))
    for name, grid, s, g in problems:

        def mcp(grid: Any = grid, s: Any = s, g: Any = g) -> float:
            m = MCP_Geometric(np.where(grid, np.inf, 1.0), fully_connected=True)
            m.find_costs([s], [g])
            return path_length([tuple(int(x) for x in c) for c in m.traceback(g)])

        t_mcp, p_mcp = cpu_best_of(repeat, mcp)
        for planner, module in (("astar", astar), ("bf", bf)):

            def run(planner: str = planner, grid: Any = grid, s: Any = s, g: Any = g) -> PlanResult:
                return plan(grid, s, g, planner=planner, eager=True)

            t_k, r_k = cpu_best_of(repeat, run)
            t_py, same_py = math.nan, "-"
            if plain:
                saved = module.known_grid
                module.known_grid = lambda problem, sensor: None
                try:
                    t_py, r_py = cpu_best_of(1, run)
                finally:
                    module.known_grid = saved
                same_py = str(same(r_k, r_py))
            say(
                f"    {name:15s} {planner:7s} {t_k:9.3f}  {t_py:14.3f}  {t_mcp:6.3f}"
                f"  {t_k / t_mcp:10.2f}  {r_k.P:.2f}  {p_mcp:.2f}  same as loop: {same_py}"
            )


def cpu_best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    """The least CPU time [s] of ``repeat`` calls (CPU time: the machine may be loaded)."""
    return best_of(repeat, fn, clock=time.process_time)


SCALING_CODE = """
import json, resource, sys, time
from hdplan.api import plan
from hdplan.targets import load_target
import numpy as np
lev = int(sys.argv[1])
wall = np.zeros((8, 8), dtype=bool)
wall[1:7, 4] = True
plan(wall, (4, 0), (4, 7), planner="hdi")  # load the compiled selection first
t = load_target(None, resolution=lev)
w = t.scene.world(lev)
def rss_now():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20
rss0 = rss_now()
t0 = time.perf_counter(); c0 = time.process_time()
r = plan(w, t.start, t.goal, planner="hdi")
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
rss1 = rss_now()
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(l=lev, wall=wall, cpu=cpu, checks=r.checks, N=r.N,
      rss_mb=peak, rss_above_mb=rss1 - rss0, status=r.status.value)))
"""


def bench_scaling(levels: list[int], out: Path) -> None:
    """HD-I lazy on the default scene against resolution, one fresh process per level."""
    import json
    import subprocess
    import sys

    say("[3] HD-I lazy scaling, default scene (3 joints), one process per level")
    say("    l  cells       checks   N      wall[s]  CPU[s]  peak RSS[MB]  grown[MB]  B/check")
    rows = []
    for lev in levels:
        res = subprocess.run(
            [sys.executable, "-c", SCALING_CODE, str(lev)],
            capture_output=True,
            text=True,
            check=True,
        )
        row = json.loads(res.stdout.strip().splitlines()[-1])
        rows.append(row)
        say(
            f"    {lev}  {8**lev:10d}  {row['checks']:7d}  {row['N']:5d}  {row['wall']:7.2f}"
            f"  {row['cpu']:6.2f}  {row['rss_mb']:12.0f}  {row['rss_above_mb']:9.1f}"
            f"  {row['rss_above_mb'] * 2**20 / max(1, row['checks']):7.0f}"
        )
    _scaling_plot(rows, out)
    say(f"wrote {out.relative_to(REPO) if out.is_relative_to(REPO) else out}")


def _scaling_plot(rows: list[dict[str, Any]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hdplan.files import atomic_output

    ls = [r["l"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
    axes[0].semilogy(ls, [r["wall"] for r in rows], "o-", label="wall")
    axes[0].semilogy(ls, [r["cpu"] for r in rows], "s--", label="CPU")
    axes[0].set_ylabel("planning time [s]")
    axes[0].legend()
    axes[1].semilogy(ls, [r["checks"] for r in rows], "o-")
    axes[1].set_ylabel("collision checks")
    axes[2].plot(ls, [r["rss_above_mb"] for r in rows], "o-")
    axes[2].set_ylabel("RSS grown while planning [MB]")
    for ax in axes:
        ax.set_xlabel("resolution l (2^l cells per joint)")
        ax.grid(True, alpha=0.3)
    fig.suptitle("HD-I, lazy, default scene (3 joints), under load")
    fig.tight_layout()
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levels", type=int, nargs="+", default=[7, 8, 9])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-maze", action="store_true", help="skip maze512-1-1")
    parser.add_argument("--no-hdi", action="store_true", help="skip the HD-I part [1]")
    parser.add_argument("--no-grid", action="store_true", help="skip the known-grid A*/BF part")
    parser.add_argument("--no-plain", action="store_true", help="skip the Python A*/BF loops")
    parser.add_argument("--no-scaling", action="store_true", help="skip the scaling table")
    parser.add_argument("--scaling-levels", type=int, nargs="+", default=[5, 6, 7, 8, 9])
    parser.add_argument(
        "--plot", type=Path, default=REPO / "renders" / "speed_scaling.png", help="scaling plot"
    )
    parser.add_argument(
        "--table",
        type=Path,
        default=REPO / "renders" / "tables" / "speed.md",
        help="where the report goes",
    )
    args = parser.parse_args(argv)
    if argv is None:
        import sys

        argv = sys.argv[1:]
    load = os.getloadavg()[0]
    say(f"load average {load:.2f} before the run ({os.cpu_count()} CPUs): timings under load")
    t0 = time.perf_counter()
    wall = np.zeros((8, 8), dtype=bool)
    wall[1:7, 4] = True  # HD-I must go round it: the selection runs
    for planner in ("hdi", "astar", "bf"):  # load every compiled kernel once
        plan(wall, (4, 0), (4, 7), planner=planner, eager=planner != "hdi")
    say(f"numba cache load / compile on first call: {time.perf_counter() - t0:.2f} s")
    if not args.no_hdi:
        bench_hdi_scene(args.levels, args.repeat)
        if not args.no_maze:
            bench_hdi_maze(args.repeat)
    if not args.no_grid:
        bench_grid(args.repeat, plain=not args.no_plain)
    if not args.no_scaling:
        bench_scaling(args.scaling_levels, args.plot)
    if args.table is not None:
        from hdplan.files import write_text

        cmd = "python scripts/bench_speed.py " + " ".join(argv if argv is not None else [])
        text = "# Planning speed\n\n`" + cmd.strip() + "`\n\n```\n" + "\n".join(_LINES) + "\n```\n"
        write_text(args.table, text)
        print(f"wrote {args.table}")


if __name__ == "__main__":
    main()
