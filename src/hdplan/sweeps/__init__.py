"""Sweeps: every combination of targets, problems, planners and options, on Dask.

Not to be confused with :mod:`hdplan.reproduce.sweep`, HD-I's alpha swept on one
problem. A sweep here is a benchmark set: Moving AI scenario files, seeded random
start/goal pairs or keyframes on many maps and scenes, each planned by every chosen
planner with every combination of its options.

The pieces, in the order a sweep uses them:

- :func:`expand_targets`: files, shipped scene names and globs to files;
- :func:`scenario_problems`, :func:`random_pairs`, :func:`keyframe_problems`: the
  start/goal problems of one target (each a :class:`SweepProblem`);
- :func:`option_grid`: a planner's option combinations from a grid such as
  ``{"alpha": [0.03, 0.1]}`` (an option goes to the planners whose registry entry
  has it, so planners added to :data:`hdplan.PLANNERS` later take part unchanged);
- :func:`build_tasks`: all of it as :class:`Task` s, each with a key (sha256 of the
  target's content, the problem, the planner and its options);
- :func:`run_tasks`: the tasks on a Dask cluster (or in this process), each result
  appended to a JSON Lines file and flushed as it arrives; tasks whose key is
  already in the file are skipped, so a rerun of an interrupted sweep runs only
  what is missing;
- :func:`read_rows`: the results file back, with a clear error for a damaged one.

A task runs on a worker in :func:`run_task`: each worker process loads a map or
scene once (a cache keyed by the target's content hash) and builds a fresh world
for each run; eager scene grids go through the disk cache of
:class:`hdplan.MujocoWorld`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import glob
import hashlib
import importlib.metadata
import itertools
import json
import logging
import math
import os
import re
import stat
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan import maps
from hdplan.api import plan
from hdplan.errors import HdplanError, InvalidOption, InvalidProblem, UnknownName
from hdplan.files import check_output_file, regular_file_or_none
from hdplan.grid import Cell, distance, segment_step
from hdplan.mujoco import units
from hdplan.numtext import parse_int
from hdplan.planners import PLANNERS, peers
from hdplan.planners.backtrack import backtracking
from hdplan.planners.base import option_names
from hdplan.planners.peers import PEER_NAMES, peer
from hdplan.sweeps.cluster import dask_client
from hdplan.sweeps.summary import summarize, summary_paths, write_summary
from hdplan.targets import _scenario_file, resolve, scene_name
from hdplan.world import ArrayWorld, World

if TYPE_CHECKING:
    from distributed import Client

    from hdplan.mujoco.scene import Scene

logger = logging.getLogger(__name__)

#: Bump when a row's meaning changes: rows of another format are not reused.
ROW_FORMAT = 1

#: Fields of a row that differ between two runs of the same task.
RUN_FIELDS = ("time", "worker", "versions")

#: The paper's row labels of the registry's planners (others are labelled by name).
PAPER_LABELS = {"bf": "BF", "astar": "A*", "hdi": "HD-I"}


class SweepFileError(HdplanError):
    """A results file that is not a sweep's JSON Lines rows (or is damaged mid-file)."""


# ---------------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------------


def expand_targets(specs: Sequence[str]) -> list[Path]:
    """Map and scene files from paths, shipped scene names and globs, in order, once each.

    Raises:
      InvalidProblem: No target given, or a glob that matches nothing.
      SceneError: A name that is neither a file nor a shipped scene.
    """
    if not specs:
        raise InvalidProblem("no target given: name maps, scenes or globs (e.g. maps/*.png)")
    out: list[Path] = []
    for spec in specs:
        if glob.has_magic(spec) and not Path(spec).exists():
            found = sorted(Path(p) for p in glob.glob(os.path.expanduser(spec), recursive=True))
            files = [p for p in found if p.is_file()]
            if not files:
                raise InvalidProblem(f"the glob {spec!r} matches no file")
            out += files
        else:
            out.append(resolve(spec))
    seen: set[Path] = set()
    unique = []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            unique.append(r)
    return unique


def family_of(path: Path) -> str:
    """A target's family: its file stem less trailing digits and separators.

    ``random-0042.png`` and ``random-0043.png`` are family ``random``; a stem that is
    only digits keeps its folder's name. A scene's family is its short name
    (:func:`hdplan.targets.scene_name`: ``models/arm6/scene.xml`` is ``arm6``, not
    the default scene's ``scene``).
    """
    if path.suffix.lower() == ".xml":
        return scene_name(path)
    stem = re.sub(r"([-_.]*\d+)+$", "", path.stem)
    return stem or path.parent.name or path.stem


def file_hash(path: Path) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclasses.dataclass(frozen=True)
class SceneSettings:
    """What rebuilds a scene on a worker: its planning joints, hold keyframe, margin."""

    joints: tuple[str, ...] | None = None
    hold: str | None = None
    margin: float = 0.0


# ---------------------------------------------------------------------------------
# Problems
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepProblem:
    """One start/goal problem of a target.

    Attributes:
      id: Names it within its target: ``scen:17``, ``pair:s3:12``, ``key:start:goal``.
      start, goal: Cells.
      info: What made it (the scenario's bucket and optimal length, the seed...).
    """

    id: str
    start: Cell
    goal: Cell
    info: Mapping[str, Any] = dataclasses.field(default_factory=dict)


def scenario_file(map_path: Path) -> Path:
    """The Moving AI scenario file beside a map (``<map>.scen`` or ``<map>.3dscen``)."""
    return _scenario_file(map_path)


def parse_scenarios(spec: str) -> tuple[str, Any]:
    """``all``, ``A:B`` (buckets A to B, both included) or ``N`` (a seeded sample of N).

    Returns:
      ("all", None), ("buckets", (A, B)) or ("sample", N).
    """
    s = spec.strip()
    if s == "all":
        return ("all", None)
    try:
        if ":" in s:
            a, b = (parse_int(v) for v in s.split(":"))
            if a < 0 or b < a:
                raise ValueError
            return ("buckets", (a, b))
        n = parse_int(s)
        if n < 1:
            raise ValueError
        return ("sample", n)
    except ValueError:
        raise InvalidOption(
            f"--scenarios {spec!r}: give 'all', a bucket range 'A:B' (0 <= A <= B), "
            "or a sample size N >= 1"
        ) from None


def scenario_problems(map_path: Path, spec: str, *, seed: int = 0) -> list[SweepProblem]:
    """The problems of the scenario file beside a map: all, a bucket range, or a sample.

    Args:
      map_path: The map; its ``.scen``/``.3dscen`` lies beside it.
      spec: See :func:`parse_scenarios`. A sample is drawn without replacement with
        ``numpy.random.default_rng(seed)`` and kept in file order.
    """
    how, arg = parse_scenarios(spec)
    scen = scenario_file(map_path)
    problems = maps.load_scenarios(scen)
    index = list(range(len(problems)))
    if how == "buckets":
        a, b = arg
        index = [i for i in index if a <= problems[i].bucket <= b]
        if not index:
            buckets = sorted({p.bucket for p in problems})
            raise InvalidOption(
                f"--scenarios {spec}: {scen.name} has no problem in buckets {a} to {b} "
                f"(its buckets: {buckets[0]} to {buckets[-1]})"
            )
    elif how == "sample":
        rng = np.random.default_rng(seed)
        k = min(int(arg), len(index))
        index = sorted(int(i) for i in rng.choice(len(index), size=k, replace=False))
    return [
        SweepProblem(
            f"scen:{i}",
            problems[i].start,
            problems[i].goal,
            {"scenario": i, "bucket": problems[i].bucket, "optimal": problems[i].optimal},
        )
        for i in index
    ]


def segment_hits(
    is_obs: Callable[[npt.NDArray[np.intp]], npt.NDArray[np.bool_]], start: Cell, goal: Cell
) -> int:
    """How often the digital segment from start to goal enters Obs.

    The segment is the one HD-I and Class1 move along toward the goal
    (:func:`hdplan.grid.segment_step`); a problem with at least one entry makes a
    sensor-based planner hit an obstacle at least once.
    """
    cells = [start]
    c = start
    while c != goal:
        c = segment_step(c, goal)
        cells.append(c)
    obs = is_obs(np.asarray(cells, dtype=np.intp))
    return int(np.count_nonzero(obs[1:] & ~obs[:-1]))


# random_pairs draws and checks this many candidate pairs at a time (one batched
# collision check each); the seed fixes the order, so results do not depend on it.
PAIR_BATCH = 256


def random_pairs(
    shape: tuple[int, ...],
    is_obs: Callable[[npt.NDArray[np.intp]], npt.NDArray[np.bool_]],
    n: int,
    *,
    seed: int,
    min_distance: float = 0.0,
    min_hits: int = 0,
    component: npt.NDArray[np.int32] | None = None,
    max_tries: int = 200_000,
) -> list[SweepProblem]:
    """Seeded random collision-free start/goal pairs.

    Candidates are drawn uniformly over the grid from ``numpy.random.default_rng(seed)``
    (so a seed gives the same pairs on the same target); a pair is kept when both
    cells are Free, their distance is at least ``min_distance`` [cells], the
    straight segment between them enters Obs at least ``min_hits`` times
    (:func:`segment_hits`), and, where ``component`` labels the Free cells, both lie
    in the same connected region.

    Raises:
      InvalidProblem: Fewer than n pairs found in ``max_tries`` candidates.
    """
    if n < 1:
        raise InvalidOption(f"--pairs must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    hi = np.asarray(shape, dtype=np.int64)
    out: list[SweepProblem] = []
    tries = 0
    while len(out) < n and tries < max_tries:
        batch = PAIR_BATCH
        tries += batch
        cand = rng.integers(0, hi, size=(batch, 2, len(shape)))
        obs = is_obs(cand.reshape(-1, len(shape)).astype(np.intp)).reshape(batch, 2)
        for (s_arr, g_arr), (so, go) in zip(cand, obs, strict=True):
            if so or go or len(out) >= n:
                continue
            s = tuple(int(v) for v in s_arr)
            g = tuple(int(v) for v in g_arr)
            if s == g or distance(s, g) < min_distance:
                continue
            if component is not None and component[s] != component[g]:
                continue
            hits = segment_hits(is_obs, s, g) if min_hits > 0 else 0
            if hits < min_hits:
                continue
            out.append(SweepProblem(f"pair:s{seed}:{len(out)}", s, g, {"seed": seed}))
    if len(out) < n:
        raise InvalidProblem(
            f"found only {len(out)} of {n} random pairs in {tries} candidates "
            f"(min distance {min_distance:g}, min hits {min_hits}); lower them"
        )
    return out


def keyframe_problems(scene: Scene, resolution: int, pairs: Sequence[str]) -> list[SweepProblem]:
    """Problems from keyframe pairs ``"start:goal"`` of a scene."""
    out = []
    for spec in pairs:
        a, sep, b = spec.partition(":")
        if not sep or not a or not b:
            raise InvalidOption(f"--keyframes {spec!r}: give START:GOAL keyframe names")
        grid = scene.grid(resolution)
        q_start = units.parse_config(scene, a, what="start")
        q_goal = units.parse_config(scene, b, what="goal")
        s = scene.free_cell(q_start, grid, what="start")
        g = scene.free_cell(q_goal, grid, what="goal")
        scene.check_one_cell(q_start, q_goal, grid)  # raises if their motion collides
        out.append(SweepProblem(f"key:{a}:{b}", s, g, {"keyframes": [a, b]}))
    return out


# ---------------------------------------------------------------------------------
# Planners and options
# ---------------------------------------------------------------------------------


def option_grid(
    planners: Sequence[str], grid: Mapping[str, Sequence[Any]]
) -> list[tuple[str, dict[str, Any]]]:
    """(planner, options) for every planner and every combination of its options.

    An option of the grid goes to each planner whose registry entry
    (:data:`hdplan.PLANNERS`) has it among its options; an option's ``compare``
    values (Class1 in both tracing directions, as the paper's tables) fill in what
    the grid does not give.

    Raises:
      UnknownName: A planner not in the registry.
      InvalidOption: An empty planner list, or an option no chosen planner takes.
    """
    known = _option_names()
    if not planners:
        raise InvalidOption(f"no planner named; choose from {', '.join(known)}")
    for p in planners:
        if p not in known:
            raise UnknownName("planner", p, known)
    for k, values in grid.items():
        if not any(k in known[p] for p in planners):
            takers = [n for n, opts in known.items() if k in opts]
            raise InvalidOption(
                f"--{k} is an option of {', '.join(takers) or 'no planner'}, "
                f"not of {', '.join(planners)}"
            )
        if not values:
            raise InvalidOption(f"--{k}: give at least one value")
        for p in dict.fromkeys(planners):
            if k in known[p]:
                for v in values:
                    _check_option_value(p, k, v)
    full = {**_default_grid(), **grid}
    out: list[tuple[str, dict[str, Any]]] = []
    for p in dict.fromkeys(planners):
        keys = [k for k in full if k in known[p]]
        for combo in itertools.product(*(full[k] for k in keys)):
            out.append((p, dict(zip(keys, combo, strict=True))))
    return out


def _check_option_value(planner: str, name: str, value: Any) -> None:
    """Raise for an option value the planner's options class refuses (before any run)."""
    cls = PLANNERS[planner].options if planner in PLANNERS else peers.PEERS[planner].options
    flag = "--peer-seeds" if is_peer(planner) and name == "seed" else f"--{name.replace('_', '-')}"
    try:
        cls(**{name: value})
    except InvalidOption as e:
        raise InvalidOption(f"{flag}{str(e).removeprefix(name)}") from None


def _option_names() -> dict[str, tuple[str, ...]]:
    """Every planner a sweep runs, with the options it takes: the registry's planners
    (:data:`hdplan.PLANNERS`) and OMPL's (:data:`hdplan.planners.peers.PEER_NAMES`, scenes only;
    their option ``seed``, OMPL's random seed)."""
    names = {n: spec.option_names for n, spec in PLANNERS.items()}
    names.update({n: option_names(p.options) for n, p in peers.PEERS.items()})
    return names


def _default_grid() -> dict[str, tuple[Any, ...]]:
    """The values of an option a sweep runs when the grid does not give it (its
    ``compare`` values in its planner's options class: Class1's two directions)."""
    from hdplan.planners import PLANNERS
    from hdplan.planners.base import compared_fields

    return {f.name: f.metadata["compare"] for spec in PLANNERS.values()
            for f in compared_fields(spec.options)}  # fmt: skip


def is_peer(planner: str) -> bool:
    """Whether a sweep's planner is one of OMPL's (:mod:`hdplan.planners.peers`)."""
    return planner in PEER_NAMES


def label_of(planner: str, options: Mapping[str, Any]) -> str:
    """The paper's row label ("BF", "A*", "Class1 CW", "HD-I"), or the planner's name."""
    if is_peer(planner):
        return peer(planner).label
    from hdplan.planners import PLANNERS
    from hdplan.planners.base import compared_fields

    if planner in PLANNERS and compared_fields(PLANNERS[planner].options):
        return PLANNERS[planner].label_for(options)  # "Class1 CW", as the tables
    return PAPER_LABELS.get(planner, planner)


# ---------------------------------------------------------------------------------
# Tasks
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Task:
    """One planning run of a sweep.

    Attributes:
      target: The map or scene file (absolute).
      kind: "map" or "scene".
      target_hash: sha256 of the target's content (maps: the file; scenes: the key
        of their classified grid, which covers the model, joints, ranges, hold pose,
        margin and resolution).
      family: The target's family (:func:`family_of`).
      problem: The start/goal problem.
      planner, options: The registry's planner and its options.
      corner_cutting: The movement rule.
      resolution: l (scenes), else None.
      scene: How to rebuild the scene (scenes), else None.
      eager: Classify the grid first (model-based planners; scenes: from the cache).
      max_expansions, time_limit: Limits of the run.
      cache_dir: Cache of classified grids (None: the default).
    """

    target: str
    kind: str
    target_hash: str
    family: str
    problem: SweepProblem
    planner: str
    options: Mapping[str, Any]
    corner_cutting: bool = True
    resolution: int | None = None
    scene: SceneSettings | None = None
    eager: bool = False
    max_expansions: int | None = None
    time_limit: float | None = None
    cache_dir: str | None = None

    @property
    def name(self) -> str:
        p = Path(self.target)
        return scene_name(p) if self.kind == "scene" else p.stem

    def identity(self) -> dict[str, Any]:
        """What decides the run's outcome (the key hashes it)."""
        return {
            "format": ROW_FORMAT,
            "target_hash": self.target_hash,
            "problem": self.problem.id,
            "start": list(self.problem.start),
            "goal": list(self.problem.goal),
            "planner": self.planner,
            "options": dict(sorted(self.options.items())),
            "corner_cutting": self.corner_cutting,
            "resolution": self.resolution,
            "eager": self.eager,
            "max_expansions": self.max_expansions,
            "time_limit": self.time_limit,
        }

    @property
    def key(self) -> str:
        """sha256 (hex, 32 digits) of :meth:`identity`: the row's key in the results file."""
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:32]


@dataclasses.dataclass(frozen=True)
class ProblemSource:
    """Which problems each target gets (the CLI's problem options).

    Attributes:
      scenarios: Moving AI scenario selection (:func:`parse_scenarios`), maps only.
      pairs: Number of seeded random pairs per target (0: none).
      seed: Seed of the pairs and of a scenario sample.
      min_distance: Pairs: least start-goal distance [cells].
      min_hits: Pairs: least Obs entries of the straight segment.
      keyframes: Scenes: keyframe pairs "start:goal"; default ("start:goal",) for a
        scene when nothing else is given.
      problems: Explicit problems for every target (the API; scripts).
    """

    scenarios: str | None = None
    pairs: int = 0
    seed: int = 0
    min_distance: float = 0.0
    min_hits: int = 0
    keyframes: tuple[str, ...] = ()
    problems: tuple[SweepProblem, ...] = ()

    def __post_init__(self) -> None:
        for name, value in (("pairs", self.pairs), ("seed", self.seed),
                            ("min_hits", self.min_hits)):  # fmt: skip
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
                raise InvalidOption(
                    f"--{name.replace('_', '-')} must be an integer >= 0, got {value!r}"
                )
        d = self.min_distance
        if (
            isinstance(d, bool)
            or not isinstance(d, int | float)
            or not (math.isfinite(d) and d >= 0)
        ):
            raise InvalidOption(f"--min-distance must be a number of cells >= 0, got {d!r}")
        if self.scenarios is not None:
            parse_scenarios(self.scenarios)


def build_tasks(
    targets: Sequence[str | os.PathLike[str]],
    source: ProblemSource,
    planners: Sequence[tuple[str, Mapping[str, Any]]],
    *,
    corner_cutting: bool = True,
    resolution: int = 7,
    scene: SceneSettings | None = None,
    eager: bool = False,
    max_expansions: int | None = None,
    time_limit: float | None = None,
    cache_dir: str | os.PathLike[str] | None = None,
    log: Callable[[str], None] | None = None,
) -> list[Task]:
    """Every (target, problem, planner, options) as a :class:`Task`.

    Planners that do not apply to a target's dimension (Class1 in 3-D) are left out
    for that target (and said so through ``log``).
    """
    tasks: list[Task] = []
    for t in targets:
        path = Path(t).resolve()
        if maps.is_map_file(path):
            kind, settings, res = "map", None, None
            occ = maps.load(path)
            shape: tuple[int, ...] = tuple(occ.shape)
            h = file_hash(path)
            problems = _map_problems(path, occ, source, corner_cutting)
        else:
            # Local: hdplan.mujoco.scene imports mujoco, which reads MUJOCO_GL once.
            from hdplan.mujoco.scene import Scene

            kind, settings, res = "scene", scene or SceneSettings(), resolution
            sc = Scene.from_file(
                path,
                joints=list(settings.joints) if settings.joints else None,
                hold=settings.hold,
                margin=settings.margin,
            )
            world = sc.world(res, lazy=True, cache_dir=cache_dir)
            shape = world.shape
            h = world.cache_key()
            problems = _scene_problems(sc, res, source, cache_dir, corner_cutting)
        ndim = len(shape)

        def applies(p: str) -> bool:
            return kind == "scene" if is_peer(p) else PLANNERS[p].applies_to(ndim)  # noqa: B023

        skipped = sorted({p for p, _ in planners if not applies(p)})
        if skipped and log is not None:
            why = "maps have no joint space" if kind == "map" else f"does not plan in {ndim}-D"
            log(f"{path.name}: {', '.join(skipped)} left out ({why})")
        for prob in problems:
            for planner, opts in planners:
                if not applies(planner):
                    continue
                tasks.append(
                    Task(
                        target=str(path),
                        kind=kind,
                        target_hash=h,
                        family=family_of(path),
                        problem=prob,
                        planner=planner,
                        options=dict(opts),
                        corner_cutting=corner_cutting,
                        resolution=res,
                        scene=settings,
                        eager=eager and not is_peer(planner) and not PLANNERS[planner].sensor_based,
                        max_expansions=max_expansions,
                        time_limit=time_limit,
                        cache_dir=None if cache_dir is None else str(cache_dir),
                    )
                )
    return tasks


def _map_problems(
    path: Path, occ: npt.NDArray[np.bool_], source: ProblemSource, corner_cutting: bool
) -> list[SweepProblem]:

    out = list(source.problems)
    if source.scenarios is not None:
        out += scenario_problems(path, source.scenarios, seed=source.seed)
    if source.pairs:
        out += _pairs_on(occ, source, corner_cutting)
    if source.keyframes:
        raise InvalidOption(f"--keyframes applies to MJCF scenes; {path.name} is a map file")
    if not out:
        raise InvalidProblem(
            f"{path.name}: no problems; give --scenarios (the .scen beside the map) or --pairs N"
        )
    return out


def _pairs_on(
    occ: npt.NDArray[np.bool_], source: ProblemSource, corner_cutting: bool
) -> list[SweepProblem]:
    """The source's seeded random pairs on a known grid, in one connected region."""
    return random_pairs(
        tuple(occ.shape),
        _grid_obs(occ),
        source.pairs,
        seed=source.seed,
        min_distance=source.min_distance,
        min_hits=source.min_hits,
        component=_components(occ, corner_cutting),
    )


def _scene_problems(
    scene: Scene,
    resolution: int,
    source: ProblemSource,
    cache_dir: str | os.PathLike[str] | None,
    corner_cutting: bool,
) -> list[SweepProblem]:
    out = list(source.problems)
    if source.scenarios is not None:
        raise InvalidOption(f"--scenarios applies to map files; {scene.name} is a scene")
    if source.pairs:
        # Pairs come from the classified grid (the disk cache; classified once), so
        # that both cells lie in one connected region: a lazy A* between two regions
        # would search all of one before it says "no path". Planning stays lazy.
        occ = scene.world(resolution, lazy=True, cache_dir=cache_dir).occupancy()
        out += _pairs_on(occ, source, corner_cutting)
    keyframes = source.keyframes or (() if out else ("start:goal",))
    out += keyframe_problems(scene, resolution, keyframes)
    return out


def _grid_obs(
    occ: npt.NDArray[np.bool_],
) -> Callable[[npt.NDArray[np.intp]], npt.NDArray[np.bool_]]:
    def is_obs(c: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        return np.asarray(occ[tuple(c.T)], dtype=bool)

    return is_obs


def _components(occ: npt.NDArray[np.bool_], corner_cutting: bool) -> npt.NDArray[np.int32]:
    """Labels of the Free cells' connected regions under the movement rule.

    With corner cutting a move may go to any of the 3^m - 1 neighbours; without, a
    diagonal move needs its whole box Free, so regions join through the 2m faces.
    """
    from scipy import ndimage

    structure = (
        np.ones((3,) * occ.ndim, dtype=bool)
        if corner_cutting
        else ndimage.generate_binary_structure(occ.ndim, 1)
    )
    labels, _ = ndimage.label(~occ, structure=structure)
    return np.asarray(labels, dtype=np.int32)


# ---------------------------------------------------------------------------------
# One run, on a worker
# ---------------------------------------------------------------------------------

# Per worker process: target hash -> the loaded map (bool array) or Scene; eager
# scene worlds by (hash, cache_dir). Kept small: a sweep visits targets in order.
_LOADED: dict[str, Any] = {}
_MAX_LOADED = 8


def _loaded(task: Task) -> Any:
    got = _LOADED.get(task.target_hash)
    if got is None:
        if task.kind == "map":
            got = maps.load(task.target)
        else:
            # Local: hdplan.mujoco.scene imports mujoco, which reads MUJOCO_GL once.
            from hdplan.mujoco.scene import Scene

            s = task.scene or SceneSettings()
            got = Scene.from_file(
                task.target,
                joints=list(s.joints) if s.joints else None,
                hold=s.hold,
                margin=s.margin,
            )
        while len(_LOADED) >= _MAX_LOADED:
            _LOADED.pop(next(iter(_LOADED)))
        _LOADED[task.target_hash] = got
    return got


def versions() -> dict[str, str]:
    """Versions of hdplan and what decides its numbers (a copy; looked up once)."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for dist in ("hdplan", "mujoco", "numpy"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"local-{os.getpid()}"


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its row. A planner error becomes status "error"."""
    t0 = time.perf_counter()
    row = task_row(task)
    try:
        obj = _loaded(task)
        row.update(_run_peer(task, obj) if is_peer(task.planner) else _run_planner(task, obj))
    except Exception as exc:  # a run that fails is a row to redo, not a lost sweep
        row.update(
            status="error", error=f"{type(exc).__name__}: {exc}", time=time.perf_counter() - t0
        )
    row["worker"] = _worker_name()
    row["versions"] = versions()
    return row


def _run_planner(task: Task, loaded: Any) -> dict[str, Any]:
    """One run of a registry planner on a fresh world of the loaded map or scene."""
    world: World
    if task.kind == "map":
        world = ArrayWorld(loaded)
    else:
        assert task.resolution is not None
        world = loaded.world(task.resolution, lazy=not task.eager, cache_dir=task.cache_dir)
    r = plan(
        world,
        task.problem.start,
        task.problem.goal,
        planner=task.planner,
        corner_cutting=task.corner_cutting,
        eager=task.eager,
        max_expansions=task.max_expansions,
        time_limit=task.time_limit,
        check_endpoints=False,
        **task.options,
    )
    row = {
        **r.metrics(),
        "expansions": r.expansions,
        "time": r.wall_time,
        "options": dict(r.options),
    }
    if PLANNERS[task.planner].sensor_based and r.motion:
        circular = tuple(bool(p) for p in getattr(world, "periodic", ()))
        periods = tuple(n if c else 0 for n, c in zip(r.shape, circular, strict=False))
        row.update(backtracking(r.motion, r.goal, periods if any(periods) else ()).row())
    return row


def _run_peer(task: Task, scene: Any) -> dict[str, Any]:
    """One OMPL run between the problem's cell centres, on the scene's own checker.

    N, S and hits do not apply to a planner that does not sense its way (None);
    P is the path's length in the grid's cell metric; ``checks`` counts planning
    and simplifying; ``dense_ok`` is the dense re-check of
    :func:`hdplan.planners.peers.dense_check`.
    """
    assert task.resolution is not None
    q = scene.grid(task.resolution).centres([task.problem.start, task.problem.goal])
    r = peers.plan_peer(
        scene,
        q[0],
        q[1],
        planner=task.planner,
        time_limit=task.time_limit or peers.DEFAULT_TIME_LIMIT,
        seed=int(task.options.get("seed", peers.DEFAULT_SEED)),
        resolution=task.resolution,
    )
    return {
        "status": r.status.value,
        "N": None,
        "S": None,
        "S_lb": None,
        "S_route": None,
        "P": r.P if r.success else None,
        "checks": r.checks + r.checks_simplify,
        "checks_simplify": r.checks_simplify,
        "hits": None,
        "expansions": None,
        "time": r.wall_time,
        "P_rad": r.length_rad,
        "dense_ok": r.collision_free,
        "options": dict(r.options),
    }


def task_row(task: Task) -> dict[str, Any]:
    """The fields of a row that the task decides (before it runs)."""
    return {
        "key": task.key,
        "format": ROW_FORMAT,
        "target": task.target,
        "name": task.name,
        "family": task.family,
        "kind": task.kind,
        "target_hash": task.target_hash,
        "problem": task.problem.id,
        "problem_info": dict(task.problem.info),
        "start": list(task.problem.start),
        "goal": list(task.problem.goal),
        "planner": task.planner,
        "label": label_of(task.planner, task.options),
        "options": dict(task.options),
        "sweep_options": dict(task.options),
        "corner_cutting": task.corner_cutting,
        "resolution": task.resolution,
        "eager": task.eager,
    }


# ---------------------------------------------------------------------------------
# The results file
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RowsRead:
    """A results file read back.

    Attributes:
      rows: The complete rows, in file order.
      good_bytes: Length of the file's intact part (a damaged last line starts there).
      dropped: A damaged last line was found and will be redone ("" if none).
    """

    rows: tuple[dict[str, Any], ...]
    good_bytes: int
    dropped: str = ""


def read_rows(path: str | os.PathLike[str]) -> RowsRead:
    """Read a sweep's JSON Lines results.

    A last line that is incomplete (no newline: the writer was killed mid-line) or
    not JSON is reported in ``dropped``; its run is redone. A damaged line before
    the last is an error: rows after it could not be trusted to be what they say.
    So is a file whose first line is neither a row nor the start of one (it is not
    a sweep's results, and is never truncated).

    Raises:
      SweepFileError: A line before the last is not a row; or the file is not a
        sweep's results at all.
    """
    p = Path(path)
    if not p.exists():
        return RowsRead((), 0)
    kind = regular_file_or_none(p)
    if kind is not None:
        raise SweepFileError(f"{p} is {kind}, not a sweep's results file; give a .jsonl file")
    data = p.read_bytes()
    rows: list[dict[str, Any]] = []
    pos = 0
    lines = data.split(b"\n")
    for i, raw in enumerate(lines):
        last = i == len(lines) - 1
        if last and raw == b"":
            break
        row = _parse_row(raw)
        if row is None or last:  # last and non-empty: no newline after it
            ours = bool(rows) or raw.startswith(b'{"key":')  # a row, or our first row cut
            if ours and (last or all(not rest.strip() for rest in lines[i + 1 :])):
                why = "incomplete" if last else "not a JSON row"
                return RowsRead(tuple(rows), pos, f"line {i + 1} ({why}, {len(raw)} bytes)")
            raise SweepFileError(
                f"{p}: line {i + 1} is not a sweep result row ({_preview(raw)}); this file "
                "is damaged or is not a sweep's results: give another --out, or delete the "
                "damaged line to keep the other rows"
            )
        rows.append(row)
        pos += len(raw) + 1
    return RowsRead(tuple(rows), pos)


def _parse_row(raw: bytes) -> dict[str, Any] | None:
    try:
        row = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return None
    if not isinstance(row, dict) or not isinstance(row.get("key"), str) or "status" not in row:
        return None
    return row


def _preview(raw: bytes) -> str:
    text = raw[:60].decode("utf-8", "replace")
    return repr(text + ("..." if len(raw) > 60 else ""))


def _done_keys(rows: Iterable[Mapping[str, Any]]) -> set[str]:
    """Keys of rows that need no rerun (an "error" row is run again)."""
    return {
        str(r["key"]) for r in rows if r.get("status") != "error" and r.get("format") == ROW_FORMAT
    }


def check_output(out: Path, tasks: Sequence[Task]) -> None:
    """Refuse a results file that is one of the sweep's inputs."""
    inputs = {Path(t.target).resolve() for t in tasks}
    for t in tasks:
        if t.kind == "map":
            with contextlib.suppress(HdplanError):
                inputs.add(scenario_file(Path(t.target)).resolve())
    if out.resolve() in inputs:
        raise InvalidOption(f"--out {out} is one of the sweep's inputs; give a new .jsonl file")
    if maps.is_map_file(out) or out.suffix.lower() in (".xml", ".scen", ".3dscen"):
        raise InvalidOption(
            f"--out {out} looks like a map, scene or scenario file; give a .jsonl file"
        )


# ---------------------------------------------------------------------------------
# Running a sweep
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepReport:
    """What :func:`run_tasks` did.

    Attributes:
      out: The results file.
      total: Tasks of the sweep.
      skipped: Tasks already in the file (not run again).
      ran: Tasks run now (rows appended).
      redone: A damaged last line that was dropped and redone ("" if none).
      wall_time: Seconds from the first submission to the last row [s].
      workers: Workers the cluster had at the start (0: in this process).
    """

    out: Path
    total: int
    skipped: int
    ran: int
    redone: str
    wall_time: float
    workers: int


def run_tasks(
    tasks: Sequence[Task],
    out: str | os.PathLike[str],
    *,
    client: Client | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepReport:
    """Run the tasks not yet in ``out`` and append one JSON line per result.

    Rows are appended and flushed on the client as each result arrives
    (``distributed.as_completed``), so an interrupted sweep loses at most the runs
    in flight; run it again to do only what is missing. A task whose worker dies is
    rescheduled by Dask on another worker; its row is written once.

    Args:
      tasks: From :func:`build_tasks`.
      out: The JSON Lines results file (created, or extended).
      client: An existing ``distributed.Client`` to use (not closed here).
      scheduler: Address of a running Dask scheduler (``tcp://host:8786``).
      workers: Without client or scheduler: worker processes of a ``LocalCluster``
        (default: this machine's usable cores); 0 runs every task in this process,
        without Dask.
      batch: Runs per Dask task (default: sized by :func:`batch_size`).
      progress: Progress bar on stderr (default: when stderr is a terminal).
      on_row: Called with each row after it is written (tests; progress hooks).
    """

    path = Path(out)
    check_output(path, tasks)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _locked(path) as (f, created):
        read = read_rows(path)
        if read.dropped:
            logger.warning("%s: %s dropped; that run is redone", path, read.dropped)
        done = _done_keys(read.rows)
        todo: dict[str, Task] = {}
        for t in tasks:
            if t.key not in done:
                todo.setdefault(t.key, t)
        unique_total = len({t.key for t in tasks})
        skipped = unique_total - len(todo)
        show = sys.stderr.isatty() if progress is None else progress
        if path.stat().st_size != read.good_bytes:
            os.truncate(path, read.good_bytes)  # only our own damaged last line goes
        t0 = time.perf_counter()
        try:
            n_workers = _run_todo(
                list(todo.values()),
                f,
                client=client,
                scheduler=scheduler,
                workers=workers,
                batch=batch,
                on_row=on_row,
                bar_args={"total": unique_total, "initial": skipped, "disable": not show},
            )
        except BaseException:
            # A results file this call made and never wrote a row to (the cluster could
            # not be reached, say) goes: a failed sweep leaves no empty --out behind.
            f.flush()
            if created and os.fstat(f.fileno()).st_size == 0:
                with contextlib.suppress(OSError):
                    path.unlink()
            raise
    return SweepReport(
        path, unique_total, skipped, len(todo), read.dropped, time.perf_counter() - t0, n_workers
    )


#: The most worker processes a local cluster may have, per usable core.
WORKERS_PER_CORE = 4


def check_workers(workers: int | None) -> None:
    """Refuse a local cluster of more worker processes than this machine can run."""
    if workers is None or workers <= 0:
        return
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    most = WORKERS_PER_CORE * max(1, cores or 1)
    if workers > most:
        raise InvalidOption(
            f"--workers {workers} is more worker processes than this machine's {cores} "
            f"usable cores can run (at most {most}, {WORKERS_PER_CORE} a core); give "
            f"--workers {cores} or leave it out (one a core), or --scheduler for a cluster"
        )


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[Any]:
    """The results file open for appending, locked against a second sweep writing it."""
    import fcntl

    check_output_file(path, "--out")
    try:
        fd, created = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), True
    except FileExistsError:
        # Non-blocking, so that a FIFO swapped in after the check never blocks here.
        try:
            fd, created = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK), False
        except OSError as e:  # e.g. a FIFO without a reader (ENXIO)
            raise SweepFileError(
                f"--out {path} cannot be opened as a results file ({e.strerror}); "
                "give a new .jsonl file"
            ) from None
    os.set_blocking(fd, True)
    with os.fdopen(fd, "a", encoding="utf-8") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise SweepFileError(f"--out {path} is not a regular file; give a new .jsonl file")
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SweepFileError(
                f"{path} is being written by another sweep (it holds the file's lock); "
                "wait for it, or give another --out"
            ) from None
        yield f, created


def _run_todo(
    todo: Sequence[Task],
    f: Any,
    *,
    client: Client | None,
    scheduler: str | None,
    workers: int | None,
    batch: int | None,
    on_row: Callable[[dict[str, Any]], None] | None,
    bar_args: dict[str, Any],
) -> int:
    """Run the tasks, appending each row to f; the number of Dask workers (0: here)."""
    from tqdm.auto import tqdm

    n_workers = 0
    with tqdm(unit="run", desc="sweep", file=sys.stderr, smoothing=0.1, **bar_args) as bar:

        def write(row: dict[str, Any]) -> None:
            f.write(json.dumps(row, separators=(",", ":"), allow_nan=True) + "\n")
            f.flush()
            bar.update(1)
            if on_row is not None:
                on_row(row)

        if not todo:
            pass
        elif client is None and scheduler is None and workers == 0:
            for t in todo:
                write(run_task(t))
        else:
            with dask_client(client=client, scheduler=scheduler, workers=workers) as c:
                n_workers = len(c.scheduler_info().get("workers", {}))
                for row in _submit(c, todo, batch):
                    write(row)
    return n_workers


#: Batches are sized to take about this long on a worker [s] (at most 16 runs).
BATCH_SECONDS = 0.5
MAX_BATCH = 16
# A run faster than this [s] is batched as if it took this long (no division by ~0).
MIN_RUN_SECONDS = 1e-4


def batch_size(recent: Sequence[float]) -> int:
    """Runs per Dask task, from the planning times [s] of a target's recent runs.

    One Dask task costs a few milliseconds of scheduler, network and client time;
    batching amortises that over quick runs. A target with no finished run yet
    gets batches of 1, so that a slow one (seconds a run) is never held up behind
    others in a batch.
    """
    ts = [t for t in recent if t is not None and math.isfinite(t)]
    if not ts:
        return 1
    med = float(np.median(ts))
    return max(1, min(MAX_BATCH, int(BATCH_SECONDS / max(med, MIN_RUN_SECONDS))))


def run_batch(tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Run tasks one after the other on a worker; their rows, in order."""
    return [run_task(t) for t in tasks]


def _submit(client: Client, tasks: Sequence[Task], batch: int | None) -> Iterator[dict[str, Any]]:
    """Rows as batches complete; a batch Dask gives up on becomes "error" rows.

    Batches are submitted as others complete, two per worker in flight, each of one
    target's runs and sized by :func:`batch_size` (or ``batch``). Dask reruns a task
    whose worker died, and recomputes a finished result lost with its worker (up to
    ``distributed.scheduler.allowed-failures`` times, then ``KilledWorker``).
    Results are gathered in the background (``with_results``).
    """
    from collections import deque

    from distributed import as_completed

    queue = deque(tasks)
    recent: dict[str, list[float]] = {}
    by_key: dict[str, list[Task]] = {}
    pending: set[Any] = set()
    done = as_completed(with_results=True, raise_errors=False)

    def submit_more() -> None:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        while queue and len(pending) < 2 * workers:
            first = queue[0]
            n = batch or batch_size(recent.get(first.target_hash, [])[-20:])
            part: list[Task] = []
            while queue and len(part) < n and queue[0].target_hash == first.target_hash:
                part.append(queue.popleft())
            key = f"hdplan-sweep-{part[0].key}-{len(part)}"
            fut = client.submit(run_batch, tuple(part), key=key, pure=False)
            by_key[key] = part
            pending.add(fut)
            done.add(fut)

    submit_more()
    try:
        for fut, result in done:
            pending.discard(fut)
            if isinstance(result, BaseException):  # KilledWorker, cancelled...
                for t in by_key.pop(str(fut.key)):
                    row = task_row(t)
                    row.update(
                        status="error",
                        error=f"{type(result).__name__}: {result}",
                        time=None,
                        worker="",
                        versions=versions(),
                    )
                    yield row
            else:
                by_key.pop(str(fut.key), None)
                for row in result:
                    recent.setdefault(row["target_hash"], []).append(row.get("time"))
                    yield row
            fut.release()
            submit_more()
    finally:
        client.cancel(list(pending))


# ---------------------------------------------------------------------------------
# One call
# ---------------------------------------------------------------------------------


def _check_settings(
    resolution: int,
    margin: float,
    max_expansions: int | None,
    time_limit: float | None,
    scheduler: str | None,
    batch: int | None,
) -> None:
    """Every setting of a sweep checked before the first run (as ``hdplan plan`` does)."""
    from hdplan.api import _check_max_expansions, _check_time_limit
    from hdplan.jointgrid import check_resolution
    from hdplan.sweeps.cluster import check_scheduler

    try:
        check_resolution(resolution)
    except InvalidOption as e:
        raise InvalidOption(f"--{e}") from None
    if (
        isinstance(margin, bool)
        or not isinstance(margin, int | float)
        or not (math.isfinite(margin) and margin >= 0)
    ):
        raise InvalidOption(f"--margin must be a number >= 0 [m], got {margin!r}")
    try:
        _check_max_expansions(max_expansions)
    except InvalidOption:
        raise InvalidOption(
            f"--max-expansions must be an integer >= 1 (at most 2^62), got {max_expansions!r}"
        ) from None
    try:
        _check_time_limit(time_limit)
    except InvalidOption:
        raise InvalidOption(
            f"--time-limit must be a number of seconds > 0, got {time_limit!r}"
        ) from None
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise InvalidOption(f"--batch must be an integer >= 1, got {batch!r}")
    if scheduler is not None:
        check_scheduler(scheduler)


def sweep(
    targets: Sequence[str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str],
    planners: Sequence[str] = ("bf", "astar", "hdi"),
    options: Mapping[str, Sequence[Any]] | None = None,
    scenarios: str | None = None,
    pairs: int = 0,
    seed: int = 0,
    min_distance: float = 0.0,
    min_hits: int = 0,
    keyframes: Sequence[str] = (),
    corner_cutting: bool = True,
    resolution: int = 7,
    joints: Sequence[str] | None = None,
    hold: str | None = None,
    margin: float = 0.0,
    eager: bool = False,
    max_expansions: int | None = None,
    time_limit: float | None = None,
    cache_dir: str | os.PathLike[str] | None = None,
    client: Client | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    summary: bool = True,
    log: Callable[[str], None] | None = None,
) -> SweepReport:
    """Run every (target, problem, planner, options) combination; rows go to ``out``.

    Args:
      targets: Map files, scene files, shipped scene names, globs.
      out: The JSON Lines results file; a rerun skips the rows already there.
      planners: Keys of :data:`hdplan.PLANNERS`, or OMPL planners of
        :data:`hdplan.planners.peers.PEER_NAMES` (scenes only; their option ``seed``).
      options: Option grid, e.g. ``{"alpha": [0.03, 0.1, 0.5]}`` (see :func:`option_grid`).
      scenarios: Maps: the Moving AI problems beside each map, ``all``, ``A:B``
        (buckets) or ``N`` (a seeded sample).
      pairs, seed, min_distance, min_hits: Seeded random collision-free start/goal
        pairs per target (:func:`random_pairs`).
      keyframes: Scenes: keyframe pairs ``START:GOAL`` (default ``start:goal`` when
        no other problem is given).
      corner_cutting, resolution, joints, hold, margin, eager, max_expansions,
        time_limit, cache_dir: As for ``hdplan plan``.
      client, scheduler, workers, batch: Where and how to run (:func:`run_tasks`).
      summary: Also write ``<out stem>.summary.md``/``.json``/``.png``.
      log: Messages for people (planners left out for a dimension...).

    Returns:
      What ran (:class:`SweepReport`).
    """
    check_output_file(out, "--out")
    if summary:
        for p in summary_paths(Path(out)).values():
            check_output_file(p, "--out's summary")
    check_workers(workers)
    grid = option_grid(list(planners), dict(options or {}))
    _check_settings(resolution, margin, max_expansions, time_limit, scheduler, batch)
    files = expand_targets([str(t) for t in targets])
    source = ProblemSource(
        scenarios=scenarios,
        pairs=pairs,
        seed=seed,
        min_distance=min_distance,
        min_hits=min_hits,
        keyframes=tuple(keyframes),
    )
    settings = SceneSettings(tuple(joints) if joints else None, hold, margin)
    tasks = build_tasks(
        files,
        source,
        grid,
        corner_cutting=corner_cutting,
        resolution=resolution,
        scene=settings,
        eager=eager,
        max_expansions=max_expansions,
        time_limit=time_limit,
        cache_dir=cache_dir,
        log=log,
    )
    report = run_tasks(
        tasks,
        out,
        client=client,
        scheduler=scheduler,
        workers=workers,
        batch=batch,
        progress=progress,
    )
    if summary:
        write_summary(out, summarize(read_rows(out).rows))
    return report
