"""HD-I on the shipped 6-joint arm (models/arm6) with all six joints planned, at l = 5, 6, 7.

    python scripts/bench_arm6.py                     # HD-I at l = 5, 6, 7
    python scripts/bench_arm6.py --astar             # also A* (full knowledge, lazy)
    python scripts/bench_arm6.py -l 7 --planners astar --astar-time-limit 150
    python scripts/bench_arm6.py -l 5 6 --markdown renders/arm6/bench.md

Each run is a fresh process, so that its peak resident memory (RSS, from
getrusage) is its own: N, S, P, P_refined (the learned path: the shortest path
through the cells HD-I sensed as Free), collision checks, time and RSS. A* plans
lazily with full knowledge of the map (its P is the shortest path on the grid);
``--astar-time-limit`` stops it (status time_limit) where it would run too long.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

from hdplan.files import write_text

CHILD = """
import json, resource, sys, time
import hdplan
from hdplan.targets import load_target
l, planner, limit = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
target = load_target("arm6", resolution=l, joints="all")
t0 = time.perf_counter()
r = hdplan.plan(target.world, target.start, target.goal, planner=planner,
                refine=planner == "hdi", time_limit=limit if limit > 0 else None)
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"l": l, "planner": planner, "status": r.status.value, "N": r.N, "S": r.S,
                  "P": r.P, "P_refined": r.P_refined, "checks": r.checks,
                  "time_s": r.wall_time, "rss_mib": rss}))
"""

COLUMNS = ("l", "planner", "status", "N", "S", "P", "P_refined", "checks", "time_s", "rss_mib")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("-l", "--resolutions", type=int, nargs="+", default=[5, 6, 7])
    p.add_argument("--astar", action="store_true", help="also run A* (full knowledge)")
    p.add_argument(
        "--planners", help="comma-separated, e.g. astar (default hdi, --astar adds astar)"
    )
    p.add_argument("--astar-time-limit", type=float, default=150.0, help="[s] per A* run")
    p.add_argument("--markdown", help="also write the table as Markdown to this file")
    args = p.parse_args()
    rows = []
    for res in args.resolutions:
        planners = ("hdi", "astar") if args.astar else ("hdi",)
        if args.planners:
            planners = tuple(x.strip() for x in args.planners.split(","))
        for planner in planners:
            limit = args.astar_time_limit if planner == "astar" else 0.0
            out = subprocess.run(
                [sys.executable, "-c", CHILD, str(res), planner, str(limit)],
                check=True,
                capture_output=True,
                text=True,
            )
            row = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(row)
            print(_line(row), flush=True)
    table = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    table += ["| " + " | ".join(_fmt(r[c]) for c in COLUMNS) + " |" for r in rows]
    print("\n".join(table))
    if args.markdown:
        print(f"wrote {write_text(args.markdown, chr(10).join(table) + chr(10))}")
    return 0


def _fmt(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.1f}" if abs(v) >= 1 else f"{v:.2f}"
    return str(v)


def _line(row: dict[str, object]) -> str:
    return "  ".join(f"{c}={_fmt(row[c])}" for c in COLUMNS)


if __name__ == "__main__":
    sys.exit(main())
