"""Everything into ``renders/tables/``: Tables 1 and 2, the alpha sweep, the pictures.

:func:`table1_paper`, :func:`table1_maze` and :func:`table2_scene` run one table
each; :func:`reproduce` runs them all, the sweep and the pictures, and writes the
files and ``RESULTS.md``. ``scripts/reproduce_tables.py`` calls it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdplan.api import plan
from hdplan.files import write_text
from hdplan.mujoco.versions import mujoco_version
from hdplan.reproduce._common import (
    ALPHA,
    BoolGrid,
    Log,
    _quiet,
    _repo_relative,
    prose,
)
from hdplan.reproduce.maze import MAZE_NAME, MazeProblem, load_maze
from hdplan.reproduce.paper_map import (
    PAPER_MAP_GOAL,
    PAPER_MAP_START,
    load_paper_map,
    paper_map_path,
)
from hdplan.reproduce.results import write_results
from hdplan.reproduce.sweep import ALPHAS, SweepPoint, alpha_sweep, plot_alpha_sweep, sweep_markdown
from hdplan.reproduce.table_outputs import cspace_pictures, map_pictures, write_table
from hdplan.reproduce.table_runs import TableRun, map_facts, run_table, with_free_cells
from hdplan.sweeps.compare import Entry
from hdplan.sweeps.relations import PAPER_ALPHA
from hdplan.targets import SceneTarget, benchmarks_dir, load_target
from hdplan.world import ArrayWorld

if TYPE_CHECKING:
    from hdplan.targets import Target


@dataclasses.dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` made: the tables, the sweeps, the files, the times [s]."""

    tables: tuple[TableRun, ...]
    sweeps: Mapping[str, Sequence[SweepPoint]]
    files: tuple[Path, ...]
    times: Mapping[str, float]
    skipped: tuple[str, ...]


# A .scen's optimal length and ours are equal within this share: the file prints its
# lengths rounded, and computed them with its own sqrt(2).
SCEN_LENGTH_TOL = 1e-3


def _counts(occ: BoolGrid) -> dict[str, Any]:
    """A map's cells, Obs and Free cells, and its Obs share [%], for the prose."""
    obs = int(occ.sum())
    return {"cells": occ.size, "obs": obs, "free": occ.size - obs, "share": 100 * obs / occ.size}


def table1_paper(
    occ: BoolGrid | None = None,
    *,
    entries: Sequence[Entry] | None = None,
    log: Log = _quiet,
) -> TableRun:
    """Table 1 on the shipped map from :data:`PAPER_MAP_START` to :data:`PAPER_MAP_GOAL`.

    ``entries``: the rows (default :func:`table1_entries`); likewise below."""
    occ = load_paper_map() if occ is None else occ
    counts = _counts(occ)
    rel = _repo_relative(paper_map_path())
    log(f"Table 1 on {rel} ({counts['obs']} Obs, {counts['share']:.1f} %)")
    return run_table(
        "table1_paper",
        prose("title_table1_paper", rel=rel, alpha=PAPER_ALPHA[1]),
        ArrayWorld(occ),
        PAPER_MAP_START,
        PAPER_MAP_GOAL,
        entries,
        paper_table=1,
        problem=prose(
            "problem_table1_paper", rel=rel, start=PAPER_MAP_START, goal=PAPER_MAP_GOAL, **counts
        ),
        info={"source": str(rel), "sensing": "lazy", **map_facts(occ)},
        notes=[prose("note_table1_paper")],
        log=log,
    )


def _portable(p: Path) -> str:
    rel = _repo_relative(p)
    return rel.as_posix() if not rel.is_absolute() else p.name


def table1_maze(
    problem: MazeProblem, *, entries: Sequence[Entry] | None = None, log: Log = _quiet
) -> TableRun:
    """Table 1 on the maze's chosen problem, with A* checked against the .scen's length.

    The table uses corner cutting (the paper's digital map); the check runs A*
    without it (Moving AI's rule), whose length must equal the file's optimum.
    """
    m, sc = problem.occupancy, problem.scenario
    log(f"Table 1 on {MAZE_NAME}, scenario {problem.index} (bucket {sc.bucket})")
    ref = plan(m, sc.start, sc.goal, planner="astar", corner_cutting=False)
    same = abs(ref.P - sc.optimal) <= SCEN_LENGTH_TOL * max(1.0, sc.optimal)
    verdict = "equal" if same else "DIFFERENT"
    note = prose("maze_check", p=ref.P, optimal=sc.optimal, verdict=verdict)
    log(f"  {note}")
    return run_table(
        "table1_maze",
        prose("title_table1_maze", name=MAZE_NAME, alpha=PAPER_ALPHA[1]),
        ArrayWorld(m),
        sc.start,
        sc.goal,
        entries,
        paper_table=1,
        problem=prose(
            "problem_table1_maze",
            name=MAZE_NAME,
            index=problem.index,
            count=problem.count,
            bucket=sc.bucket,
            start=sc.start,
            goal=sc.goal,
            **_counts(m),
        ),
        info={
            # The shipped copy: repository-relative; another folder: the file's name only
            # (the table never records a path of the machine that wrote it).
            "source": _portable(problem.path),
            "scenario": problem.index,
            "bucket": sc.bucket,
            "optimal_no_corner_cutting": sc.optimal,
            "sensing": "lazy",
            **map_facts(m),
        },
        notes=[note],
        log=log,
    )


def table2_scene(
    target: Target, *, entries: Sequence[Entry] | None = None, log: Log = _quiet
) -> TableRun:
    """Table 2 on a scene target, planned lazily (call before classifying its grid)."""
    assert isinstance(target, SceneTarget)
    name = target.name
    log(f"Table 2 on {name}: start {target.start} goal {target.goal}, lazy")
    return run_table(
        f"table2_{name}",
        prose("title_table2", name=name),
        target.world,
        target.start,
        target.goal,
        entries,
        paper_table=2,
        problem=prose(
            "problem_table2",
            source=_repo_relative(target.source),
            joints=", ".join(target.scene.joint_names),
            resolution=target.resolution,
            cells=math.prod(target.world.shape),
            start=target.start,
            goal=target.goal,
        ),
        info={"source": str(_repo_relative(target.source)), "sensing": "lazy", "scene": name},
        log=log,
    )


def reproduce(
    out_dir: str | os.PathLike[str],
    *,
    maze: bool = True,
    pictures: bool = True,
    scenes: Sequence[str] = ("scene", "scene_mesh"),
    alphas: Sequence[float] = ALPHAS,
    cache_dir: str | os.PathLike[str] | None = None,
    log: Log | None = None,
) -> Reproduction:
    """Run Tables 1 and 2, the alpha sweep and the pictures; write them to out_dir.

    Args:
      out_dir: The folder written (``scripts/reproduce_tables.py``: ``renders/tables``).
      maze: Also Table 1 on the Moving AI maze (skipped with a message when absent).
      pictures: Map pictures (Fig. 2-6) and C-space views (Fig. 10).
      scenes: The shipped scenes of Table 2 (the first is also swept).
      cache_dir: Where classified grids are cached (default ``$HDPLAN_CACHE``).
      log: Called with each progress line.
    """
    say: Log = log if log is not None else _quiet
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    times: dict[str, float] = {}
    cache_hits: dict[str, bool] = {}
    files: list[Path] = []
    tables: list[TableRun] = []
    skipped: list[str] = []

    def timed(name: str, t0: float) -> None:
        times[name] = time.perf_counter() - t0

    t0 = time.perf_counter()
    occ = load_paper_map()
    run = table1_paper(occ, log=say)
    tables.append(run)
    if pictures:
        files += map_pictures(run, occ, d)
    timed("table1_paper", t0)

    problem = load_maze() if maze else None
    if maze and problem is None:
        msg = prose("maze_skipped", name=MAZE_NAME, folder=benchmarks_dir())
        say(msg)
        skipped.append(msg)
    if problem is not None:
        t0 = time.perf_counter()
        run = table1_maze(problem, log=say)
        tables.append(run)
        if pictures:
            files += map_pictures(run, problem.occupancy, d)
        timed("table1_maze", t0)

    # Table 2: plan every scene lazily first, then classify for the pictures.
    targets: list[tuple[TableRun, Target]] = []
    for name in scenes:
        t0 = time.perf_counter()
        target = load_target(name, resolution=7, cache_dir=cache_dir)
        targets.append((table2_scene(target, log=say), target))
        timed(f"table2_{name}", t0)

    t0 = time.perf_counter()
    scene_occ: dict[str, BoolGrid] = {}
    for run, target in targets:
        name = target.name
        say(f"classifying {name} at 128^3 (cached after the first run)")
        t1 = time.perf_counter()
        grid = target.full_occupancy()
        world = target.world
        times[f"classify_{name}"] = time.perf_counter() - t1
        cache_hits[name] = bool(getattr(world, "cache_hit", False))
        scene_occ[name] = grid
        run = with_free_cells(run, grid)
        tables.append(run)
        if pictures:
            files += cspace_pictures(run, target, d)
    timed("cspace_stage", t0)

    for run in tables:
        files += write_table(run, d)

    # The alpha sweep: the Table-1 map and the first scene (eager grid).
    t0 = time.perf_counter()
    sweeps: dict[str, list[SweepPoint]] = {}
    say("alpha sweep on the Table-1 map")
    sweeps["2-D paper512"] = alpha_sweep(occ, PAPER_MAP_START, PAPER_MAP_GOAL, alphas, log=say)
    marks = {"2-D paper512": PAPER_ALPHA[1]}
    shortest: dict[str, float] = {}
    astar = tables[0].result("A*")
    if astar is not None and astar.success:
        shortest["2-D paper512"] = astar.P
    if targets:
        _, target = targets[0]
        key = f"3-D {target.name}"
        say(f"alpha sweep on {target.name} (128^3, classified grid)")
        sweeps[key] = alpha_sweep(
            scene_occ[target.name], target.start, target.goal, alphas, log=say
        )
        marks[key] = PAPER_ALPHA[2]
        astar = targets[0][0].result("A*")
        if astar is not None and astar.success:
            shortest[key] = astar.P
    files.append(plot_alpha_sweep(sweeps, d / "alpha_sweep.png", marks=marks, shortest=shortest))
    doc = {k: [dataclasses.asdict(p) for p in v] for k, v in sweeps.items()}
    files.append(
        write_text(d / "alpha_sweep.md", f"# HD-I {ALPHA} sweep\n\n" + sweep_markdown(sweeps))
    )
    files.append(write_text(d / "alpha_sweep.json", json.dumps(doc, indent=1) + "\n"))
    timed("alpha_sweep", t0)

    times["total"] = time.perf_counter() - t_all
    run_doc = {
        "format": "hdplan-reproduce/1",
        "mujoco": mujoco_version(),
        "tables": [t.key for t in tables],
        "times_s": times,
        "cache_hits": cache_hits,
        "skipped": skipped,
        "cpus": os.cpu_count(),
    }
    files.append(write_text(d / "run.json", json.dumps(run_doc, indent=1) + "\n"))
    files.append(write_results(d))
    return Reproduction(tuple(tables), sweeps, tuple(files), times, tuple(skipped))
