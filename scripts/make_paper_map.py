"""Draw the 2-D map of Table 1, ``models/maps/paper512.png``, and its README.

    python scripts/make_paper_map.py [--out models/maps]

A 512x512 digital map (dark = Obs) that resembles the paper's Fig. 2-6: a few large
obstacles between a start in the lower left (row 472, col 40) and a goal in the
upper right (row 40, col 472), some concave so that they trap a greedy robot. It
is drawn deterministically with numpy on the cell centres
(``hdplan.paper_map.draw_paper_map``):

1. three designed concave obstacles across the straight line from start to goal:
   a cup (U) with its mouth toward the start, a long wall with a pocket (two teeth)
   facing the start, and a chevron (V) pointing at the goal;
2. seeded random convex obstacles (``numpy.random.default_rng(1999)``: ellipses or
   rectangles, random size and orientation), each kept 10 cells from every other
   obstacle and 30 cells from start and goal, never splitting the Free cells in
   two, added until the map has the paper's 32368 Obs cells (12.35 %; the last one
   overshoots a little).

The layout was fixed before any planner ran on it: it is not tuned to make any of
the paper's relations hold. The README beside the map gives start, goal, the
obstacle share and the shapes' coordinates.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hdplan.files import write_text
from hdplan.reproduce import paper_map

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "models" / "maps", help="folder")
    parser.add_argument("--seed", type=int, default=paper_map.PAPER_MAP_SEED, help="RNG seed")
    args = parser.parse_args()

    occ = paper_map.draw_paper_map(args.seed)
    png = paper_map.save_map_png(occ, args.out / paper_map.PAPER_MAP_NAME)
    readme = write_text(args.out / "README.md", paper_map.paper_map_readme(occ))
    obs = int(occ.sum())
    print(f"wrote {png} ({obs} Obs of {occ.size}, {100 * obs / occ.size:.2f} %) and {readme}")


if __name__ == "__main__":
    main()
