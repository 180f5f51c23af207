"""OMPL's planners on hdplan's scenes: the peers a user who knows the whole scene would pick.

OMPL (the Open Motion Planning Library, the optional extra ``hdplan[peers]``) plans
in the same configuration space as hdplan's planners: the scene's planning joints
and their ranges [rad], every other joint held by the scene's hold keyframe, the
exact start and goal configurations. Its state-validity checker is the scene's own
collision check (:meth:`hdplan.Scene.in_collision`, counted): OMPL's Python
bindings ask one state at a time, so the single-configuration check is used, not
the batched one (OMPL's motion validator checks a motion's states one by one and
stops at the first collision; a batch would check states OMPL never asks about).
Motions are validated by OMPL's discrete motion validator at ``motion_resolution``
of the space's maximum extent.

Continuous joints (``Scene.periodic``) are OMPL circles: the space is then OMPL's
compound of one ``SO2StateSpace`` per continuous joint and one
``RealVectorStateSpace`` for the other joints, so that OMPL samples, interpolates
and measures across the seam as hdplan's planners move across it. OMPL measures a
compound space's distance as the sum of its parts' (each circle's angle the short
way, the line joints' Euclidean norm), and the anytime planners shorten that. The
path's lengths and its dense re-check here take each circular step the short way
round too; waypoints are reported inside the joint ranges.

Each run is measured as hdplan's planners are (:class:`PeerResult`): status, time,
collision checks (planning and simplifying separately), the path's length in
radians and in the grid's piecewise L2 metric in cells (comparable to P), and
whether the path is collision free under a dense re-check: the path is sampled in
joint space every ``DENSE_STEP_CELLS`` of a cell on every axis and each sample is
checked with MuJoCo (batched).

Sampling planners cannot prove that no path exists: where there is none they
stop at the time limit (``Status.TIME_LIMIT``). An approximate solution (OMPL's
closest approach) is not a path to the goal and is not returned.

OMPL's random numbers are seeded per run (``seed``): OMPL seeds every generator it
creates from one seed generator, and each run creates its own. A planner that stops
at its first solution (RRTConnect) then repeats exactly; the anytime planners
(BIT*, AORRTC, PRM*) refine until the time limit, so how far they get depends on the
machine's speed.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, UnknownName
from hdplan.grid import metric_lengths
from hdplan.jointgrid import circular_steps, dense_samples
from hdplan.planners.base import Options, option
from hdplan.planners.ompl_bridge import (
    EXTRA,
    INSTALL_HINT,
    CountingChecker,
    MissingExtra,
    StateLayout,
    have_ompl,
    make_simple_setup,
    ompl_modules,
    planner_status,
    quiet,
    require_ompl,
)
from hdplan.result import HasStatus, PlanResult, Status

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene

__all__ = [
    "DEFAULT_SEED",
    "DEFAULT_TIME_LIMIT",
    "DENSE_STEP_CELLS",
    "EXTRA",
    "INSTALL_HINT",
    "MOTION_RESOLUTION",
    "PEERS",
    "PEER_NAMES",
    "CountingChecker",
    "DenseCheck",
    "MissingExtra",
    "PeerOptions",
    "PeerResult",
    "PeerSpec",
    "StateLayout",
    "check_options",
    "dense_check",
    "grid_columns",
    "grid_path_rad",
    "have_ompl",
    "path_lengths",
    "peer",
    "plan_peer",
    "require_ompl",
    "simple_setup",
]

RealArray = npt.NDArray[np.float64]


# OMPL's motion validator checks a motion every this fraction of the space's
# maximum extent (OMPL's default is 0.01; 0.005 is about one cell at l = 7 on the
# shipped arm).
MOTION_RESOLUTION = 0.005

# The dense re-check samples a path at most this fraction of a cell apart on
# every axis [cells].
DENSE_STEP_CELLS = 0.25

DEFAULT_TIME_LIMIT = 1.0  # [s]
DEFAULT_SEED = 1


@dataclasses.dataclass(frozen=True, kw_only=True)
class PeerOptions(Options):
    """The options of an OMPL planner that a sweep varies (keywords of :func:`plan_peer`)."""

    seed: int = option(DEFAULT_SEED, help="OMPL's random seed (>= 1)", type=int)

    def __post_init__(self) -> None:
        _check_seed(self.seed)


@dataclasses.dataclass(frozen=True)
class PeerSpec:
    """One OMPL planner as hdplan offers it.

    Attributes:
      name: Registry name (``"rrtconnect"``).
      label: Name in tables (``"OMPL RRTConnect"``).
      ompl_class: The class in ``ompl.geometric``.
      anytime: Whether it refines its path until the time limit (asymptotically
        optimal planners) instead of stopping at its first solution.
      summary: One line for humans.
      options: Its options class (as :attr:`hdplan.PlannerSpec.options`).
    """

    name: str
    label: str
    ompl_class: str
    anytime: bool
    summary: str
    options: type[Options] = PeerOptions


# Every peer planner, by name: the one list the CLI, the tables and the sweep read.
PEERS: MappingProxyType[str, PeerSpec] = MappingProxyType(
    {
        "rrtconnect": PeerSpec(
            "rrtconnect", "OMPL RRTConnect", "RRTConnect", False,
            "bidirectional RRT; stops at its first path (not optimal)",
        ),
        "bitstar": PeerSpec(
            "bitstar", "OMPL BIT*", "BITstar", True,
            "Batch Informed Trees; refines toward the shortest path until the time limit",
        ),
        "aorrtc": PeerSpec(
            "aorrtc", "OMPL AORRTC", "AORRTC", True,
            "asymptotically optimal RRTConnect; refines until the time limit",
        ),
        "prmstar": PeerSpec(
            "prmstar", "OMPL PRM*", "PRMstar", True,
            "optimal probabilistic roadmap; grows its roadmap until the time limit",
        ),
    }
)  # fmt: skip

PEER_NAMES: tuple[str, ...] = tuple(PEERS)


def peer(name: str) -> PeerSpec:
    """The peer of a registry name.

    Raises:
      UnknownName: No peer has that name (the message lists those that do).
    """
    if name not in PEERS:
        raise UnknownName("OMPL planner", name, PEERS)
    return PEERS[name]


# -- results ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class DenseCheck:
    """A path re-checked with MuJoCo at many samples.

    Attributes:
      samples: Configurations checked.
      collisions: How many of them collide.
      step_cells: Largest distance between samples on any axis [cells].
    """

    samples: int
    collisions: int
    step_cells: float

    @property
    def collision_free(self) -> bool:
        return self.collisions == 0


@dataclasses.dataclass(frozen=True)
class PeerResult(HasStatus):
    """What one OMPL run returns, measured like a :class:`hdplan.PlanResult`.

    Attributes:
      planner: Registry name (a key of :data:`PEERS`).
      label: Name in tables.
      options: time_limit [s], simplify, seed, motion_resolution, resolution.
      status: SUCCESS, TIME_LIMIT (no exact path within the budget; also where no
        path exists), INVALID_START or INVALID_GOAL.
      ompl_status: OMPL's own word for it (``"Exact solution"``, ``"Timeout"``...).
      path_rad: The path's waypoints start to goal [rad] (after simplifying when
        asked); empty unless successful. Straight joint-space motions join them.
      length_rad: Euclidean joint-space length of the path [rad]; 0 without one.
      P: Length of the path in the grid's piecewise L2 metric [cells] at
        ``resolution`` (comparable to a grid planner's P); 0 without one.
      checks: Validity checks while planning.
      checks_simplify: Validity checks while simplifying.
      plan_time: Planning time [s].
      simplify_time: Simplifying time [s].
      dense: The dense re-check of the path; None without a path.
      resolution: l of the grid whose cells measure P and the dense step.
    """

    planner: str
    label: str
    options: dict[str, Any]
    status: Status
    ompl_status: str
    path_rad: tuple[tuple[float, ...], ...]
    length_rad: float
    P: float
    checks: int
    checks_simplify: int
    plan_time: float
    simplify_time: float
    dense: DenseCheck | None
    resolution: int

    @property
    def wall_time(self) -> float:
        """Planning and simplifying [s]."""
        return self.plan_time + self.simplify_time

    @property
    def collision_free(self) -> bool | None:
        """Whether the dense re-check found no collision; None without a path."""
        return None if self.dense is None else self.dense.collision_free

    def summary(self) -> str:
        """One line for humans."""
        dense = {None: "-", True: "yes", False: "NO"}[self.collision_free]
        return (
            f"{self.label}: {self.status.value} ({self.ompl_status}) P={self.P:.1f} "
            f"length={self.length_rad:.3f} rad checks={self.checks}"
            f"+{self.checks_simplify} time={self.wall_time:.3f}s collision-free={dense}"
        )

    def row(self) -> dict[str, Any]:
        """The comparison table's columns (:data:`hdplan.sweeps.compare.PEER_COLUMNS`).

        N, S and hits do not apply to a planner that is not a robot sensing its way:
        they are None.
        """
        return {
            "planner": self.label,
            "status": self.status.value,
            "N": None,
            "S": None,
            "S_lb": None,
            "S_route": None,
            "P": self.P,
            "checks": self.checks,
            "hits": None,
            "time_s": self.wall_time,
            "checks_simplify": self.checks_simplify,
            "P_rad": self.length_rad,
            "dense_ok": self.collision_free,
            "options": dict(self.options),
            "sensing": "model",
        }

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict, the path included."""
        return {
            "planner": self.planner,
            "label": self.label,
            "options": dict(self.options),
            "status": self.status.value,
            "success": self.success,
            "message": self.message,
            "ompl_status": self.ompl_status,
            "path_rad": [list(q) for q in self.path_rad],
            "length_rad": self.length_rad,
            "P": self.P,
            "checks": self.checks,
            "checks_simplify": self.checks_simplify,
            "plan_time": self.plan_time,
            "simplify_time": self.simplify_time,
            "wall_time": self.wall_time,
            "dense": None if self.dense is None else dataclasses.asdict(self.dense),
            "resolution": self.resolution,
        }


# -- joint-space paths ----------------------------------------------------------------------


def path_lengths(scene: Scene, path_rad: npt.ArrayLike, resolution: int) -> tuple[float, float]:
    """A joint-space path's length in radians and in the grid's cell metric.

    Args:
      scene: Its ranges decide the cell size.
      path_rad: (k, m) float, waypoints joined by straight motions [rad].
      resolution: l of the grid.

    Returns:
      (Euclidean length [rad], piecewise L2 length [cells]); (0, 0) for fewer than
      two waypoints.
    """
    q = _as_path(scene, path_rad)
    if len(q) < 2:
        return 0.0, 0.0
    dq = circular_steps(np.diff(q, axis=0), scene.periodic)
    rad = math.fsum(np.linalg.norm(dq, axis=1))
    cells = math.fsum(metric_lengths(dq / scene.grid(resolution).cell_size))
    return rad, cells


def dense_check(
    scene: Scene,
    path_rad: npt.ArrayLike,
    resolution: int,
    *,
    step_cells: float = DENSE_STEP_CELLS,
) -> DenseCheck:
    """Check a joint-space path with MuJoCo every ``step_cells`` of a cell (batched).

    Args:
      scene: The scene.
      path_rad: (k, m) float, waypoints joined by straight motions [rad], k >= 1.
      resolution: l of the grid whose cells set the step.
      step_cells: Largest distance between samples on any axis [cells], > 0.
    """
    if not (math.isfinite(step_cells) and step_cells > 0):
        raise InvalidOption(f"step_cells must be a number > 0 [cells], got {step_cells!r}")
    q = _as_path(scene, path_rad)
    if not len(q):
        raise InvalidOption("a path to re-check needs at least one waypoint")
    samples = dense_samples(q, step_cells * scene.grid(resolution).cell_size, scene.periodic)
    hits = int(np.count_nonzero(scene.in_collision_many(samples)))
    return DenseCheck(samples=len(samples), collisions=hits, step_cells=float(step_cells))


def grid_path_rad(
    scene: Scene,
    cells: Sequence[Sequence[int]],
    resolution: int,
    *,
    start_rad: npt.ArrayLike | None = None,
    goal_rad: npt.ArrayLike | None = None,
) -> RealArray:
    """A grid path as joint-space waypoints: its cells' centres [rad].

    Args:
      cells: The path's cells, start to goal.
      start_rad, goal_rad: The exact start and goal [rad]; when given, they are
        added before the start cell's centre and after the goal cell's, so that the
        path is the motion the arm makes from the start configuration to the goal.

    Returns:
      (k, m) float [rad].
    """
    q = scene.grid(resolution).centres(np.asarray(cells, dtype=np.intp).reshape(-1, scene.ndim))
    ends = [np.asarray(v, dtype=np.float64).reshape(1, -1) for v in (start_rad, goal_rad)]
    head = [] if start_rad is None else [ends[0]]
    tail = [] if goal_rad is None else [ends[1]]
    return np.concatenate([*head, q, *tail], axis=0)


def _as_path(scene: Scene, path_rad: npt.ArrayLike) -> RealArray:
    q = np.asarray(path_rad, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != scene.ndim:
        raise ValueError(f"path_rad must be (k, {scene.ndim}) float [rad], got shape {q.shape}")
    return q


# -- planning --------------------------------------------------------------------------------


def simple_setup(
    scene: Scene,
    start_rad: npt.ArrayLike,
    goal_rad: npt.ArrayLike,
    *,
    planner: str = "rrtconnect",
    motion_resolution: float = MOTION_RESOLUTION,
) -> tuple[Any, CountingChecker]:
    """OMPL's ``SimpleSetup`` for a scene's problem, and its counting validity checker.

    The state space is the planning joints' box (``scene.ranges`` [rad]); a state is
    valid when :meth:`hdplan.Scene.in_collision` says it is free (the other joints
    held by the scene's hold pose); motions are checked every ``motion_resolution``
    of the space's maximum extent; the objective is the path's length. Seed OMPL
    (``ompl.util.RNG.setSeed``) before calling this for a reproducible run.

    Args:
      scene, start_rad, goal_rad, planner, motion_resolution: As for :func:`plan_peer`.

    Returns:
      (the set-up ``ompl.geometric.SimpleSetup``, its :class:`CountingChecker`).

    Raises:
      MissingExtra: OMPL is not installed.
    """
    spec = peer(planner)
    ob, og, ou = ompl_modules()
    q0, q1 = scene._as_config(start_rad), scene._as_config(goal_rad)
    with quiet(ou):
        return make_simple_setup(ob, og, scene, spec.ompl_class, q0, q1, motion_resolution)


def plan_peer(
    scene: Scene,
    start_rad: npt.ArrayLike,
    goal_rad: npt.ArrayLike,
    *,
    planner: str = "rrtconnect",
    time_limit: float = DEFAULT_TIME_LIMIT,
    simplify: bool = True,
    seed: int = DEFAULT_SEED,
    resolution: int = 7,
    motion_resolution: float = MOTION_RESOLUTION,
    dense_step_cells: float = DENSE_STEP_CELLS,
) -> PeerResult:
    """Plan with one OMPL planner, hdplan's collision check as its validity checker.

    Args:
      scene: The scene: planning joints, their ranges, the hold pose.
      start_rad, goal_rad: (m,) float, start and goal configurations [rad].
      planner: A key of :data:`PEERS` (``"rrtconnect"``, ``"bitstar"``, ``"aorrtc"``,
        ``"prmstar"``).
      time_limit: Planning budget [s] > 0; the anytime planners use all of it.
      simplify: Shorten the path with OMPL's path simplifier (``simplifyMax``).
      seed: OMPL's random seed, an int >= 1 (OMPL ignores 0).
      resolution: l of the grid whose cell metric measures P and the dense step.
      motion_resolution: OMPL's motion-checking step, a fraction of the space's
        maximum extent, in (0, 1).
      dense_step_cells: Step of the dense re-check [cells].

    Returns:
      The :class:`PeerResult`; "no path" is a status, never an exception.

    Raises:
      MissingExtra: OMPL is not installed (the message says how to install it).
      UnknownName: No such planner.
      InvalidOption: A bad time limit, seed or resolution.
      InvalidProblem: Start or goal outside the joint ranges.
    """
    spec = peer(planner)
    check_options(time_limit, seed, motion_resolution)
    q0 = scene._as_config(start_rad)
    q1 = scene._as_config(goal_rad)
    scene.check_range(q0, what="start")
    scene.check_range(q1, what="goal")
    scene.grid(resolution)  # validates the resolution before planning
    ob, _, ou = ompl_modules()

    with quiet(ou):
        # Every generator OMPL creates from here on is seeded from this seed.
        ou.RNG.setSeed(int(seed))
        m = scene.ndim
        ss, checker = simple_setup(
            scene, q0, q1, planner=spec.name, motion_resolution=motion_resolution
        )

        t0 = time.perf_counter()
        status = ss.solve(float(time_limit))
        plan_time = time.perf_counter() - t0
        checks = checker.calls
        ompl_status = str(status)
        kind = status.getStatus()
        exact = kind == ob.PlannerStatus.EXACT_SOLUTION and ss.haveExactSolutionPath()

        simplify_time = 0.0
        path: RealArray = np.empty((0, m))
        if exact:
            if simplify:
                t1 = time.perf_counter()
                ss.simplifySolution()  # no duration: simplifyMax, deterministic
                simplify_time = time.perf_counter() - t1
            sol = ss.getSolutionPath()
            layout = checker.layout
            path = np.array(
                [
                    layout.read(sol.getState(k))
                    if layout is not None
                    else [sol.getState(k)[i] for i in range(m)]
                    for k in range(sol.getStateCount())
                ],
                dtype=np.float64,
            )
        checks_simplify = checker.calls - checks
        result_status = planner_status(ob, kind, exact)

    options = {
        "time_limit": float(time_limit),
        "simplify": bool(simplify),
        "seed": int(seed),
        "motion_resolution": float(motion_resolution),
    }
    if not exact:
        return PeerResult(
            planner=spec.name, label=spec.label, options=options, status=result_status,
            ompl_status=ompl_status, path_rad=(), length_rad=0.0, P=0.0, checks=checks,
            checks_simplify=checks_simplify, plan_time=plan_time, simplify_time=simplify_time,
            dense=None, resolution=resolution,
        )  # fmt: skip
    length_rad, length_cells = path_lengths(scene, path, resolution)
    return PeerResult(
        planner=spec.name, label=spec.label, options=options, status=result_status,
        ompl_status=ompl_status, path_rad=tuple(tuple(float(v) for v in q) for q in path),
        length_rad=length_rad, P=length_cells, checks=checks, checks_simplify=checks_simplify,
        plan_time=plan_time, simplify_time=simplify_time,
        dense=dense_check(scene, path, resolution, step_cells=dense_step_cells),
        resolution=resolution,
    )  # fmt: skip


def check_options(time_limit: float, seed: int, motion_resolution: float) -> None:
    """Raise for a bad time limit, seed or motion resolution (see :func:`plan_peer`)."""
    if not (
        isinstance(time_limit, int | float)
        and not isinstance(time_limit, bool)
        and math.isfinite(time_limit)
        and time_limit > 0
    ):
        raise InvalidOption(f"time_limit must be a number of seconds > 0, got {time_limit!r}")
    _check_seed(seed)
    if not (
        isinstance(motion_resolution, int | float)
        and math.isfinite(motion_resolution)
        and 0 < motion_resolution < 1
    ):
        raise InvalidOption(
            "motion_resolution is a fraction of the space's maximum extent in (0, 1), "
            f"got {motion_resolution!r}"
        )


def _check_seed(seed: Any) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 1:
        raise InvalidOption(f"seed must be an int >= 1 (OMPL ignores a seed of 0), got {seed!r}")


def grid_columns(
    scene: Scene,
    resolution: int,
    *,
    start_rad: npt.ArrayLike | None = None,
    goal_rad: npt.ArrayLike | None = None,
) -> Callable[[PlanResult], dict[str, Any]]:
    """The peers' columns for hdplan's grid results, for :func:`hdplan.sweeps.compare.rows`.

    A grid path is measured as the arm would move it: from the exact start through
    its cells' centres to the exact goal, joined by straight joint-space motions.

    Returns:
      A function of a :class:`hdplan.PlanResult` giving ``checks_simplify`` (None:
      nothing is simplified), ``P_rad`` (the motion's length [rad]) and ``dense_ok``
      (its dense re-check; None without a path).
    """

    def columns(result: PlanResult) -> dict[str, Any]:
        if not result.path:
            return {"checks_simplify": None, "P_rad": None, "dense_ok": None}
        q = grid_path_rad(scene, result.path, resolution, start_rad=start_rad, goal_rad=goal_rad)
        return {
            "checks_simplify": None,
            "P_rad": path_lengths(scene, q, resolution)[0],
            "dense_ok": dense_check(scene, q, resolution).collision_free,
        }

    return columns
