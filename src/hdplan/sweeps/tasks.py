"""A sweep's planners, their option grids and row labels, and its tasks: every
combination of target, problem, planner and options, each with a key
(docs/sweeps.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan import maps
from hdplan.errors import InvalidOption, InvalidProblem, UnknownName
from hdplan.planners import PLANNERS, peers
from hdplan.planners.base import option_names
from hdplan.planners.peers import PEER_NAMES, peer
from hdplan.sweeps.problems import (
    SceneSettings,
    SweepProblem,
    family_of,
    file_hash,
    keyframe_problems,
    parse_scenarios,
    random_pairs,
    scenario_problems,
)
from hdplan.sweeps.rows import ROW_FORMAT
from hdplan.targets import scene_name

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene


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
    """A row's label, what the tables show: the registry's label ("BF", "A*", "HD-I",
    "D* Lite"), with its compared options ("Class1 CW"); an OMPL peer's label; else
    the planner's name.

    The label is for readers; the machine key of a planner stays its registry name
    (``planner`` in a row and in its key, ``--planners``, the option grids).
    """
    if is_peer(planner):
        return peer(planner).label
    from hdplan.planners import PLANNERS

    if planner in PLANNERS:
        return PLANNERS[planner].label_for(options)  # "Class1 CW", "D* Lite"
    return planner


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
