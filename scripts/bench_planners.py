"""Benchmark the planners on the paper's two map sizes, and A* against scikit-image.

1. The 512 x 512 Moving AI maze (maze512-1-1), the longest problem of the
   scenario file's last bucket.
2. A 128^3 map of random axis-aligned boxes made here from a fixed seed (the size
   of the paper's 3-D C-space), start and goal far apart in one free component.

Each applicable planner runs on each map (the paper's rows, ``table1_entries`` and
``table2_entries`` of ``hdplan.reproduce.table_runs`` without D* Lite; corner cutting on) and the
table (``hdplan.sweeps.compare.format_text``) gives N, S, S_lb, S_route, P, checks, hits and
wall time. Then A*'s time, known grid and sensing as it goes, is compared with
``skimage.graph.MCP_Geometric`` (cost 1 on Free cells, inf on Obs, fully connected)
on the same grid and problem, and the path lengths are checked equal: with unit
costs MCP's diagonal costs are the Euclidean lengths, like ours
(``hdplan.reproduce.bench.bench_astar_vs_mcp``, the comparison of ``scripts/bench.py``).

Usage: python scripts/bench_planners.py [--benchmarks DIR] [--seed N] [--skip-class1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.ndimage as ndi

import hdplan
from hdplan import maps
from hdplan.reproduce.bench import astar_vs_mcp_lines, bench_astar_vs_mcp
from hdplan.reproduce.table_runs import table1_entries, table2_entries
from hdplan.sweeps import compare as tables
from hdplan.targets import benchmarks_dir
from hdplan.world import ArrayWorld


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
    # The paper's rows; D* Lite has its own benchmark (scripts/bench_dstar.py).
    entries = table1_entries() if occ.ndim == 2 else table2_entries()
    skip = {"dstar_lite", "class1"} if skip_class1 else {"dstar_lite"}
    entries = [e for e in entries if e.planner not in skip]
    print(tables.format_text(tables.compare(ArrayWorld(occ), start, goal, entries)))
    print("  A* against skimage.graph.MCP_Geometric (same grid and problem):")
    print("\n".join(astar_vs_mcp_lines(bench_astar_vs_mcp(occ, start, goal, repeat=1, lazy=True))))
    print()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--benchmarks", type=Path, default=benchmarks_dir())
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
