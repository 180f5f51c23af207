"""What the user plans in: an MJCF scene or a plain map file, with its start and goal.

:func:`load_target` turns a command-line style description (a path or a shipped
scene's name, a resolution, keyframe names or joint values in degrees, or cells for
maps) into a :class:`SceneTarget` or a :class:`MapTarget`: the world the planners
sense, the two cells, and what rendering needs. The CLI and the scripts share it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from hdplan import maps
from hdplan.errors import InvalidProblem, MapFormatError, SceneError
from hdplan.grid import Cell, check_grid_size, validate_cell
from hdplan.mujoco import units
from hdplan.numtext import parse_int
from hdplan.world import ArrayWorld, World

if TYPE_CHECKING:
    from hdplan.jointgrid import JointGrid
    from hdplan.mujoco.scene import Scene
    from hdplan.mujoco.world import MujocoWorld

DEFAULT_RESOLUTION = 7  # the paper's 3-D map: 2**7 = 128 cells per joint
DEFAULT_SCENE = "scene"
DEFAULT_SCENE_FILE = Path("hd_arm") / "scene.xml"  # under models_dir()


def repo_dir() -> Path:
    """The repository this package runs from (src layout: two folders above it)."""
    return Path(__file__).resolve().parents[2]


def models_dir() -> Path:
    """The folder of shipped models: ``$HDPLAN_MODELS``; else, in an installed wheel,
    the package's own copy (``site-packages/hdplan/models/``, the data package
    ``hdplan.models``); else the repository's ``models/`` (a clone or an editable
    install, where ``models/`` is the one copy)."""
    env = os.environ.get("HDPLAN_MODELS")
    if env:
        return Path(env)
    packaged = packaged_models_dir()
    if packaged.is_dir():
        return packaged
    return repo_dir() / "models"


def packaged_models_dir() -> Path:
    """Where a wheel puts the shipped models: ``models/`` beside this module."""
    return Path(__file__).resolve().parent / "models"


#: The environment variable naming another Moving AI benchmark folder.
BENCHMARKS_ENV = "HDPLAN_BENCHMARKS"


def benchmarks_dir() -> Path:
    """``$HDPLAN_BENCHMARKS``, else the shipped Moving AI maps, ``models/maps/movingai``."""
    env = os.environ.get(BENCHMARKS_ENV)
    if env:
        return Path(env).expanduser()
    return models_dir() / "maps" / "movingai"


def shipped_scenes() -> list[Path]:
    """Every shipped scene file (``models/*/scene*.xml``), default scene first."""
    found = sorted(models_dir().glob("*/scene*.xml"))
    default = models_dir() / DEFAULT_SCENE_FILE
    return sorted(found, key=lambda p: (p != default, p.stem != DEFAULT_SCENE, str(p)))


def scene_name(path: Path) -> str:
    """A scene's short name (output folders, shipped-scene lookup): the file's stem,
    or for a ``scene.xml`` other than the default scene's, its folder's name
    (``models/arm6/scene.xml`` is ``arm6``)."""
    if path.stem == DEFAULT_SCENE and path.parent.name and not _is_default(path):
        return path.parent.name
    return path.stem


def _is_default(path: Path) -> bool:
    default = models_dir() / DEFAULT_SCENE_FILE
    try:
        return path.resolve() == default.resolve()
    except OSError:
        return False


def default_scene() -> Path:
    """The shipped default scene, ``models/hd_arm/scene.xml``."""
    scenes = shipped_scenes()
    if not scenes:
        raise SceneError(f"no shipped scenes under {models_dir()}; set HDPLAN_MODELS")
    return scenes[0]


def shipped_maps() -> list[Path]:
    """Every shipped map file (``models/maps/**``: the Table-1 map, the Moving AI maps)."""
    root = models_dir() / "maps"
    return sorted(p for p in root.rglob("*") if p.is_file() and maps.is_map_file(p))


def resolve(spec: str | os.PathLike[str] | None) -> Path:
    """A scene or map path from a path or a shipped target's name.

    Shipped targets: the scenes by stem (``scene_mesh``) or ``folder/stem``, and the
    maps under ``models/maps/`` by stem or file name (``arena``, ``arena.map``,
    ``maze512-1-1``, ``Simple``, ``paper512``). A file that exists wins.

    Raises:
      SceneError: Neither a file nor a shipped target; the message lists those.
    """
    if spec is None:
        return default_scene()
    p = Path(spec).expanduser()
    if p.exists():
        return p
    by_name = {scene_name(s): s for s in reversed(shipped_scenes())}
    by_name.update({f"{s.parent.name}/{s.stem}": s for s in shipped_scenes()})
    for m in shipped_maps():
        by_name.setdefault(m.stem, m)
        by_name.setdefault(m.name, m)
    if str(spec) in by_name:
        return by_name[str(spec)]
    names = ", ".join(sorted(scene_name(s) for s in shipped_scenes())) or "(none)"
    map_names = ", ".join(m.stem for m in shipped_maps()) or "(none)"
    raise SceneError(
        f"{str(spec)!r} is neither a file nor a shipped scene or map; give an MJCF (.xml) "
        f"or map file ({', '.join(maps.MAP_SUFFIXES)}), or one of the shipped scenes: "
        f"{names}; maps: {map_names}"
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Target:
    """What every target has (see :class:`SceneTarget` and :class:`MapTarget`)."""

    kind: ClassVar[str]

    name: str
    source: Path
    world: World
    start: Cell
    goal: Cell
    settings: dict[str, Any] = dataclasses.field(default_factory=dict)
    warnings: tuple[str, ...] = ()

    @property
    def ndim(self) -> int:
        return len(self.world.shape)

    @property
    def inputs(self) -> tuple[Path, ...]:
        """The files this target was read from (outputs must never replace them)."""
        return (self.source,)

    def describe(self) -> str:
        """One line for humans: what is planned, on which grid, from where to where."""
        depth = self.settings.get("certify_depth")
        mode = (
            f" certified cells (depth {depth}),"
            if self.settings.get("cells") == "certified"
            else ""
        )
        return (
            f"{self.kind} {self.source.name}:{self._joints()} grid {self.world.shape},{mode} "
            f"start {self.start} -> goal {self.goal}"
        )

    def _joints(self) -> str:
        return ""


@dataclasses.dataclass(frozen=True, kw_only=True)
class SceneTarget(_Target):
    """A planning problem on an MJCF scene, ready to run.

    Attributes:
      name: Short name (see :func:`scene_name`), used for output folders.
      source: The MJCF file.
      world: What the planners sense: the scene's :class:`hdplan.MujocoWorld`.
      start, goal: Cells.
      scene: The :class:`hdplan.Scene`.
      grid: The grid over its planning joints (``scene.grid(l)``).
      q_start_rad, q_goal_rad: (m,) the exact start and goal [rad].
      settings: What rebuilds this target (for saved results): joints, hold...
      warnings: Things the user should know before trusting the result (e.g. a
        goal keyframe whose unplanned joints differ from the hold pose).
    """

    kind: ClassVar[str] = "scene"

    world: MujocoWorld
    scene: Scene
    grid: JointGrid
    q_start_rad: npt.NDArray[np.float64]
    q_goal_rad: npt.NDArray[np.float64]

    @property
    def resolution(self) -> int:
        """l: the grid has 2**l cells per joint."""
        return self.grid.resolution

    def _joints(self) -> str:
        return f" joints {', '.join(self.scene.joint_names)},"

    def full_occupancy(self, *, progress: bool | None = None) -> npt.NDArray[np.bool_]:
        """The whole grid, True = Obs: the scene classified eagerly (cached)."""
        self.world.progress = progress if progress is not None else self.world.progress
        return self.world.occupancy()

    def grid_info(self) -> dict[str, Any]:
        """The grid's description for JSON output: shape, joints and ranges [rad]."""
        return {
            "shape": list(self.world.shape),
            "kind": self.kind,
            "joint_names": list(self.scene.joint_names),
            "ranges_rad": np.asarray(self.grid.ranges).tolist(),
            "resolution": self.resolution,
            "periodic": list(self.grid.periodic),
            "cells": self.settings.get("cells", "centre"),
        }

    def path_q_rad(self, cells: Sequence[Cell]) -> list[list[float]]:
        """Joint values [rad] of cell centres.

        Continuous joints read in (-pi, pi], as their pictures do in degrees.
        """
        if not cells:
            return []
        q = self.grid.centres(np.asarray(cells, dtype=np.intp))
        if any(self.grid.periodic):
            q = np.radians(self.scene.display_deg(q))
        return [row.tolist() for row in q]


@dataclasses.dataclass(frozen=True, kw_only=True)
class MapTarget(_Target):
    """A planning problem on a map file, ready to run.

    Attributes:
      name: The file's stem, used for output folders.
      source: The map file.
      world: What the planners sense: an :class:`hdplan.ArrayWorld` of the map.
      start, goal: Cells.
      occupancy: The whole map, True = Obs.
      settings: What rebuilds this target (for saved results): start, goal, scenario.
      scenario_file: The Moving AI scenario file the start and goal came from, or None.
    """

    kind: ClassVar[str] = "map"

    world: ArrayWorld
    occupancy: npt.NDArray[np.bool_]
    scenario_file: Path | None = None

    @property
    def inputs(self) -> tuple[Path, ...]:
        """The files this target was read from (outputs must never replace them)."""
        return (self.source,) + ((self.scenario_file,) if self.scenario_file else ())

    def full_occupancy(self, *, progress: bool | None = None) -> npt.NDArray[np.bool_]:
        """The whole map, True = Obs."""
        return self.occupancy

    def grid_info(self) -> dict[str, Any]:
        """The grid's description for JSON output: its shape."""
        return {"shape": list(self.world.shape), "kind": self.kind}

    def path_q_rad(self, cells: Sequence[Cell]) -> list[list[float]]:
        """[]: a map has no joint values."""
        return []


#: What :func:`load_target` returns: tell the two apart with ``isinstance``.
Target = SceneTarget | MapTarget


def load_target(
    spec: str | os.PathLike[str] | None = None,
    *,
    resolution: int = DEFAULT_RESOLUTION,
    joints: Sequence[str] | str | None = None,
    hold: str | None = None,
    start: str | None = None,
    goal: str | None = None,
    scenario: int | None = None,
    lazy: bool = True,
    margin: float = 0.0,
    cache_dir: str | os.PathLike[str] | None = None,
    progress: bool | None = None,
    cells: str = "centre",
    wrap: Sequence[str] = (),
    certify_depth: int | None = None,
) -> Target:
    """Load a scene or map and its start and goal.

    Args:
      spec: An MJCF scene, a map file, or a shipped scene's name; None: the default
        scene.
      resolution: l, 2**l cells per planning joint (scenes).
      joints: Planning joint names (scenes), or "all" (``["all"]``) for every
        hinge; default the first three hinges.
      hold: Keyframe that holds the other joints (scenes); default ``start``.
      start, goal: Scenes: a keyframe name or comma-separated joint values in
        DEGREES (default keyframes ``start`` and ``goal``). Maps: comma-separated
        cell indices in array order (2-D: row,column).
      scenario: Maps: index of a problem in the Moving AI scenario file beside the
        map (``<map>.scen`` or ``<map>.3dscen``), instead of start and goal.
      lazy: Scenes: check cells as they are sensed (True) or classify the grid first.
      margin: Scenes: clearance margin [m].
      cache_dir: Scenes: where eager grids are cached.
      progress: Progress bar while classifying; default only on a terminal.
      cells: Scenes: ``"centre"`` or ``"certified"`` cells (:meth:`hdplan.Scene.world`);
        with certified cells the start's and goal's cells must be certified Free.
      wrap: Scenes: planning joints of range exactly 2 pi to treat as continuous.
      certify_depth: Scenes, certified cells: the refinement depth (default
        :func:`hdplan.mujoco.cellmode.default_certify_depth`; :meth:`hdplan.Scene.world`).
    """
    path = resolve(spec)
    if maps.is_map_file(path):
        if joints or hold or wrap:
            raise InvalidProblem(
                "--joints, --hold and --wrap apply to MJCF scenes, not to map files"
            )
        return _load_map_target(path, start, goal, scenario)
    if scenario is not None:
        raise InvalidProblem("--scenario applies to map files; scenes use --start/--goal")
    return _load_scene_target(
        path,
        resolution,
        joints,
        hold,
        start,
        goal,
        lazy,
        margin,
        cache_dir,
        progress,
        cells,
        wrap,
        certify_depth,
    )


def _load_scene_target(
    path: Path,
    resolution: int,
    joints: Sequence[str] | str | None,
    hold: str | None,
    start: str | None,
    goal: str | None,
    lazy: bool,
    margin: float,
    cache_dir: str | os.PathLike[str] | None,
    progress: bool | None,
    cells: str = "centre",
    wrap: Sequence[str] = (),
    certify_depth: int | None = None,
) -> SceneTarget:
    # Imported here, not at the top: they import mujoco, which fixes its OpenGL back
    # end (MUJOCO_GL) on import; map targets and the CLI choose it first.
    from hdplan.mujoco.cellmode import check_cells, check_certify_depth
    from hdplan.mujoco.endpoints import free_cell, hold_warnings, not_certified
    from hdplan.mujoco.scene import Scene
    from hdplan.mujoco.world import MujocoWorld

    cells = check_cells(cells)
    if certify_depth is not None:
        check_certify_depth(certify_depth)  # before the scene is loaded

    chosen = joints if isinstance(joints, str) or not joints else list(joints)
    scene = Scene.from_file(path, joints=chosen, hold=hold, margin=margin, wrap=list(wrap))
    start_spec = start if start is not None else "start"
    goal_spec = goal if goal is not None else "goal"
    grid = scene.grid(resolution)
    most = max(1, 62 // max(1, scene.ndim - 1))
    check_grid_size(
        grid.shape,
        f"lower --resolution (at most -l {most} for {scene.ndim} joints) or plan fewer --joints",
    )
    q_start = units.parse_config(scene, start_spec, what="start")
    q_goal = units.parse_config(scene, goal_spec, what="goal")
    s = free_cell(scene, q_start, start_spec, grid, "start")
    g = free_cell(scene, q_goal, goal_spec, grid, "goal")
    one_cell = scene.check_one_cell(q_start, q_goal, grid)  # raises if it collides
    depth = check_certify_depth(certify_depth, scene.ndim)
    world = MujocoWorld(scene, grid, lazy=lazy, cache_dir=cache_dir, progress=progress,
                        cells=cells, certify_depth=depth)  # fmt: skip
    if cells == "certified":
        half = grid.cell_size / 2
        _, obs = scene.certifier().classify(grid.centres([s, g]), half, depth=depth)
        for what, cell, q, bad in (("start", s, q_start, obs[0]), ("goal", g, q_goal, obs[1])):
            if bad:
                raise InvalidProblem(not_certified(scene, grid, what, cell, q, depth))
    return SceneTarget(
        name=scene_name(path),
        source=path.resolve(),
        world=world,
        start=s,
        goal=g,
        scene=scene,
        grid=grid,
        q_start_rad=q_start,
        q_goal_rad=q_goal,
        settings={
            "joints": list(scene.joint_names),
            "hold": scene.hold,
            "start": start_spec,
            "goal": goal_spec,
            "resolution": resolution,
            "margin": margin,
            "cells": cells,
            "wrap": list(wrap),
            **({"certify_depth": depth} if cells == "certified" else {}),
        },
        warnings=(
            *scene.load_warnings,
            *hold_warnings(scene, {"start": start_spec, "goal": goal_spec}),
            *_drawn_warnings(scene),
            *([one_cell] if one_cell else []),
        ),
    )


def _drawn_warnings(scene: Scene) -> list[str]:
    """A warning when the pictures must draw the arm's collision geoms (no visual ones)."""
    from hdplan.mujoco.visual import arm_geom_groups

    groups, count, fallback = arm_geom_groups(scene.model)
    if not fallback:
        return []
    listed = ", ".join(str(g) for g in groups)
    return [
        f"no geom of the arm is in the groups MuJoCo draws (0-2; Menagerie's visual meshes "
        f"are group 2): videos and strips draw its {count} collision geom(s) of group(s) "
        f"{listed} instead"
    ]


def _load_map_target(
    path: Path, start: str | None, goal: str | None, scenario: int | None
) -> MapTarget:
    occ = maps.load(path)
    scen_path: Path | None = None
    if scenario is not None:
        if start is not None or goal is not None:
            raise InvalidProblem("give either --scenario or --start/--goal, not both")
        scen_path = _scenario_file(path)
        problems = maps.load_scenarios(scen_path)
        if not 0 <= scenario < len(problems):
            raise InvalidProblem(
                f"--scenario {scenario} is out of range: {scen_path.name} has "
                f"{len(problems)} problems, 0..{len(problems) - 1}"
            )
        s, g = problems[scenario].start, problems[scenario].goal
    else:
        if start is None or goal is None:
            raise InvalidProblem(
                f"a map needs --start and --goal as cell indices in array order "
                f"(shape {occ.shape}, e.g. --start 0,0), or --scenario N"
            )
        s = _parse_cell(start, occ.shape, "start")
        g = _parse_cell(goal, occ.shape, "goal")
    return MapTarget(
        name=path.stem,
        source=path.resolve(),
        world=ArrayWorld(occ),
        start=s,
        goal=g,
        occupancy=occ,
        settings={"start": list(s), "goal": list(g), "scenario": scenario},
        scenario_file=scen_path,
    )


def _scenario_file(map_path: Path) -> Path:
    for suffix in (".scen", ".3dscen"):
        cand = map_path.with_name(map_path.name + suffix)
        if cand.is_file() or os.path.lexists(cand):  # a FIFO there is refused when read
            return cand
    raise MapFormatError(
        f"no scenario file beside {map_path} (looked for {map_path.name}.scen and "
        f"{map_path.name}.3dscen); give --start and --goal instead"
    )


def _parse_cell(text: str, shape: tuple[int, ...], what: str) -> Cell:
    try:
        values = [parse_int(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise InvalidProblem(
            f"{what} {text!r} is not a cell: give {len(shape)} comma-separated integers "
            f"in array order (shape {shape})"
        ) from None
    return validate_cell(values, shape, what)
