"""The paper's Tables 1 and 2 as statistics: the relations over many problems, by sweep.

One problem per table decides a relation by the luck of that problem. Here each
table is a sweep (:mod:`hdplan.sweeps`) over many problems, and each relation is
reported as the share of problems where it held, with the median ratio and its
quartiles (:mod:`hdplan.sweeps.summary`):

- Table 1 (2-D, BF, A*, Class1 CW and CCW, HD-I at alpha = 0.03, corner cutting as
  the paper's digital map):
  ``paper-random``: seeded 512 x 512 maps of random obstacles only
  (:func:`draw_paper_map` with ``designed=False``: 12-13 % Obs like the paper's),
  start and goal at opposite corners (:data:`PAPER_MAP_START`, :data:`PAPER_MAP_GOAL`);
  ``paper``: seeded random start/goal pairs on ``models/maps/paper512.png``, each
  with at least one obstacle on the straight segment; ``maze`` and ``arena``: seeded
  samples of the Moving AI scenario files beside the maps.
- Table 2 (3-D C-space of the arm at 128^3, BF, A*, HD-I at alpha = 0.5, planned
  lazily): seeded random collision-free pairs with at least one hit on each
  shipped scene.

:data:`REDUCED` and :data:`FULL` are the sizes; :func:`run_statistics` runs both
tables on one Dask client and writes their rows and summaries.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdplan.files import default_cache_dir
from hdplan.reproduce._common import Log, _quiet, _repo_relative, prose
from hdplan.reproduce.paper_map import (
    PAPER_MAP_GOAL,
    PAPER_MAP_START,
    draw_paper_map,
    paper_map_path,
    save_map_png,
)
from hdplan.sweeps import (
    ProblemSource,
    SweepProblem,
    Task,
    build_tasks,
    option_grid,
    read_rows,
    run_tasks,
)
from hdplan.sweeps.cluster import dask_client
from hdplan.sweeps.compare import markdown_head, markdown_row
from hdplan.sweeps.relations import RELATIONS
from hdplan.sweeps.summary import summarize, write_summary
from hdplan.targets import benchmarks_dir, shipped_scenes

if TYPE_CHECKING:
    from distributed import Client


@dataclasses.dataclass(frozen=True)
class Scale:
    """How many problems each part of the two tables gets.

    Attributes:
      maps: Seeded random 512 x 512 maps (Table 1, corner to corner).
      pairs: Random pairs on paper512.png (Table 1).
      maze, arena: Scenario samples of the Moving AI maps (Table 1).
      scene_pairs: Random pairs per shipped scene (Table 2).
      seed: Seed of the pairs and samples; map k has seed ``seed + k``.
    """

    name: str
    maps: int
    pairs: int
    maze: int
    arena: int
    scene_pairs: int
    seed: int = 1


#: What the issue asks: >= 100 maps, >= 100 pairs, >= 50 pairs per scene.
FULL = Scale("full", maps=100, pairs=100, maze=100, arena=160, scene_pairs=50)
#: A run that fits a shared machine in minutes (the README says which it shows).
REDUCED = Scale("reduced", maps=12, pairs=24, maze=12, arena=40, scene_pairs=8)

SCALES = {s.name: s for s in (REDUCED, FULL)}

TABLE1_PLANNERS = ("bf", "astar", "class1", "hdi")
TABLE2_PLANNERS = ("bf", "astar", "hdi")
#: Least start-goal distance of random pairs [cells]: Table 1 (512) and Table 2 (128).
MIN_DISTANCE = {1: 128.0, 2: 32.0}


def random_map_path(folder: Path, seed: int) -> Path:
    return folder / f"paper-random-{seed:04d}.png"


def _draw(folder: str, seed: int) -> str:
    """Draw and save one random map (runs on a worker)."""
    out = random_map_path(Path(folder), seed)
    if not out.exists():
        save_map_png(draw_paper_map(seed, designed=False), out)
    return str(out)


def random_maps(folder: Path, seeds: Sequence[int], client: Client | None) -> list[Path]:
    """The seeded random maps as PNG files in ``folder`` (drawn once, on the cluster)."""
    folder.mkdir(parents=True, exist_ok=True)
    missing = [s for s in seeds if not random_map_path(folder, s).exists()]
    if missing and client is not None:
        client.gather(client.map(_draw, [str(folder)] * len(missing), missing, pure=False))
    else:
        for s in missing:
            _draw(str(folder), s)
    return [random_map_path(folder, s) for s in seeds]


def table1_tasks(scale: Scale, maps_dir: Path, client: Client | None) -> list[Task]:
    """Table 1's sweep: random maps corner to corner, paper512 pairs, Moving AI samples."""
    grid = option_grid(list(TABLE1_PLANNERS), {})
    tasks = _maps_and_pairs(scale, maps_dir, client, grid)
    bench = benchmarks_dir()
    for name, n in (("maze512-1-1.map", scale.maze), ("arena.map", scale.arena)):
        if n and (bench / name).is_file():
            tasks += build_tasks(
                [bench / name], ProblemSource(scenarios=str(n), seed=scale.seed), grid
            )
    return tasks


def _maps_and_pairs(
    scale: Scale, maps_dir: Path, client: Client | None, grid: Sequence[tuple[str, dict[str, Any]]]
) -> list[Task]:
    """The grid on Table 1's seeded random maps (corner to corner) and paper512 pairs."""
    corners = SweepProblem("corners", PAPER_MAP_START, PAPER_MAP_GOAL, {"rule": "corners"})
    seeds = [scale.seed + k for k in range(scale.maps)]
    tasks = build_tasks(
        random_maps(maps_dir, seeds, client), ProblemSource(problems=(corners,)), grid
    )
    return tasks + build_tasks(
        [paper_map_path()],
        ProblemSource(pairs=scale.pairs, seed=scale.seed, min_distance=MIN_DISTANCE[1], min_hits=1),
        grid,
    )


#: HD-I's alpha in the sweep behind "why S(BF) >> S(HD-I) fails" (part 3): the
#: paper's 2-D value first, then weights on the moving cost up to near 1.
WHY_ALPHAS = (0.03, 0.1, 0.3, 0.9)


def why_tasks(scale: Scale, maps_dir: Path, client: Client | None) -> list[Task]:
    """Part 3: HD-I alone at each of :data:`WHY_ALPHAS` on Table 1's random maps and
    paper512 pairs, so its S can be split by alpha (rows carry the walks back)."""
    return _maps_and_pairs(
        scale, maps_dir, client, option_grid(["hdi"], {"alpha": list(WHY_ALPHAS)})
    )


def table2_tasks(scale: Scale) -> list[Task]:
    """Table 2's sweep: random pairs with at least one hit on each shipped scene, 128^3."""
    return build_tasks(
        shipped_scenes(),
        ProblemSource(
            pairs=scale.scene_pairs,
            seed=scale.seed,
            min_distance=MIN_DISTANCE[2],
            min_hits=1,
        ),
        option_grid(list(TABLE2_PLANNERS), {}),
        resolution=7,
    )


def run_statistics(
    out_dir: str | os.PathLike[str],
    scale: Scale = REDUCED,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    tables: Sequence[int] = (1, 2, 3),
    progress: bool | None = None,
    log: Log = _quiet,
) -> dict[str, Any]:
    """Run the tables' sweeps; write ``<part>-<scale>.jsonl`` and summaries in ``out_dir``.

    ``tables``: 1 and 2 are the paper's tables, 3 the alpha sweep of HD-I that
    says where its S goes (:func:`why_tasks`); the files are :data:`PART_FILES`.

    A rerun resumes: rows already in the files are not run again.

    Returns:
      Table number -> {"rows": path, "summary": the Summary, "report": SweepReport}.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    done: dict[str, Any] = {}
    with dask_client(scheduler=scheduler, workers=workers) as client:
        for k in tables:
            maps_dir = default_cache_dir() / "paper-maps"
            if k == 1:
                tasks = table1_tasks(scale, maps_dir, client)
            elif k == 2:
                tasks = table2_tasks(scale)
            else:
                tasks = why_tasks(scale, maps_dir, client)
            rows = out / f"{PART_FILES[k]}-{scale.name}.jsonl"
            log(f"Table {k} ({scale.name}): {len(tasks)} runs into {rows}")
            report = run_tasks(tasks, rows, client=client, progress=progress)
            summary = summarize(read_rows(rows).rows)
            write_summary(rows, summary)
            log(f"  {report.ran} run now, {report.skipped} already there, "
                f"{report.wall_time:.0f} s")  # fmt: skip
            done[str(k)] = {"rows": rows, "summary": summary, "report": report}
    return done


#: The parts of :func:`run_statistics`: the two tables and the alpha sweep.
PART_FILES = {1: "table1", 2: "table2", 3: "why"}


def statistics_markdown(done: dict[str, Any], scale: Scale) -> str:
    """The tables' summaries as one Markdown document (the README's statistics section)."""
    parts = [
        prose("statistics_size", **dataclasses.asdict(scale)),
        "",
        prose("statistics_cells"),
        "",
        relations_table([d["summary"] for k, d in done.items() if k != "3"]),
    ]
    for k, d in done.items():
        rep = d["report"]
        parts += [
            "#### " + _what(int(k)),
            "",
            prose("statistics_runs", rows=_rel(d["rows"]), total=rep.total),
            "",
            d["summary"].markdown(),
            f"![{'where S goes' if k == '3' else 'ratios'}]"
            f"(./{_rel(d['rows']).with_suffix('')}.summary.png)",
            "",
        ]
    return "\n".join(parts)


def _what(part: int) -> str:
    """The heading of a part of :func:`run_statistics` (:data:`PART_FILES`)."""
    if part == 3:
        return prose("statistics_why", alphas=", ".join(f"{a:g}" for a in WHY_ALPHAS))
    return prose("statistics_table1") if part == 1 else prose("statistics_table2")


def _rel(p: Path) -> Path:
    return _repo_relative(p)


def relations_table(summaries: Sequence[Any]) -> str:
    """One Markdown table: a row per relation, a column per family (held %, median
    ratio [IQR]), and the paper's ratio for each table."""
    cols: list[tuple[str, Any]] = []
    for s in summaries:
        for fam in dict.fromkeys(r.family for r in s.relations):
            cols.append((fam, s))
    head = ["relation", *[f"{fam}" for fam, _ in cols], "paper (T1; T2)"]
    lines = markdown_head(head, left=1)
    for spec in RELATIONS:
        cells = [spec.text]
        papers: dict[str, str] = {}
        for fam, s in cols:
            got = [r for r in s.relations if r.family == fam and r.relation == spec.text]
            if not got or not got[0].problems:
                cells.append("\u2013")
                continue
            r = got[0]
            q = r.quartiles
            cells.append(
                f"{100 * r.hold_rate:.0f} % of {r.problems}: "
                f"{q.median:.3g} [{q.q1:.3g}\u2013{q.q3:.3g}]"
            )
            if r.paper_ratio is not None:
                papers.setdefault(str(id(s)), f"{r.paper_ratio:.2f}")
        cells.append("; ".join(papers.values()) or "\u2013")
        lines.append(markdown_row(cells))
    return "\n".join(lines) + "\n"
