"""How far past its time limit does a planning run go? Every planner, lazy and eager.

For each grid, planner and sensing mode (BF, A*, Class1 (2-D only), HD-I; lazy and
eager) the run gets a time limit and the script measures the true wall time of
``hdplan.plan`` around the call (classification, search and result assembly
included). A run that ends before its limit (success or no path) is shown as such;
one stopped by the limit must end within max(10 % of the limit, 0.1 s) of it.

Grids:
  2-D maze    the shipped Moving AI maze512-1-1 (512 x 512), its last problem
  2-D 2^20    a procedural 2^20 x 2^20 grid (one long wall with a gap): lazy only,
              eager classification is refused (it would need 1 TiB)
  3-D ring    the shipped scene_ring at l = 7 (128^3, no path: a search of the
              whole free component), MuJoCo collision checks; eager classifies
              with an empty cache, so the limit falls inside the classification
  3-D l=20    the default scene at l = 20 (2^20 cells per joint), lazy; eager is
              refused (memory)

Usage: python scripts/bench_limits.py [--limits 0.3,1.0] [--quick]
Exit status 1 when any run overshoots the tolerance.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt

import hdplan
from hdplan import maps
from hdplan.errors import HdplanError
from hdplan.planners import PLANNERS
from hdplan.targets import benchmarks_dir, load_target

REPO = Path(__file__).resolve().parents[1]


class WallWorld:
    """A 2^20 x 2^20 grid, computed on demand: a wall down column 2^19 with a gap
    in its last row (nothing is stored, so only lazy sensing can use it)."""

    def __init__(self, side: int = 1 << 20) -> None:
        self.side = side

    @property
    def shape(self) -> tuple[int, ...]:
        return (self.side, self.side)

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        c = np.asarray(cells).reshape(-1, 2)
        return (c[:, 1] == self.side // 2) & (c[:, 0] < self.side - 1)


Case = tuple[str, Callable[[bool], tuple[object, tuple[int, ...], tuple[int, ...]]], int]


def _maze(_eager: bool) -> tuple[object, tuple[int, ...], tuple[int, ...]]:
    d = benchmarks_dir()
    occ = maps.load(d / "maze512-1-1.map")
    sc = maps.load_scenarios(d / "maze512-1-1.map.scen")[-1]
    return occ, sc.start, sc.goal


def _wall(_eager: bool) -> tuple[object, tuple[int, ...], tuple[int, ...]]:
    side = 1 << 20
    return WallWorld(side), (side // 2, 0), (side // 2, side - 1)


def _scene(name: str, level: int) -> Callable[[bool], tuple[object, tuple, tuple]]:
    def make(_eager: bool) -> tuple[object, tuple[int, ...], tuple[int, ...]]:
        cache = tempfile.mkdtemp(prefix="bench_limits_")  # empty: eager classifies
        t = load_target(name, resolution=level, cache_dir=cache)
        return t.world, t.start, t.goal

    return make


CASES: list[Case] = [
    ("2-D maze 512^2", _maze, 2),
    ("2-D 2^20 x 2^20", _wall, 2),
    ("3-D ring l=7", _scene("scene_ring", 7), 3),
    ("3-D scene l=20", _scene("scene", 20), 3),
]


def tolerance(limit: float) -> float:
    return max(0.1 * limit, 0.1)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--limits", default="0.3,1.0", help="time limits [s], comma-separated")
    p.add_argument("--quick", action="store_true", help="only the first limit")
    args = p.parse_args()
    limits = [float(v) for v in args.limits.split(",")]
    if args.quick:
        limits = limits[:1]

    print(f"{'grid':<16} {'planner':<7} {'sensing':<7} {'limit':>6} {'status':<16} "
          f"{'wall':>7} {'reported':>8} {'over':>7} {'tol':>5}  ok")  # fmt: skip
    worst = 0.0
    earliest = 0.0
    failed = 0
    for label, make, ndim in CASES:
        for planner in ("bf", "astar", "class1", "hdi"):
            if not PLANNERS[planner].applies_to(ndim):
                continue
            for eager in (False, True):
                for limit in limits:
                    world, start, goal = make(eager)
                    mode = "eager" if eager else "lazy"
                    t0 = time.perf_counter()
                    try:
                        r = hdplan.plan(
                            world, start, goal, planner=planner, eager=eager, time_limit=limit
                        )
                    except HdplanError as e:
                        print(f"{label:<16} {planner:<7} {mode:<7} {limit:>6.2f} refused: "
                              f"{str(e)[:70]}")  # fmt: skip
                        continue
                    wall = time.perf_counter() - t0
                    over = wall - limit
                    stopped = r.status.value == "time_limit"
                    ok = (not stopped and wall <= limit + tolerance(limit)) or (
                        stopped and over <= tolerance(limit)
                    )
                    if stopped:
                        worst = max(worst, over / limit)
                        earliest = min(earliest, over / limit)
                    failed += not ok
                    verdict = "yes" if ok else "NO"
                    print(f"{label:<16} {planner:<7} {mode:<7} {limit:>6.2f} "
                          f"{r.status.value:<16} {wall:>7.3f} {r.wall_time:>8.3f} "
                          f"{over:>+7.3f} {tolerance(limit):>5.2f}  {verdict}")  # fmt: skip
                    sys.stdout.flush()
    print(f"\nruns stopped by their limit ended between {100 * earliest:+.1f} % and "
          f"{100 * worst:+.1f} % of the limit; {failed} run(s) more than max(10 %, 0.1 s) "
          "past it")  # fmt: skip
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
