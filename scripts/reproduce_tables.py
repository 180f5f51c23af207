"""Reproduce the paper's Tables 1 and 2 and write them, their pictures and an alpha sweep.

    python scripts/reproduce_tables.py [--out renders/tables] [--no-maze] [--no-pictures]
    python scripts/reproduce_tables.py --statistics reduced|full [--workers N | --scheduler A]

Table 1 (2-D, 512x512): BF, A*, Class1 CW and CCW, HD-I at alpha = 0.03 on the
shipped map ``models/maps/paper512.png`` and on the Moving AI maze ``maze512-1-1``
(its last problem; skipped when ``models/maps/movingai`` or ``$HDPLAN_BENCHMARKS``
does not have it). Table 2 (3-DOF arm, 128^3): BF, A*, HD-I at alpha = 0.5 on the
shipped scenes ``scene`` and ``scene_mesh``, planned lazily. Beside each row the
paper's numbers, below each table the paper's relations, held or not, with the
ratios. Then HD-I's N, S, P for alpha from 0.01 to 0.99 on the Table-1 map and the
default scene. Writes Markdown and JSON per table, one picture per planner and a
montage per table (Fig. 2-6 and Fig. 10 styles), ``alpha_sweep.png``/``.md``, and
``RESULTS.md`` (the README's Results section, with ``bench.md`` if
``scripts/bench.py`` has run).

The first run classifies the two 128^3 grids for the C-space views (after the lazy
planning, so the planning times stay lazy); later runs load them from the cache
(``$HDPLAN_CACHE`` or ``~/.cache/hdplan``).

``--statistics`` runs instead the tables as statistics (``hdplan.reproduce.statistics``):
each table as a sweep over many problems on Dask, each relation as the share of
problems where it held and its median ratio [IQR]; into ``renders/tables/statistics/``
(``table1-<size>.jsonl``, ``.summary.md/.json/.png``, ``STATISTICS-<size>.md``). A rerun
resumes where an interrupted one stopped.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from hdplan import reproduce
from hdplan.files import write_text
from hdplan.reproduce import statistics
from hdplan.reproduce.sweep import sweep_markdown
from hdplan.reproduce.table_outputs import table_text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=reproduce.default_out_dir(), help="folder")
    parser.add_argument("--no-maze", action="store_true", help="skip Table 1 on the maze")
    parser.add_argument("--no-pictures", action="store_true", help="skip the pictures")
    parser.add_argument(
        "--statistics", choices=("reduced", "full"), help="the tables as sweep statistics"
    )
    parser.add_argument(
        "--tables",
        default="1,2,3",
        help="--statistics: which parts (1, 2: the tables; 3: HD-I's alpha sweep)",
    )
    parser.add_argument("--workers", type=int, help="--statistics: local Dask workers")
    parser.add_argument("--scheduler", help="--statistics: a running Dask scheduler")
    args = parser.parse_args()
    if args.statistics:
        _statistics(args)
        return

    t0 = time.perf_counter()
    out = reproduce.reproduce(
        args.out, maze=not args.no_maze, pictures=not args.no_pictures, log=print
    )
    for run in out.tables:
        print()
        print(table_text(run))
    for msg in out.skipped:
        print(f"\n{msg}")
    print("\nHD-I alpha sweep:")
    print(sweep_markdown(out.sweeps))
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in out.times.items() if k != "total")
    print(f"wrote {len(out.files)} files to {args.out}")
    print(f"total {time.perf_counter() - t0:.1f} s ({stages})")


def _statistics(args: argparse.Namespace) -> None:
    scale = statistics.SCALES[args.statistics]
    out = args.out / "statistics"
    t0 = time.perf_counter()
    done = statistics.run_statistics(
        out,
        scale,
        workers=args.workers,
        scheduler=args.scheduler,
        tables=[int(t) for t in args.tables.split(",")],
        log=print,
    )
    text = statistics.statistics_markdown(done, scale)
    path = write_text(out / f"STATISTICS-{scale.name}.md", text)
    print(text)
    print(f"wrote {path}; total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
