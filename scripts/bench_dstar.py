"""D* Lite's search speed against hdplan's A*: vertex expansions per second, one run.

Both are pure Python on the same machine, in the same process, one after the other
(the best of ``--repeat`` runs each). Three problems:

1. Known map: the Table-1 map ``models/maps/paper512.png`` classified first
   (eager), corner cutting: D* Lite's first plan is one backward search, A* one
   forward search; the search alone.
2. The same problem sensed lazily (Table 1's rule): D* Lite replans as it senses;
   its time includes sensing and moving, A*'s its lazy sensing.
3. The 128^3 random-box map of ``scripts/bench_planners.py`` (seed 7), eager.

Expansions: A* counts nodes moved to CLOSED, D* Lite its vertex expansions (over-
and under-consistent). Usage: python scripts/bench_dstar.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import hdplan
from hdplan.reproduce.paper_map import PAPER_MAP_GOAL, PAPER_MAP_START, load_paper_map

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planners import boxes_map_3d, far_apart


def best_of(
    repeat: int, occ: np.ndarray, start: tuple, goal: tuple, planner: str, eager: bool
) -> hdplan.PlanResult:
    """The fastest of ``repeat`` runs (eager: every cell classified first, for both)."""
    runs = [hdplan.plan(occ, start, goal, planner=planner, eager=eager) for _ in range(repeat)]
    return min(runs, key=lambda r: r.wall_time)


def line(name: str, r: hdplan.PlanResult) -> str:
    rate = r.expansions / r.wall_time if r.wall_time > 0 else float("inf")
    return (
        f"  {name:<10} {r.status.value:<8} P = {r.P:9.3f}  expansions {r.expansions:>8d}  "
        f"time {r.wall_time:7.3f} s  {rate:>9,.0f} expansions/s"
    )


def compare(title: str, occ: np.ndarray, start: tuple, goal: tuple, eager: bool, k: int) -> None:
    print(f"== {title}: shape {occ.shape}, start {start}, goal {goal}, "
          f"{'known map (eager)' if eager else 'sensed lazily'}")  # fmt: skip
    a = best_of(k, occ, start, goal, "astar", eager)
    d = best_of(k, occ, start, goal, "dstar_lite", eager)
    print(line("A*", a))
    print(line("D* Lite", d))
    ra, rd = a.expansions / a.wall_time, d.expansions / d.wall_time
    print(f"  D* Lite / A* expansions per second: {rd / ra:.2f}")
    if eager:
        print(f"  same length: {abs(a.P - d.P) < 1e-6}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="runs per planner; the best counts")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    occ = load_paper_map()
    compare("Table-1 map", occ, PAPER_MAP_START, PAPER_MAP_GOAL, True, args.repeat)
    compare("Table-1 map", occ, PAPER_MAP_START, PAPER_MAP_GOAL, False, args.repeat)
    occ3, _ = boxes_map_3d(7, 128, 300, 24)
    s3, g3, _ = far_apart(occ3)
    compare("128^3 random boxes", occ3, s3, g3, True, args.repeat)
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
