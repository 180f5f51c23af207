"""Benchmark the planners on the paper's two map sizes, and A* against scikit-image.

1. The 512 x 512 Moving AI maze (maze512-1-1), the longest problem of the
   scenario file's last bucket.
2. A 128^3 map of random axis-aligned boxes made here from a fixed seed (the size
   of the paper's 3-D C-space), start and goal far apart in one free component.

Each applicable planner runs on each map (paper's rule: corner cutting on) and the
table gives N, S, S_lb, S_route, P, checks, hits and wall time. Then A*'s time is
compared with ``skimage.graph.MCP_Geometric`` (cost 1 on Free cells, inf on Obs,
fully connected) on the same grid and problem, and the path lengths are checked
equal: with unit costs MCP's diagonal costs are the Euclidean lengths, like ours.

Usage: python scripts/bench_planners.py [--benchmarks DIR] [--seed N] [--skip-class1]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.ndimage as ndi
from skimage.graph import MCP_Geometric

import hdplan
from hdplan import maps

REPO = Path(__file__).resolve().parents[1]


def default_benchmarks() -> Path:
    env = os.environ.get("HDPLAN_BENCHMARKS")
    return Path(env) if env else REPO / "models" / "maps" / "movingai"


def boxes_map_3d(seed: int, side: int, n_boxes: int, max_box: int) -> tuple[np.ndarray, str]:
    """Random axis-aligned boxes in a side^3 grid; returns the map and how it was made."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((side,) * 3, dtype=bool)
    for _ in range(n_boxes):
        lo = rng.integers(0, side, size=3)
        size = rng.integers(2, max_box + 1, size=3)
        occ[tuple(slice(a, a + s) for a, s in zip(lo, size, strict=True))] = True
    how = (
        f"{side}^3 grid, {n_boxes} axis-aligned boxes (np.random.default_rng({seed}); "
        f"corner uniform in the grid, each side uniform in 2..{max_box} cells, clipped)"
    )
    return occ, how


def far_apart(occ: np.ndarray) -> tuple[tuple[int, ...], tuple[int, ...], int]:
    """Start and goal in the largest free component (26-connected), far apart:
    the component's cells nearest the grid's corners (0, 0, 0) and (n-1, n-1, n-1)."""
    labels, _ = ndi.label(~occ, structure=np.ones((3,) * occ.ndim, dtype=bool))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(np.argmax(sizes)))
    key = cells.sum(axis=1)
    start = tuple(int(x) for x in cells[np.argmin(key)])
    goal = tuple(int(x) for x in cells[np.argmax(key)])
    return start, goal, int(sizes.max())


def planner_runs(ndim: int, skip_class1: bool) -> list[tuple[str, str, dict]]:
    runs: list[tuple[str, str, dict]] = [("BF", "bf", {}), ("A*", "astar", {})]
    if ndim == 2:
        if not skip_class1:
            runs += [
                ("Class1 CW", "class1", {"direction": "cw"}),
                ("Class1 CCW", "class1", {"direction": "ccw"}),
            ]
        runs.append(("HD-I a=0.03", "hdi", {"alpha": 0.03}))
    else:
        runs.append(("HD-I a=0.5", "hdi", {"alpha": 0.5}))
    return runs


def table(results: list[tuple[str, hdplan.PlanResult]]) -> str:
    head = (
        f"{'planner':<12} {'status':<8} {'N':>8} {'S':>13} {'S_lb':>13} {'S_route':>13} "
        f"{'P':>9} {'checks':>8} {'hits':>5} {'time[s]':>8}"
    )
    lines = [head, "-" * len(head)]
    for name, r in results:
        lines.append(
            f"{name:<12} {r.status.value:<8} {r.N:>8d} {r.S:>13.1f} {r.S_lb:>13.1f} "
            f"{r.S_route:>13.1f} {r.P:>9.1f} {r.checks:>8d} {r.hits:>5d} {r.wall_time:>8.2f}"
        )
    return "\n".join(lines)


def compare_mcp(occ: np.ndarray, start: tuple[int, ...], goal: tuple[int, ...]) -> str:
    """A* (corner cutting on, lazy and eager) against MCP_Geometric on one problem."""
    t = time.perf_counter()
    lazy = hdplan.plan(occ, start, goal, planner="astar", corner_cutting=True)
    t_lazy = time.perf_counter() - t
    t = time.perf_counter()
    eager = hdplan.plan(occ, start, goal, planner="astar", corner_cutting=True, eager=True)
    t_eager = time.perf_counter() - t
    t = time.perf_counter()
    costs = np.where(occ, np.inf, 1.0)
    mcp = MCP_Geometric(costs, fully_connected=True)
    cumulative, _ = mcp.find_costs([start], [goal])
    t_mcp = time.perf_counter() - t
    mcp_len = float(cumulative[goal])
    mcp_path = mcp.traceback(goal)
    same = abs(lazy.P - mcp_len) < 1e-6 and abs(eager.P - mcp_len) < 1e-6
    return "\n".join(
        [
            f"  A* lazy : P = {lazy.P:.6f}  time {t_lazy:7.3f} s  "
            f"({t_lazy / t_mcp:.1f} x MCP_Geometric)",
            f"  A* eager: P = {eager.P:.6f}  time {t_eager:7.3f} s  "
            f"({t_eager / t_mcp:.1f} x MCP_Geometric)",
            f"  MCP_Geometric: cost = {mcp_len:.6f}  time {t_mcp:7.3f} s  "
            f"(path of {len(mcp_path)} cells)",
            f"  path lengths equal (|diff| < 1e-6): {same}",
        ]
    )


def run_map(
    title: str, occ: np.ndarray, start: tuple, goal: tuple, notes: list[str], skip_class1: bool
) -> None:
    print(f"== {title}")
    for note in notes:
        print(f"  {note}")
    print(
        f"  shape {occ.shape}, Free {int((~occ).sum())}, Obs {int(occ.sum())} "
        f"({occ.mean():.1%}); start {start}, goal {goal}, d(start, goal) = "
        f"{hdplan.grid.distance(start, goal):.1f}; corner cutting on"
    )
    results = []
    for name, planner, options in planner_runs(occ.ndim, skip_class1):
        r = hdplan.plan(occ, start, goal, planner=planner, corner_cutting=True, **options)
        results.append((name, r))
    print(table(results))
    print("  A* against skimage.graph.MCP_Geometric (same grid and problem):")
    print(compare_mcp(occ, start, goal))
    print()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--benchmarks", type=Path, default=default_benchmarks())
    ap.add_argument("--seed", type=int, default=7, help="seed of the 128^3 box map")
    ap.add_argument("--boxes", type=int, default=300, help="boxes in the 128^3 map")
    ap.add_argument("--max-box", type=int, default=24, help="largest box side [cells]")
    ap.add_argument("--skip-class1", action="store_true", help="leave out Class1 (slow)")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    maze_file = args.benchmarks / "maze512-1-1.map"
    if maze_file.is_file():
        occ = maps.load(maze_file)
        scen = maps.load_scenarios(args.benchmarks / "maze512-1-1.map.scen")
        last = max(s.bucket for s in scen)
        s = max((s for s in scen if s.bucket == last), key=lambda s: s.optimal)
        check = hdplan.plan(occ, s.start, s.goal, planner="astar", corner_cutting=False)
        notes = [
            f"{maze_file.name}, scenario bucket {last} (the last), its longest problem; "
            f"Moving AI optimal (no corner cutting) {s.optimal:g}, A* without corner "
            f"cutting: P = {check.P:g} ({check.wall_time:.2f} s)"
        ]
        run_map("2-D: 512 x 512 maze", occ, s.start, s.goal, notes, args.skip_class1)
    else:
        print(f"== 2-D maze skipped: {maze_file} not found (set HDPLAN_BENCHMARKS)\n")

    occ3, how = boxes_map_3d(args.seed, 128, args.boxes, args.max_box)
    start, goal, comp = far_apart(occ3)
    notes = [
        how,
        f"start and goal: the cells of the largest free 26-connected component "
        f"({comp} cells) nearest the corners (0,0,0) and (127,127,127)",
    ]
    run_map("3-D: 128^3 random boxes", occ3, start, goal, notes, args.skip_class1)
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
