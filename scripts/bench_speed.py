"""Planner overhead against MuJoCo's own checks, compiled paths against plain ones.

    python scripts/bench_speed.py [--levels 7 8 9] [--repeat 3] [--no-maze] [--no-grid]

Every ratio is measured baseline and candidate in the same run (the machine may be
loaded: compare the ratios, not the seconds, with other runs):

1. HD-I lazy on the default scene at each level l: planning time of the compiled
   path (flat cell ids, :mod:`hdplan.kernels.hdi`) and of the plain tuple
   loop with the NumPy selection, and a bare single-thread MuJoCo loop
   (``mj_kinematics`` + ``mj_collision``) over exactly the cells the planner sensed;
   the same on the Moving AI maze (no MuJoCo) and on the shipped 6-joint arm
   (models/arm6, all six joints) at l = 6, 7. Results of the two paths are compared
   field by field. On MuJoCo worlds the compiled path checks cells itself
   (:mod:`hdplan.mujoco.native`); "py-world" is the same path asking the world through
   Python at each expansion instead.
2. A* and BF on a known grid (the default scene's 2^7 grid classified, and
   ``maze512-1-1.map``): the numba kernel, the Python heap loop, and
   ``skimage.graph.MCP_Geometric``, with their path lengths; and A* / BF lazy on the
   default scene (the compiled loop of :mod:`hdplan.kernels.lazy` and the
   Python heap loop, compared field by field and cell by cell sensed) against the bare
   loop over their checks: the compiled loop checking cells itself, those checks
   alone, and the compiled loop asking the world through Python with the share spent
   inside the world's calls.
3. Scaling (one fresh process per row, peak RSS above the loaded scene): HD-I
   against l = 5..9 on the default scene (3 joints) and against joints 3..7 at
   l = 6 on capsule arms built here (the same arm cut into n links), plus the
   memory per sensed cell on a run that senses 1 M+ cells (``--memory``).

Times are the best of ``--repeat`` runs. Numba compiles once and caches on disk; the
first call of a fresh process pays only the cache load, printed separately.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hdplan.api import plan
from hdplan.grid import path_length
from hdplan.planners import astar, bf, hdi
from hdplan.planners.base import Problem
from hdplan.reproduce.bench import bare_collision_loop, best_of
from hdplan.reproduce.maze import load_maze
from hdplan.result import PlanResult
from hdplan.sensing import Sensor
from hdplan.targets import load_target
from hdplan.world import ArrayWorld

REPO = Path(__file__).resolve().parents[1]
_LINES: list[str] = []


def say(line: str) -> None:
    """Print a line of the report and keep it for ``renders/tables/speed.md``."""
    print(line)
    _LINES.append(line)


def same(a: PlanResult, b: PlanResult) -> bool:
    """Every field but the clocks (wall time, the kernel loading that the first plan of
    a process pays, the learned path's time)."""
    return a.outcome() == b.outcome()


def hdi_run(
    world: Any,
    start: Any,
    goal: Any,
    *,
    plain: bool,
    corner_cutting: bool = True,
    checker: bool = True,
) -> tuple[PlanResult, Sensor]:
    """HD-I lazy; ``plain``: its Python loop on tuples (``compiled=False``, the baseline);
    ``checker=False``: the flat path asking the world through Python at each expansion."""
    if not checker:
        world.compiled_checker = lambda: None
    shape = tuple(int(n) for n in world.shape)
    problem = Problem(shape=shape, start=start, goal=goal, corner_cutting=corner_cutting)
    sensor = Sensor(world)
    return hdi.HDI.run(problem, sensor, compiled=not plain), sensor


HDI_HEADER = (
    "    l  checks  compiled[s]  plain[s]  bare loop[s]  compiled/loop  plain/loop  same"
    "   CPU[s]  loop CPU  CPU ratio  py-world CPU[s]  ratio"
)


def bench_hdi_scene(levels: list[int], repeat: int) -> None:
    say("[1] HD-I lazy, default scene: planning vs a bare MuJoCo loop over the same cells")
    say("    wall: best of --repeat; CPU: this process's CPU time (all its threads)")
    say("    plain: the tuple loop with the NumPy selection (the code before the kernels)")
    say("    compiled: the kernel checking cells itself (hdplan.mujoco.native); py-world:")
    say("    the kernel asking the world through Python at each expansion; same: all three")
    say(HDI_HEADER)
    for lev in levels:
        hdi_scene_row(None, lev, repeat)


def bench_hdi_arm6(levels: list[int], repeat: int, plain_levels: list[int]) -> None:
    say("[1c] HD-I lazy, shipped 6-joint arm (models/arm6, all six joints planned)")
    say("    the compiled checks run a neighbourhood's 728 cells on all numba threads (one")
    say("    MjData each; scripts/bench_threads.py): the CPU ratio counts every thread, the")
    say("    wall ratio compares with one thread")
    say(HDI_HEADER)
    for lev in levels:
        hdi_scene_row("arm6", lev, repeat, plain=lev in plain_levels)


def hdi_scene_row(spec: str | None, lev: int, repeat: int, *, plain: bool = True) -> None:
    target = load_target(spec, resolution=lev, joints="all" if spec else None)
    scene = target.scene
    assert scene is not None and scene.path is not None

    def run(plain: bool, checker: bool = True) -> tuple[PlanResult, Sensor]:
        world = scene.world(lev)
        return hdi_run(world, target.start, target.goal, plain=plain, checker=checker)

    t_fast, (r_fast, sensor) = best_of(repeat, lambda: run(False))
    c_fast, _ = cpu_best_of(repeat, lambda: run(False))
    c_pyw, (r_pyw, s_pyw) = cpu_best_of(repeat, lambda: run(False, checker=False))
    ok = same(r_fast, r_pyw) and s_pyw.sensed == sensor.sensed
    t_np, same_plain = math.nan, str(ok)
    if plain:
        t_np, (r_np, _) = best_of(1, lambda: run(True))
        same_plain = str(ok and same(r_fast, r_np))
    q = scene.configs(np.asarray(sensor.sensed), lev)
    loop = bare_collision_loop(scene.path, scene.joint_names)
    t_loop, _ = best_of(repeat, lambda: loop(q))
    c_loop, _ = cpu_best_of(repeat, lambda: loop(q))
    say(
        f"    {lev}  {r_fast.checks:6d}  {t_fast:11.3f}  {t_np:8.3f}  {t_loop:12.3f}"
        f"  {t_fast / t_loop:13.2f}  {t_np / t_loop:10.1f}  {same_plain:5s}"
        f"  {c_fast:8.3f}  {c_loop:8.3f}  {c_fast / c_loop:7.2f}"
        f"  {c_pyw:15.3f}  {c_pyw / c_loop:5.2f}"
    )


def bench_hdi_maze(repeat: int) -> None:
    maze = load_maze()
    if maze is None:
        say("[1b] maze512-1-1 not found (set HDPLAN_BENCHMARKS): skipped")
        return
    s, g = maze.scenario.start, maze.scenario.goal
    world = ArrayWorld(maze.occupancy)

    def run(plain: bool) -> tuple[PlanResult, Sensor]:
        return hdi_run(world, s, g, plain=plain, corner_cutting=False)

    c_fast, (r_fast, _) = cpu_best_of(repeat, lambda: run(False))
    c_np, (r_np, _) = cpu_best_of(1, lambda: run(True))
    say(
        f"[1b] HD-I on maze512-1-1 (no corner cutting), CPU: compiled {c_fast:.2f} s, "
        f"plain {c_np:.2f} s ({c_np / c_fast:.1f}x), N {r_fast.N}, checks {r_fast.checks}, "
        f"same result {same(r_fast, r_np)}"
    )


def bench_lazy_grid(levels: list[int], repeat: int, plain: bool) -> None:
    """A* and BF lazy (the compiled loops of kernels/lazy.py, and the Python
    heap loops) on the default scene against the bare loop over their checks."""
    say("[2b] A*/BF lazy, default scene: planning vs the bare loop over their checks, CPU.")
    say("     plan: the compiled loop checking cells itself (hdplan.mujoco.native);")
    say("     kernel checks: those checks alone, compiled; own: plan minus them, vs loop;")
    say("     py-world: the compiled loop asking the world through Python instead (calls,")
    say("     world: the CPU inside the world's calls); plain: the Python heap loop;")
    say("     same: every PlanResult field and the sensed cells in order, all three paths")
    say(
        "    l  planner  checks  plan[s]  loop[s]  ratio  kernel checks[s]  own/loop"
        "  py-world[s]  calls  world[s]  ratio  plain[s] same"
    )
    for lev in levels:
        for planner in ("astar", "bf"):
            lazy_grid_row(lev, planner, repeat, plain)


def lazy_grid_row(lev: int, planner: str, repeat: int, plain: bool) -> None:
    from hdplan.mujoco.native import check_cells

    target = load_target(None, resolution=lev)
    scene = target.scene
    assert scene is not None and scene.path is not None
    loop = bare_collision_loop(scene.path, scene.joint_names)
    spec = {"astar": astar.ASTAR, "bf": bf.BF}[planner]
    spent: list[float] = [0.0, 0]

    def run(path: str = "compiled", timed: bool = False) -> tuple[PlanResult, Sensor]:
        world = scene.world(lev)
        if path != "compiled":
            world.compiled_checker = lambda: None  # type: ignore[method-assign]
        if timed:  # the world's share: its calls timed one by one
            for name in ("is_obs_many", "is_obs_unchecked"):
                setattr(world, name, timed_call(getattr(world, name), spent))
        sensor = Sensor(world)
        problem = Problem(shape=tuple(world.shape), start=target.start, goal=target.goal)
        return spec.run(problem, sensor, compiled=path != "plain"), sensor

    c_plan, (r, sensor) = cpu_best_of(repeat, run)
    c_pyw, (r_pyw, s_pyw) = cpu_best_of(repeat, lambda: run("python world"))
    c_world = math.inf
    for _ in range(repeat):  # the least of the world's share over as many runs
        spent[:] = [0.0, 0]
        run("python world", timed=True)
        c_world = min(c_world, spent[0])
    cells = np.asarray(sensor.sensed, dtype=np.int64)
    q = scene.configs(cells, lev)
    c_loop, _ = cpu_best_of(repeat, lambda: loop(q))
    checker = scene.world(lev).compiled_checker()
    assert checker is not None
    out = np.zeros(len(cells), dtype=np.int64)
    c_checks, _ = cpu_best_of(
        repeat,
        lambda: check_cells(
            checker.ints, checker.floats, checker.qpos, checker.occ, cells, len(cells), out
        ),
    )
    ok = same(r, r_pyw) and s_pyw.sensed == sensor.sensed
    c_py, same_py = math.nan, "-"
    if plain:
        c_py, (r_py, s_py) = cpu_best_of(1, lambda: run("plain"))
        ok = ok and same(r, r_py) and s_py.sensed == sensor.sensed
    same_py = str(ok)
    say(
        f"    {lev}  {planner:7s}  {r.checks:6d}  {c_plan:7.3f}  {c_loop:7.3f}"
        f"  {c_plan / c_loop:5.2f}  {c_checks:16.3f}  {(c_plan - c_checks) / c_loop:8.2f}"
        f"  {c_pyw:11.3f}  {spent[1]:5d}"
        f"  {c_world:8.3f}  {c_pyw / c_loop:5.2f}  {c_py:8.3f} {same_py}"
    )


def timed_call(ask: Callable[[Any], Any], spent: list[float]) -> Callable[[Any], Any]:
    """``ask`` adding its CPU time to spent[0] and its calls to spent[1]."""

    def call(cells: Any) -> Any:
        t = time.process_time()
        out = ask(cells)
        spent[0] += time.process_time() - t
        spent[1] += 1
        return out

    return call


def bench_grid(repeat: int, plain: bool) -> None:
    from skimage.graph import MCP_Geometric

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
        for planner in ("astar", "bf"):

            def run(
                planner: str = planner, grid: Any = grid, s: Any = s, g: Any = g,
                compiled: bool = True,
            ) -> PlanResult:  # fmt: skip
                return plan(grid, s, g, planner=planner, eager=True, compiled=compiled)

            t_k, r_k = cpu_best_of(repeat, run)
            t_py, same_py = math.nan, "-"
            if plain:
                t_py, r_py = cpu_best_of(1, lambda run=run: run(compiled=False))
                same_py = str(same(r_k, r_py))
            say(
                f"    {name:15s} {planner:7s} {t_k:9.3f}  {t_py:14.3f}  {t_mcp:6.3f}"
                f"  {t_k / t_mcp:10.2f}  {r_k.P:.2f}  {p_mcp:.2f}  same as loop: {same_py}"
            )
        bench_array_lazy(name, grid, s, g, t_mcp, repeat)


class _PythonArray:
    """An occupancy array as a plain :class:`hdplan.World` (no compiled checker): the
    lazy loops come back to Python to sense each expansion's unknown cells, as they
    did before array worlds were read by the kernels."""

    def __init__(self, occ: Any) -> None:
        self._w = ArrayWorld(occ)
        self.shape = self._w.shape

    def is_obs_many(self, cells: Any) -> Any:
        return self._w.is_obs_many(cells)


def bench_array_lazy(name: str, grid: Any, s: Any, g: Any, t_mcp: float, repeat: int) -> None:
    """[2a] hdplan.plan(occupancy, ...) as the README shows it: lazy, the kernels reading
    the array themselves, against the same array sensed through Python and MCP."""
    for planner in ("astar", "bf", "hdi"):
        t_arr, r_arr = cpu_best_of(repeat, lambda p=planner: plan(grid, s, g, planner=p))
        t_py, r_py = cpu_best_of(1, lambda p=planner: plan(_PythonArray(grid), s, g, planner=p))
        say(
            f"    {name:15s} {planner:7s} lazy on the array {t_arr:7.3f} s"
            f"  (through Python {t_py:7.3f} s, {t_py / t_arr:5.1f}x)"
            f"  /MCP {t_arr / t_mcp:5.2f}  checks {r_arr.checks}  same: {same(r_arr, r_py)}"
        )


def cpu_best_of(repeat: int, fn: Callable[[], Any]) -> tuple[float, Any]:
    """The least CPU time [s] of ``repeat`` calls (CPU time: the machine may be loaded)."""
    return best_of(repeat, fn, clock=time.process_time)


SCALING_CODE = """
import json, sys, time
import numpy as np
from hdplan.api import plan
from hdplan.kernels.hdi import packed_table
from hdplan.targets import load_target
args = json.loads(sys.argv[1])
wall = np.zeros((8, 8), dtype=bool)
wall[1:7, 4] = True
plan(wall, (4, 0), (4, 7), planner="hdi")  # load the compiled kernels first
t = load_target(args["spec"], resolution=args["l"], joints=args["joints"])
w = t.scene.world(args["l"])
# MuJoCo's batch (built on the first call of more than 64 cells, for up to the 3^m - 1
# neighbours of an expansion) belongs to the loaded scene, not to what the planner
# knows: build it first; and the neighbour tables of this dimension.
m = len(t.world.shape)
t.scene.in_collision_many(np.tile(t.scene.configs(np.asarray([t.start]), args["l"]), (3**m - 1, 1)))
packed_table(m)
def vm(field):
    with open("/proc/self/status") as f:
        return next(int(x.split()[1]) for x in f if x.startswith(field)) / 1024
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak (VmHWM) starts again from the current RSS
rss0 = vm("VmRSS")
t0 = time.perf_counter(); c0 = time.process_time()
r = plan(w, t.start, t.goal, planner="hdi", time_limit=args["time_limit"])
wall_s, cpu = time.perf_counter() - t0, time.process_time() - c0
peak = vm("VmHWM")
print(json.dumps(dict(l=args["l"], joints=len(t.world.shape), wall=wall_s, cpu=cpu,
      checks=r.checks, N=r.N, rss_mb=peak, above_mb=peak - rss0,
      status=r.status.value)))
"""


def capsule_arm_xml(n: int) -> str:
    """An n-joint capsule arm (0.6 m reach in n equal links) before a wall.

    Joint 0 turns about z, the others about y (each link lifts or bends the rest); the
    start and goal keyframes swing joint 0 from -90 to +90 degrees with the arm
    stretched, so the straight motion sweeps it through the wall.
    """
    link = 0.6 / n
    bodies, ends = "", ""
    for k in range(n):
        pos = "0 0 0.05" if k == 0 else f"{link:.4f} 0 0"
        axis = "0 0 1" if k == 0 else "0 1 0"
        bodies += (
            f'<body name="link{k}" pos="{pos}"><joint name="j{k}" axis="{axis}" range="-150 150"/>'
            f'<geom type="capsule" fromto="0 0 0 {link:.4f} 0 0" size="0.02"/>'
        )
        ends += "</body>"
    rest = " 0" * (n - 1)
    return f"""<mujoco model="capsule-arm-{n}">
  <compiler angle="degree"/>
  <option gravity="0 0 0"/>
  <worldbody>
    <geom name="wall" type="box" pos="0.38 0 0.3" size="0.04 0.3 0.3"/>
    {bodies}{ends}
  </worldbody>
  <keyframe>
    <key name="start" qpos="{-math.pi / 2:.6f}{rest}"/>
    <key name="goal" qpos="{math.pi / 2:.6f}{rest}"/>
  </keyframe>
</mujoco>
"""


def scaling_run(spec: str | None, lev: int, joints: str | None, time_limit: float | None) -> Any:
    """One HD-I run in a fresh process (its own peak RSS)."""
    import json
    import subprocess
    import sys

    arg = json.dumps({"spec": spec, "l": lev, "joints": joints, "time_limit": time_limit})
    res = subprocess.run(
        [sys.executable, "-c", SCALING_CODE, arg], capture_output=True, text=True, check=True
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


SCALING_HEADER = (
    "    {:5s}  cells        checks   N      wall[s]  CPU[s]  peak RSS[MB]  above[MB]  B/check"
)


def _scaling_line(key: int, cells: int, row: dict[str, Any]) -> None:
    say(
        f"    {key:5d}  {cells:.3g}".ljust(23)
        + f"{row['checks']:8d}  {row['N']:5d}  {row['wall']:7.2f}  {row['cpu']:6.2f}"
        f"  {row['rss_mb']:12.0f}  {row['above_mb']:9.1f}"
        f"  {row['above_mb'] * 2**20 / max(1, row['checks']):7.0f}"
    )


def bench_scaling(levels: list[int], joint_counts: list[int], out: Path) -> None:
    """HD-I lazy against resolution (default scene) and joints (capsule arms, l = 6)."""
    import tempfile

    say("[3] HD-I lazy scaling, one fresh process per row; above: peak RSS above the")
    say("    loaded scene (model, MuJoCo's batch, compiled kernels)")
    say("    default scene (3 joints) against l:")
    say(SCALING_HEADER.format("l"))
    by_level = []
    for lev in levels:
        row = scaling_run(None, lev, None, None)
        by_level.append(row)
        _scaling_line(lev, 8**lev, row)
    say("    capsule arms (scripts/bench_speed.py: capsule_arm_xml) at l = 6 against joints:")
    say(SCALING_HEADER.format("joints"))
    by_joints = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in joint_counts:
            path = Path(tmp) / f"capsule-arm-{n}.xml"
            path.write_text(capsule_arm_xml(n))
            row = scaling_run(str(path), 6, "all", 120.0)
            by_joints.append(row)
            _scaling_line(n, 64**n, row)
    _scaling_plot(by_level, by_joints, out)
    say(f"wrote {out.relative_to(REPO) if out.is_relative_to(REPO) else out}")


def bench_memory(lev: int, time_limit: float) -> None:
    """Memory per sensed cell on a run that senses 1 M+ cells (arm6, stopped by a limit)."""
    row = scaling_run("arm6", lev, "all", time_limit)
    say(
        f"[4] memory: HD-I lazy on arm6 (6 joints) at l = {lev}, stopped at {time_limit:g} s "
        f"({row['status']}): {row['checks']:,} sensed cells, peak RSS {row['above_mb']:.0f} MB "
        f"above the loaded scene = {row['above_mb'] * 2**20 / max(1, row['checks']):.0f} B "
        "per sensed cell"
    )


def _scaling_plot(
    by_level: list[dict[str, Any]], by_joints: list[dict[str, Any]], out: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hdplan.files import atomic_output

    fig, axes = plt.subplots(2, 3, figsize=(11, 6))
    for row_axes, rows, key, label in (
        (axes[0], by_level, "l", "resolution l (2^l cells per joint), 3 joints"),
        (axes[1], by_joints, "joints", "joints (capsule arm), l = 6"),
    ):
        xs = [r[key] for r in rows]
        row_axes[0].semilogy(xs, [r["wall"] for r in rows], "o-", label="wall")
        row_axes[0].semilogy(xs, [r["cpu"] for r in rows], "s--", label="CPU")
        row_axes[0].set_ylabel("planning time [s]")
        row_axes[0].legend()
        row_axes[1].semilogy(xs, [r["checks"] for r in rows], "o-")
        row_axes[1].set_ylabel("collision checks")
        row_axes[2].plot(xs, [r["above_mb"] for r in rows], "o-")
        row_axes[2].set_ylabel("peak RSS above the scene [MB]")
        for ax in row_axes:
            ax.set_xlabel(label)
            ax.grid(True, alpha=0.3)
    fig.suptitle("HD-I, lazy sensing (scripts/bench_speed.py), under load")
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
    parser.add_argument("--scaling-joints", type=int, nargs="+", default=[3, 4, 5, 6, 7])
    parser.add_argument("--arm6-levels", type=int, nargs="*", default=[6, 7])
    parser.add_argument("--lazy-levels", type=int, nargs="+", default=[6, 7], help="[2b]")
    parser.add_argument("--no-lazy", action="store_true", help="skip A*/BF lazy [2b]")
    parser.add_argument(
        "--memory", type=float, default=0.0, metavar="SECONDS",
        help="[4]: HD-I on arm6 at l = 9 for this long (1 M+ sensed cells need about 40 s)",
    )  # fmt: skip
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
        if args.arm6_levels:
            bench_hdi_arm6(args.arm6_levels, args.repeat, plain_levels=[6])
    if not args.no_grid:
        bench_grid(args.repeat, plain=not args.no_plain)
    if not args.no_lazy:
        bench_lazy_grid(args.lazy_levels, args.repeat, plain=not args.no_plain)
    if not args.no_scaling:
        bench_scaling(args.scaling_levels, args.scaling_joints, args.plot)
    if args.memory > 0:
        bench_memory(9, args.memory)
    if args.table is not None:
        from hdplan.files import write_text

        cmd = "python scripts/bench_speed.py " + " ".join(argv if argv is not None else [])
        text = "# Planning speed\n\n`" + cmd.strip() + "`\n\n```\n" + "\n".join(_LINES) + "\n```\n"
        write_text(args.table, text)
        print(f"wrote {args.table}")


if __name__ == "__main__":
    main()
