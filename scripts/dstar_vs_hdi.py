"""HD-I and D* Lite side by side on the problems of Tables 1 and 2 (same sensing).

    python scripts/dstar_vs_hdi.py [--no-maze] [--markdown PATH]

Runs only the two sensor-based planners (HD-I at the paper's alpha, D* Lite with
lookahead 1) on the Table-1 map, the Moving AI maze's longest problem (shipped
in ``models/maps/movingai``, or ``$HDPLAN_BENCHMARKS``) and the two shipped scenes at 128^3, sensed
lazily, and prints each table with the HD-I vs D* Lite ratios. The full tables,
with BF, A* and Class1 too, come from ``scripts/reproduce_tables.py``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hdplan.files import write_text
from hdplan.reproduce.maze import load_maze
from hdplan.reproduce.pipeline import table1_maze, table1_paper, table2_scene
from hdplan.reproduce.table_outputs import table_markdown
from hdplan.reproduce.table_runs import DSTAR
from hdplan.sweeps.compare import Entry
from hdplan.sweeps.relations import PAPER_ALPHA
from hdplan.targets import load_target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-maze", action="store_true", help="skip the maze")
    parser.add_argument("--markdown", type=Path, help="also write the tables here")
    args = parser.parse_args()
    t0 = time.perf_counter()
    rows = {
        p: [Entry("HD-I", "hdi", {"alpha": PAPER_ALPHA[p]}), Entry(DSTAR, "dstar_lite")]
        for p in (1, 2)
    }
    runs = [table1_paper(entries=rows[1], log=print)]
    maze = None if args.no_maze else load_maze()
    if maze is not None:
        runs.append(table1_maze(maze, entries=rows[1], log=print))
    for name in ("scene", "scene_mesh"):
        target = load_target(name, resolution=7)
        runs.append(table2_scene(target, entries=rows[2], log=print))
    text = "\n".join(table_markdown(run) for run in runs)
    print()
    print(text)
    if args.markdown is not None:
        write_text(args.markdown, text)
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
