"""``hdplan sweep``: every combination of targets, problems, planners and options on a
Dask cluster (:mod:`hdplan.sweeps`), or the summary of a results file; its own parser.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hdplan.cli.args import cluster_args, option_args
from hdplan.cli.common import (
    EXIT_NO_PATH,
    float_arg,
    int_arg,
    int_list,
    model_based,
    name_list,
    option_flags,
)
from hdplan.errors import InvalidOption
from hdplan.files import check_output_file, regular_file_or_none
from hdplan.targets import DEFAULT_RESOLUTION


def add_sweep_parser(sub: Any) -> argparse.ArgumentParser:
    """Add ``hdplan sweep`` to the commands ``sub``; return its parser."""
    sw = sub.add_parser(
        "sweep",
        help="every combination of targets, problems, planners and options, on Dask",
        description="Run every combination of targets, problems, planners and options on a "
        "Dask cluster; one JSON line per run in --out, appended as results arrive. A rerun "
        "runs only what is missing. '--summary RESULTS.jsonl' summarises a results file.",
    )
    sw.add_argument(
        "targets",
        nargs="*",
        metavar="TARGET",
        help="map files, MJCF scenes, shipped scene names, globs ('maps/*.png')",
    )
    sw.add_argument("--summary", metavar="RESULTS", help="only summarise this results file")
    sw.add_argument("--out", "-o", metavar="RESULTS.jsonl", help="results file (JSON Lines)")
    sw.add_argument(
        "--planners",
        type=name_list,
        default=["bf", "astar", "hdi"],
        help="comma-separated registry names (default bf,astar,hdi)",
    )
    sw.add_argument(
        "--scenarios",
        metavar="all|A:B|N",
        help="maps: the .scen beside each map: all, buckets A to B, or a seeded sample of N",
    )
    sw.add_argument(
        "--pairs",
        type=int_arg,
        default=0,
        metavar="N",
        help="N seeded random collision-free start/goal pairs per target",
    )
    sw.add_argument("--seed", type=int_arg, default=0, help="seed of --pairs and of a sample")
    sw.add_argument(
        "--min-distance",
        type=float_arg,
        default=0.0,
        metavar="D",
        help="pairs: least start-goal distance [cells]",
    )
    sw.add_argument(
        "--min-hits",
        type=int_arg,
        default=0,
        metavar="K",
        help="pairs: the straight start-goal segment enters Obs at least K times",
    )
    sw.add_argument(
        "--keyframes",
        type=name_list,
        default=[],
        metavar="START:GOAL,...",
        help="scenes: keyframe pairs (default start:goal without other problems)",
    )
    option_args(sw, lists=True)  # e.g. --alpha 0.03,0.1; Class1 runs both directions
    sw.add_argument(
        "--peer-seeds", dest="seed_grid", type=int_list, metavar="LIST",
        help="OMPL planners (rrtconnect, bitstar, aorrtc, prmstar; scenes): their random "
        "seeds, e.g. 1,2,3 (default 1); their budget is --time-limit (default 1 s)",
    )  # fmt: skip
    sw.add_argument(
        "--corner-cutting",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="diagonal moves past Obs corners (default on)",
    )
    sw.add_argument(
        "--resolution",
        "-l",
        type=int_arg,
        default=DEFAULT_RESOLUTION,
        help=f"scenes: 2^l cells per joint (default {DEFAULT_RESOLUTION})",
    )
    sw.add_argument("--joints", type=name_list, help="scenes: planning joints, comma-separated")
    sw.add_argument("--hold", help="scenes: keyframe that holds the other joints")
    sw.add_argument("--margin", type=float_arg, default=0.0, help="scenes: clearance margin [m]")
    sw.add_argument(
        "--eager", action="store_true", help=f"{'/'.join(model_based())}: classify the grid first"
    )
    sw.add_argument("--max-expansions", type=int_arg, help="stop a run after this many expansions")
    sw.add_argument("--time-limit", type=float_arg, help="stop a run after this many seconds")
    sw.add_argument("--cache-dir", help="scenes: cache of classified grids")
    sw.add_argument(
        "--batch", type=int_arg, metavar="K", help="runs per Dask task (default: sized to ~0.5 s)"
    )
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    cluster_args(sw, default="one per usable core; 0: in this process, without Dask")
    sw.set_defaults(run=cmd_sweep)
    return sw


def cmd_sweep(args: argparse.Namespace) -> int:
    """``hdplan sweep``: run the sweep into --out and summarise it, or --summary only."""
    from hdplan.sweeps import read_rows, sweep
    from hdplan.sweeps.summary import summarize, summary_paths, write_summary

    if args.summary is not None:
        if args.targets or args.out:
            raise InvalidOption("--summary RESULTS only summarises; give no targets or --out")
        kind = regular_file_or_none(args.summary)
        if kind is not None:
            raise InvalidOption(f"--summary {args.summary} is {kind}, not a results file")
        if not Path(args.summary).is_file():
            raise InvalidOption(f"--summary {args.summary}: no such results file")
        for p in summary_paths(Path(args.summary)).values():
            check_output_file(p, "--summary's output")
        read = read_rows(args.summary)
        if read.dropped:
            print(f"{args.summary}: {read.dropped} left out (damaged last line)")
        summary = summarize(read.rows)
        print(summary.markdown())
        for p in write_summary(args.summary, summary):
            print(f"wrote {p}")
        return 0
    if not args.targets:
        raise InvalidOption("name at least one target (map, scene, glob), or give --summary")
    if not args.out:
        raise InvalidOption("give --out RESULTS.jsonl: the sweep's results file")
    check_cluster_args(args)
    grid = {k: getattr(args, k) for k in option_flags() if getattr(args, k) is not None}
    if args.seed_grid is not None:
        grid["seed"] = args.seed_grid
    report = sweep(
        args.targets,
        out=args.out,
        planners=args.planners,
        options=grid,
        scenarios=args.scenarios,
        pairs=args.pairs,
        seed=args.seed,
        min_distance=args.min_distance,
        min_hits=args.min_hits,
        keyframes=args.keyframes,
        corner_cutting=args.corner_cutting,
        resolution=args.resolution,
        joints=args.joints,
        hold=args.hold,
        margin=args.margin,
        eager=args.eager,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
        cache_dir=args.cache_dir,
        scheduler=args.scheduler,
        workers=args.workers,
        batch=args.batch,
        progress=False if args.no_progress else None,
        log=print,
    )
    where = f"{report.workers} Dask workers" if report.workers else "this process"
    redo = f"; redid {report.redone}" if report.redone else ""
    print(
        f"{report.out}: {report.total} runs, {report.skipped} already there, "
        f"{report.ran} run now on {where} in {report.wall_time:.1f} s{redo}"
    )
    rows = read_rows(report.out).rows
    summary = summarize(rows)
    print(summary.markdown())

    print("wrote " + ", ".join(str(p) for p in summary_paths(Path(report.out)).values()))
    bad = sum(1 for r in rows if r.get("status") == "error")
    return EXIT_NO_PATH if bad else 0


def check_cluster_args(args: argparse.Namespace) -> None:
    """--scheduler, --workers and --batch, before any work."""
    from hdplan.sweeps import check_workers
    from hdplan.sweeps.cluster import check_scheduler

    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    if args.workers is not None and args.workers < 0:
        raise InvalidOption(f"--workers must be >= 0, got {args.workers}")
    if getattr(args, "batch", None) is not None and args.batch < 1:
        raise InvalidOption(f"--batch must be >= 1, got {args.batch}")
    if args.workers == 0 and args.command == "sample":
        raise InvalidOption("--workers must be >= 1 (leave it out to classify here)")
    check_workers(args.workers)
