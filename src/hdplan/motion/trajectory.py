"""From a path of cells to a timed joint trajectory: shortcut, then time-parameterize.

Shortcut
--------
A planner's path is a chain of neighbouring cells. :func:`shortcut` replaces runs of
it by straight joint-space segments, greedily (from each kept waypoint, the farthest
later path cell that a straight segment reaches), and accepts a segment only where
it stays in what the planner knows is Free:

- every cell the segment passes through (its open intersections with the cells,
  computed exactly from the crossings of the cell boundaries) is Free in the
  planner's own world, by the planner's own rule (centre or certified cells): the
  cells of its path, motion and visited set are looked up, any other cell is
  classified by that world when a segment first reaches it (counted in
  :attr:`Shortcut.cells_classified`);
- with ``certified`` cells that is enough: a certified Free cell is collision free
  as a whole closed cell (:mod:`hdplan.mujoco.certify`), so is any segment inside such cells;
- with ``centre`` cells (only the centre was checked) every segment, the ones the
  path already had included, is also checked with plain MuJoCo collision detection
  at dense samples, at most :data:`SAMPLE_SPACING_DEG` apart on every joint. A
  step of the original path that fails this check (it grazes an obstacle between
  two Free centres) is replaced by two checked segments through the nearest
  neighbouring Free cell that has them (:attr:`Shortcut.repaired_segments`);
  where none has, it is kept and counted in :attr:`Shortcut.unsafe_segments`.

Time parameterization
---------------------
:func:`time_parameterize` times the polyline with TOPP-RA (the ``toppra`` package:
time-optimal path parameterization by reachability analysis) under joint velocity
and acceleration limits and, where the model has them, joint torque limits through
MuJoCo's inverse dynamics. TOPP-RA keeps the geometric path: the timed trajectory
runs exactly along each segment, so it stays in the cells the shortcut checked.
(Ruckig's open-source version plans state to state; it does not follow a given path
between waypoints, and would leave the checked segments.) A polyline has corners,
where the velocity direction jumps: each segment is timed rest to rest, the arm
stopping at each kept waypoint. Degrees at the user's edge, radians here.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption
from hdplan.grid import Cell
from hdplan.jointgrid import JointGrid, dense_samples, wrap_periodic

if TYPE_CHECKING:
    from hdplan.targets import SceneTarget

__all__ = [
    "DEFAULT_AMAX_DEG_S2",
    "DEFAULT_VMAX_DEG_S",
    "SAMPLE_SPACING_DEG",
    "Limits",
    "Shortcut",
    "TimedPath",
    "check_limit_options",
    "merge_collinear",
    "segment_cells",
    "shortcut",
    "time_parameterize",
]

FloatArray = npt.NDArray[np.float64]

#: Default joint speed limit [deg/s] (the replay's default joint speed).
DEFAULT_VMAX_DEG_S = 90.0
#: Default joint acceleration limit [deg/s^2].
DEFAULT_AMAX_DEG_S2 = 180.0
#: Centre cells: dense samples along a segment, at most this far apart per joint [deg].
SAMPLE_SPACING_DEG = 0.5
#: Grid points TOPP-RA uses per segment (its accuracy between them is exact for a
#: straight segment with constant limits).
GRIDPOINTS = 101
#: The fraction of a torque limit the timing may use: the rest is the feedback's.
TORQUE_SHARE = 0.9
# Parameters this close [in units of the segment] are one crossing.
_CROSS_TOL = 1e-9


def check_limit_options(vmax_deg_s: float, amax_deg_s2: float) -> None:
    """Raise :class:`InvalidOption` unless both limits are finite numbers > 0."""
    for flag, v, unit in (("--vmax", vmax_deg_s, "deg/s"), ("--amax", amax_deg_s2, "deg/s^2")):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InvalidOption(f"{flag} must be a number > 0 [{unit}], got {v}")


# -- shortcut --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Shortcut:
    """A shortcut path.

    Attributes:
      waypoints_rad: (K, m) float, the kept configurations, start to goal [rad]
        (circular axes unwrapped: consecutive values differ the short way round).
      length_cells: Its length in cell units (Euclidean, each axis in cells), as P.
      original_length_cells: The length of the polyline it shortens, in the same units.
      samples_checked: Dense collision samples taken (centre cells; 0 for certified).
      unsafe_segments: Original segments that failed the dense check (kept anyway).
      cells_classified: Cells the shortcut classified that the planner had not
        reported (its path, motion and visited cells are Free already).
      repaired_segments: Original steps that collide between the cells' centres,
        replaced by two checked segments through a neighbouring Free cell.
    """

    waypoints_rad: FloatArray
    length_cells: float
    original_length_cells: float
    samples_checked: int = 0
    unsafe_segments: int = 0
    cells_classified: int = 0
    repaired_segments: int = 0


def merge_collinear(waypoints_rad: npt.ArrayLike) -> FloatArray:
    """(K, m) waypoints without the ones inside straight runs and without repeats."""
    wp = np.asarray(waypoints_rad, dtype=np.float64)
    keep = [0]
    for i in range(1, len(wp)):
        if np.allclose(wp[i], wp[keep[-1]], rtol=0, atol=1e-12):
            continue
        if len(keep) >= 2:
            a, b = wp[keep[-2]], wp[keep[-1]]
            d1, d2 = b - a, wp[i] - b
            n1, n2 = np.linalg.norm(d1), np.linalg.norm(d2)
            if np.dot(d1, d2) > 0 and np.allclose(d1 / n1, d2 / n2, rtol=0, atol=1e-9):
                keep[-1] = i
                continue
        keep.append(i)
    return np.asarray(wp[keep], dtype=np.float64)


def segment_cells(
    a_cell: FloatArray, b_cell: FloatArray, shape: Sequence[int], periodic: Sequence[bool]
) -> npt.NDArray[np.int64]:
    """The cells whose open interiors a straight segment passes through.

    Args:
      a_cell, b_cell: (m,) float, the ends in continuous cell coordinates (cell k
        spans [k, k + 1) on its axis; circular axes may run past the ends).
      shape: Cells per axis.
      periodic: Circular axes (indices taken modulo the axis's cells).

    Returns:
      (n, m) int, in order along the segment. A segment that only touches a cell at
      a face, edge or corner does not enter it (the closed cells on either side
      contain that point).
    """
    d = b_cell - a_cell
    ts = [0.0, 1.0]
    for j in range(len(d)):
        if abs(d[j]) < 1e-15:
            continue
        lo, hi = sorted((a_cell[j], b_cell[j]))
        ks = np.arange(math.floor(lo) + 1, math.ceil(hi))
        ts.extend(((ks - a_cell[j]) / d[j]).tolist())
    t = np.unique(np.clip(np.asarray(ts), 0.0, 1.0))
    t = t[np.concatenate([[True], np.diff(t) > _CROSS_TOL])]
    mids = (t[:-1] + t[1:]) / 2 if len(t) > 1 else np.array([0.0])
    pts = a_cell[None, :] + mids[:, None] * d[None, :]
    cells = np.floor(pts).astype(np.int64)
    n = np.asarray(shape, dtype=np.int64)
    per = np.asarray(periodic, dtype=bool)
    cells[:, per] %= n[per]
    cells[:, ~per] = np.clip(cells[:, ~per], 0, n[~per] - 1)
    return cells


def shortcut(
    target: SceneTarget,
    cells: Sequence[Cell],
    *,
    known_free: Sequence[Cell] = (),
    q_start_rad: npt.ArrayLike | None = None,
    q_goal_rad: npt.ArrayLike | None = None,
    spacing_deg: float = SAMPLE_SPACING_DEG,
    shorten: bool = True,
) -> Shortcut:
    """Shortcut a path of cells without leaving the cells the planner knows Free.

    Args:
      target: The scene target the path was planned on.
      cells: The path, start to goal (neighbouring cells).
      known_free: Further cells the planner knew Free (its motion, its visited
        cells); the path's own cells always count. Each is checked Free in the
        target's world (a cell it calls Obs is left out).
      q_start_rad, q_goal_rad: (m,) the exact ends [rad], replacing the first and
        last cells' centres (they lie in those cells).
      spacing_deg: Centre cells: the most a joint moves between dense samples [deg].
      shorten: False: keep every step (a motion's back-and-forth), only check and
        repair them; straight runs are still merged.

    Returns:
      The shortcut path (see the module docstring for what is checked).
    """
    grid = target.grid
    shape = tuple(int(n) for n in target.world.shape)
    periodic = tuple(bool(p) for p in grid.periodic)
    path = np.asarray(cells, dtype=np.int64)
    if path.ndim != 2 or len(path) < 1:
        raise ValueError(f"cells must be a non-empty (K, m) path, got shape {path.shape}")
    wp = _unwrapped_centres(target, path, q_start_rad, q_goal_rad)
    free = _FreeCells(target, [*map(tuple, path.tolist()), *known_free])
    lo = np.asarray(grid.ranges, dtype=np.float64)[:, 0]
    size = np.asarray(grid.cell_size, dtype=np.float64)
    centre = target.settings.get("cells", "centre") != "certified"
    step = math.radians(spacing_deg)
    per = np.asarray(periodic, dtype=np.bool_)
    samples = 0

    def dense_free(a: FloatArray, b: FloatArray) -> bool:
        nonlocal samples
        q = _wrap(dense_samples(np.stack([a, b]), step), grid)  # a, b unwrapped already
        samples += len(q)
        return not bool(np.any(target.scene.in_collision_many(q)))

    def reaches(a: FloatArray, b: FloatArray) -> bool:
        inside = segment_cells((a - lo) / size, (b - lo) / size, shape, periodic)
        if not free.all_free(inside):
            return False
        return dense_free(a, b) if centre else True

    centres = np.asarray(grid.centres(path.astype(np.intp)), dtype=np.float64)
    if len(centres) > 1:  # the path's cells' centres, unwrapped as the waypoints are
        centres = wp + np.where(per[None, :], 0.0, centres - wp) + _seam(wp, centres, per)
    offsets = (
        np.array(
            [o for o in np.ndindex(*(3,) * len(shape)) if any(x != 1 for x in o)], dtype=np.float64
        )
        - 1.0
    )
    hi_cell = np.asarray(shape, dtype=np.float64)

    def detour(i: int, j: int) -> FloatArray | None:
        """A neighbour cell's centre c of path cell i with i -> c -> j both checked."""
        cand = centres[i][None, :] + offsets * size[None, :]
        u = (cand - lo) / size
        inside = np.all(per[None, :] | ((u >= 0) & (u < hi_cell)), axis=1)
        cand = cand[inside]
        cost = np.linalg.norm(cand - wp[i], axis=1) + np.linalg.norm(wp[j] - cand, axis=1)
        for c in cand[np.argsort(cost, kind="stable")]:
            if reaches(wp[i], c) and reaches(c, wp[j]):
                return np.asarray(c, dtype=np.float64)
        return None

    kept = [wp[0]]
    unsafe = repaired = 0
    i = 0
    last = len(wp) - 1
    while i < last:
        j = i + 1
        while shorten and j < last and reaches(wp[i], wp[j + 1]):
            j += 1
        if j == i + 1 and centre and not dense_free(wp[i], wp[j]):
            # The path's own step collides between the cells' centres: go round
            # through a neighbouring Free cell where one is checked free.
            via = detour(i, j)
            if via is None:
                unsafe += 1
            else:
                kept.append(via)
                repaired += 1
        kept.append(wp[j])
        i = j
    out = merge_collinear(np.asarray(kept))
    return Shortcut(
        waypoints_rad=out,
        length_cells=_length_cells(out, size),
        original_length_cells=_length_cells(wp, size),
        samples_checked=samples,
        unsafe_segments=unsafe,
        cells_classified=free.classified,
        repaired_segments=repaired,
    )


def _seam(wp: FloatArray, centres: FloatArray, per: npt.NDArray[np.bool_]) -> FloatArray:
    """On circular axes: the centres moved by whole turns next to the unwrapped waypoints."""
    out = np.zeros_like(wp)
    if per.any():
        turns = np.round((wp[:, per] - centres[:, per]) / (2 * np.pi))
        out[:, per] = centres[:, per] + turns * 2 * np.pi - wp[:, per]
    return out


def _unwrapped_centres(
    target: SceneTarget,
    path: npt.NDArray[np.int64],
    q_start_rad: npt.ArrayLike | None,
    q_goal_rad: npt.ArrayLike | None,
) -> FloatArray:
    """The path's cell centres [rad], its ends replaced by the exact start and goal,
    circular axes unwrapped (the short way round between neighbours)."""
    wp = np.asarray(target.grid.centres(path.astype(np.intp)), dtype=np.float64).copy()
    if q_start_rad is not None:
        wp[0] = np.asarray(q_start_rad, dtype=np.float64)
    if q_goal_rad is not None and len(wp) > 1:
        wp[-1] = np.asarray(q_goal_rad, dtype=np.float64)
    per = np.asarray(target.grid.periodic, dtype=bool)
    if per.any():
        wp[:, per] = np.unwrap(wp[:, per], period=2 * np.pi, axis=0)
    return wp


class _FreeCells:
    """Which cells the target's world calls Free: the planner's own cells first, any
    other classified (by the world's own check, centre or certified) when asked."""

    def __init__(self, target: SceneTarget, known: Sequence[Cell]) -> None:
        self._world = target.world
        self._free: dict[Cell, bool] = {}
        self.classified = 0
        if known:
            arr = np.unique(np.asarray(known, dtype=np.intp), axis=0)
            obs = self._world.is_obs_many(arr)
            self._free.update(
                (tuple(int(x) for x in c), not bool(o)) for c, o in zip(arr, obs, strict=True)
            )

    def all_free(self, cells: npt.NDArray[np.int64]) -> bool:
        keys = [tuple(int(x) for x in c) for c in cells]
        new = [k for k in dict.fromkeys(keys) if k not in self._free]
        if new:
            obs = self._world.is_obs_many(np.asarray(new, dtype=np.intp))
            self.classified += len(new)
            self._free.update((k, not bool(o)) for k, o in zip(new, obs, strict=True))
        return all(self._free[k] for k in keys)


def _wrap(q: FloatArray, grid: JointGrid) -> FloatArray:
    return wrap_periodic(q, np.asarray(grid.ranges, dtype=np.float64)[:, 0], grid.periodic)


def _length_cells(wp: FloatArray, size: FloatArray) -> float:
    if len(wp) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(wp, axis=0) / size, axis=1).sum())


# -- limits and timing ---------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Limits:
    """Joint limits of a trajectory, per planned joint.

    Attributes:
      vmax_rad_s: (m,) float, speed limits [rad/s].
      amax_rad_s2: (m,) float, acceleration limits [rad/s^2].
      torque_nm: (m, 2) float, [low, high] generalized force limits [N m], or None
        where the model gives none (inf entries).
      sources: (m,) where each joint's torque limit comes from ("" for none).
    """

    vmax_rad_s: FloatArray
    amax_rad_s2: FloatArray
    torque_nm: FloatArray | None = None
    sources: tuple[str, ...] = ()

    @property
    def has_torque(self) -> bool:
        return self.torque_nm is not None and bool(np.isfinite(self.torque_nm).any())


InverseDynamics = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


@dataclasses.dataclass(frozen=True)
class TimedPath:
    """A polyline timed rest to rest at each waypoint.

    Attributes:
      waypoints_rad: (K, m) float [rad].
      knot_times: (K,) float, when each waypoint is reached [s].
      segments: K - 1 TOPP-RA trajectories, each of its segment's own time from 0.
    """

    waypoints_rad: FloatArray
    knot_times: FloatArray
    segments: tuple[object, ...]

    @property
    def duration(self) -> float:
        """[s]."""
        return float(self.knot_times[-1])

    def sample(self, times: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """q [rad], qd [rad/s], qdd [rad/s^2] at times [s], each (T, m); held at the ends."""
        t = np.clip(np.asarray(times, dtype=np.float64), 0.0, self.duration)
        m = self.waypoints_rad.shape[1]
        q = np.repeat(self.waypoints_rad[:1], len(t), axis=0)
        qd = np.zeros((len(t), m))
        qdd = np.zeros((len(t), m))
        if not self.segments:
            return q, qd, qdd
        k = np.clip(
            np.searchsorted(self.knot_times, t, side="right") - 1, 0, len(self.segments) - 1
        )
        for s, traj in enumerate(self.segments):
            sel = np.flatnonzero(k == s)
            if not sel.size:
                continue
            local = np.clip(t[sel] - self.knot_times[s], 0.0, self._seg_duration(s))
            for order, out in ((0, q), (1, qd), (2, qdd)):
                out[sel] = np.asarray(traj(local, order)).reshape(len(sel), m)  # type: ignore[operator]
        # At the end the arm rests (the last interval's deceleration is over).
        done = t >= self.duration
        q[done] = self.waypoints_rad[-1]
        qd[done] = 0.0
        qdd[done] = 0.0
        return q, qd, qdd

    def _seg_duration(self, s: int) -> float:
        return float(self.knot_times[s + 1] - self.knot_times[s])


def time_parameterize(
    waypoints_rad: npt.ArrayLike,
    limits: Limits,
    *,
    inverse_dynamics: InverseDynamics | None = None,
) -> TimedPath:
    """Time a polyline, rest to rest at each waypoint, with TOPP-RA.

    Args:
      waypoints_rad: (K, m) float [rad], K >= 1.
      limits: Velocity and acceleration limits and, with ``inverse_dynamics``,
        torque limits (:data:`TORQUE_SHARE` of them).
      inverse_dynamics: (q, qd, qdd) -> generalized forces of the planned joints
        [N m]; used for the torque limits where there are any.

    Raises:
      InvalidOption: TOPP-RA finds no timing (a torque limit too low to hold the
        arm against gravity somewhere on the path).
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    wp = np.asarray(waypoints_rad, dtype=np.float64)
    vlim = np.stack([-limits.vmax_rad_s, limits.vmax_rad_s], axis=1)
    alim = np.stack([-limits.amax_rad_s2, limits.amax_rad_s2], axis=1)
    cons: list[object] = [
        constraint.JointVelocityConstraint(vlim),
        constraint.JointAccelerationConstraint(
            alim, discretization_scheme=constraint.DiscretizationType.Interpolation
        ),
    ]
    if inverse_dynamics is not None and limits.has_torque and limits.torque_nm is not None:
        tau = np.where(np.isfinite(limits.torque_nm), limits.torque_nm * TORQUE_SHARE,
                       np.sign(limits.torque_nm) * 1e12)  # fmt: skip
        cons.append(constraint.JointTorqueConstraint(inverse_dynamics, tau, np.zeros(len(tau))))
    knots = [0.0]
    segments: list[object] = []
    for a, b in itertools.pairwise(wp):
        line = toppra.SimplePath(np.array([0.0, 1.0]), np.stack([a, b]), np.stack([b - a, b - a]))
        inst = algo.TOPPRA(cons, line, gridpoints=np.linspace(0.0, 1.0, GRIDPOINTS),
                           parametrizer="ParametrizeConstAccel")  # fmt: skip
        traj = inst.compute_trajectory(0.0, 0.0)
        if traj is None:
            raise InvalidOption(
                "no timing of the path meets the joint limits (a torque limit of the model "
                "cannot hold the arm somewhere on the path); raise forcerange/"
                "actuatorfrcrange in the MJCF"
            )
        segments.append(traj)
        knots.append(knots[-1] + float(traj.duration))
    return TimedPath(waypoints_rad=wp, knot_times=np.asarray(knots), segments=tuple(segments))
