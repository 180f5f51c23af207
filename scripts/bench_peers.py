"""hdplan beside OMPL on every shipped scene: the side-by-side table, medians over seeds.

    python scripts/bench_peers.py [--seeds 10] [--time-limit 0.5] [--scenes scene,scene_mesh]

Needs the extra hdplan[peers] (``pip install -e ".[peers]"``). For each scene:
hdplan's A* on the classified grid and HD-I planning lazily (one run each), and
OMPL's RRTConnect, BIT*, AORRTC and PRM* with seeds 1..N, the scene's collision check
as their validity checker. Prints the table and writes ``renders/tables/peers.md``
and ``peers.json``. About 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdplan.errors import HdplanError
from hdplan.reproduce import default_out_dir
from hdplan.reproduce import side_by_side as sbs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", help="comma-separated scenes (default: every shipped one)")
    parser.add_argument("--seeds", type=int, default=sbs.DEFAULT_SEEDS, help="OMPL seeds 1..N")
    parser.add_argument("--time-limit", type=float, default=sbs.DEFAULT_TIME_LIMIT,
                        help="each OMPL run's budget [s]")  # fmt: skip
    parser.add_argument("--hdplan-time-limit", type=float, default=sbs.DEFAULT_HDPLAN_TIME_LIMIT,
                        help="each hdplan run's budget [s]")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="folder (renders/tables)")
    args = parser.parse_args(argv)
    try:
        doc = sbs.run_side_by_side(
            [s.strip() for s in args.scenes.split(",")] if args.scenes else None,
            seeds=args.seeds,
            time_limit=args.time_limit,
            hdplan_time_limit=args.hdplan_time_limit,
            log=print,
        )
    except HdplanError as e:
        print(f"bench_peers: {e}", file=sys.stderr)
        return 2
    print()
    print(sbs.side_by_side_markdown(doc))
    for p in sbs.write_side_by_side(doc, default_out_dir() if args.out is None else args.out):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
