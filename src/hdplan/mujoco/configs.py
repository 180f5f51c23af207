"""A scene's configurations: the planning joints' space, and the checks of a start or goal.

A :class:`JointSpace` is what the planning joints make of a scene, without MuJoCo:
their names, ranges [rad] and circles (continuous joints), the grids over them
(:meth:`JointSpace.grid`, made once per resolution, docs/design.md section 1), and
the door every configuration passes (:meth:`JointSpace.as_config`,
:meth:`JointSpace.check_range`). The functions below check a start or goal as the
planners will use it, on the scene's :class:`hdplan.mujoco.collision.CollisionModel`:
in range and collision free (:func:`check_free`), its cell's centre too
(:func:`free_cell`), and the motion no planner checks when start and goal share a
cell (:func:`check_one_cell`). :class:`hdplan.Scene` hands its methods of the same
names to them.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidProblem
from hdplan.grid import Cell
from hdplan.jointgrid import (
    MAX_RESOLUTION,
    RANGE_TOL,
    JointGrid,
    check_resolution,
    dense_samples,
    wrap_periodic,
)
from hdplan.mujoco.certify import exclude_hint
from hdplan.mujoco.collision import CollisionModel
from hdplan.mujoco.joints import wrap_deg

__all__ = ["JointSpace", "check_free", "check_one_cell", "free_cell"]

# Start and goal in one cell (check_one_cell): their motion is sampled at most this
# far apart on every axis [rad], with at most this many samples.
ONE_CELL_STEP_RAD = math.radians(0.25)
MAX_ONE_CELL_SAMPLES = 1_000_000

RealArray = npt.NDArray[np.float64]


class JointSpace:
    """The planning joints' configuration space: names, ranges, circles, grids.

    Args:
      joint_names: (m,) the planning joints, in order.
      ranges: (m, 2) float, [low, high] of each [rad].
      periodic: (m,) bool, True for each continuous (circular) joint.
      where: The scene as messages name it (``"scene 'arm' (path)"``).
    """

    def __init__(
        self,
        joint_names: tuple[str, ...],
        ranges: RealArray,
        periodic: tuple[bool, ...],
        where: str,
    ) -> None:
        self.joint_names = joint_names
        self.ranges = ranges
        self.periodic = periodic
        self.where = where
        self._grids: dict[int, JointGrid] = {}

    @property
    def ndim(self) -> int:
        """Number of planning joints m."""
        return len(self.joint_names)

    def grid(self, resolution: int) -> JointGrid:
        """The grid over the planning joints' ranges at a resolution (made once per l).

        Args:
          resolution: l; each axis has 2**l cells.

        Raises:
          InvalidOption: resolution is not an int in [1, MAX_RESOLUTION].
        """
        r = check_resolution(resolution)
        grid = self._grids.get(r)
        if grid is None:
            grid = JointGrid(tuple(map(tuple, self.ranges)), r, self.periodic)
            self._grids[r] = grid
        return grid

    def cell(self, q_rad: npt.ArrayLike, resolution: int, *, what: str = "configuration") -> Cell:
        """The cell that contains a configuration (``grid(l).cell``, range checked here).

        A value on the upper range limit belongs to the last cell.

        Args:
          q_rad: (m,) float, planning joint values [rad].
          resolution: l; each axis has 2**l cells.
          what: What the configuration is, for the error message.

        Raises:
          InvalidProblem: A value is outside its joint's range.
        """
        q = self.as_config(q_rad)
        self.check_range(self.wrap_config(q), what=what)
        return self.grid(resolution).cell(q)

    def wrap_config(self, q_rad: npt.ArrayLike) -> RealArray:
        """A configuration with each continuous joint's value brought into its range.

        Args:
          q_rad: (m,) float [rad].

        Returns:
          (m,) float [rad]: on circular axes lo + ((q - lo) mod 2 pi); others as given.
        """
        return wrap_periodic(self.as_config(q_rad), self.ranges[:, 0], self.periodic)

    def display_deg(self, q_rad: npt.ArrayLike) -> RealArray:
        """Joint values in degrees for people: continuous joints in (-180, 180].

        Args:
          q_rad: (..., m) float [rad].
        """
        deg = np.degrees(np.asarray(q_rad, dtype=np.float64))
        per = np.asarray(self.periodic, dtype=bool)
        if per.any():
            deg = deg.copy()
            deg[..., per] = wrap_deg(deg[..., per])
        return np.asarray(deg, dtype=np.float64)

    def check_range(self, q_rad: npt.ArrayLike, *, what: str = "configuration") -> None:
        """Raise unless every value is within its joint's range.

        Raises:
          InvalidProblem: Naming the joint, the value and the range, in degrees.
        """
        q = self.as_config(q_rad)
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        outside = (q < lo - RANGE_TOL) | (q > hi + RANGE_TOL)
        bad = np.flatnonzero(outside & ~np.asarray(self.periodic, dtype=bool))
        if bad.size:
            parts = [
                f"{self.joint_names[i]} = {math.degrees(q[i]):.2f} deg not in "
                f"[{math.degrees(lo[i]):.2f}, {math.degrees(hi[i]):.2f}] deg"
                for i in bad
            ]
            raise InvalidProblem(
                f"{what} is outside the joint range of {self.where}: "
                + "; ".join(parts)
                + ". Choose values inside the ranges, or widen them (range= in the MJCF)"
            )

    def as_config(self, q_rad: npt.ArrayLike) -> RealArray:
        """(m,) float64 [rad], finite, one value per planning joint, or InvalidProblem."""
        try:
            q = np.asarray(q_rad, dtype=np.float64)
        except (TypeError, ValueError):
            q = None
        if q is None or q.shape != (self.ndim,):
            got = "a non-number" if q is None else f"shape {q.shape}"
            raise InvalidProblem(
                f"a configuration is ({self.ndim},) float [rad], one value per planning "
                f"joint {self.joint_names}, got {got}"
            )
        if not np.all(np.isfinite(q)):
            raise InvalidProblem(
                f"a configuration must be finite [rad], got {q.tolist()} (NaN or infinite "
                f"values for joints {self.joint_names})"
            )
        return q


def check_free(
    space: JointSpace,
    collision: CollisionModel,
    q_rad: npt.ArrayLike,
    *,
    what: str = "start",
    hint: str | None = None,
) -> None:
    """Raise unless a configuration is within range and collision free
    (:meth:`hdplan.Scene.check_free`).

    Raises:
      InvalidProblem: Naming the colliding geoms (or the joint range in degrees).
    """
    q = space.as_config(q_rad)
    space.check_range(q, what=what)
    pairs = collision.colliding_geoms(q)
    if pairs:
        listing = ", ".join(f"{a} with {b}" for a, b in pairs)
        deg = ", ".join(f"{v:.2f}" for v in np.rad2deg(q))
        always = collision.always_colliding(q)
        fix = (
            " ".join(
                f"{collision.body_name(a)} and {collision.body_name(b)} collide at every "
                f"configuration tried (bodies that touch where they are joined, "
                f"MuJoCo's parent filter does not apply: {collision.filter_note(a, b)}); "
                f"add {exclude_hint(collision.body_name(a), collision.body_name(b))} to the MJCF."
                for a, b in always
            )
            + " "
            if always
            else ""
        )
        raise InvalidProblem(
            f"{what} ({deg} deg) is in collision in {space.where}: {listing}. "
            + fix
            + (hint or "Choose a collision-free configuration or move the obstacle")
            + (f" (margin {collision.margin} m)" if collision.margin else "")
        )


def free_cell(
    space: JointSpace,
    collision: CollisionModel,
    q_rad: npt.ArrayLike,
    grid: JointGrid | int,
    *,
    what: str = "start",
) -> Cell:
    """The cell of a configuration [rad], both it and the cell's centre checked Free
    (:meth:`hdplan.Scene.free_cell`).

    Args:
      q_rad: (m,) float [rad].
      grid: The grid (``space.grid(l)``), or its resolution l.
      what: What the configuration is, for error messages.

    Raises:
      InvalidProblem: Either collides (the message names the geoms).
    """
    if not isinstance(grid, JointGrid):
        grid = space.grid(grid)
    q = space.as_config(q_rad)
    check_free(space, collision, q, what=what)
    cell = space.cell(q, grid.resolution, what=what)
    centre = grid.centre(cell)
    check_free(
        space,
        collision,
        centre,
        what=f"the centre of the {what}'s cell {cell} at resolution {grid.resolution}",
        hint="choose another resolution or a configuration further from obstacles",
    )
    return cell


def check_one_cell(
    space: JointSpace,
    collision: CollisionModel,
    q_start_rad: npt.ArrayLike,
    q_goal_rad: npt.ArrayLike,
    grid: JointGrid | int,
) -> str | None:
    """When start and goal lie in one cell, check the motion no planner checks
    (:meth:`hdplan.Scene.check_one_cell`).

    A planner given one cell as start and goal succeeds at once (P = 0) without a
    single check. So the arm's own motion is checked here, with plain MuJoCo at
    dense samples (at most :data:`ONE_CELL_STEP_RAD` and a quarter cell apart on
    every axis): start -> goal, and start -> the cell's centre -> goal.

    Returns:
      None when the two lie in different cells; else a note for the user that
      the motion was checked (and is collision free).

    Raises:
      InvalidProblem: The motion collides, or it is too long to sample densely
        (more than :data:`MAX_ONE_CELL_SAMPLES` samples); the message names a
        finer resolution that puts the two in different cells.
    """
    if not isinstance(grid, JointGrid):
        grid = space.grid(grid)
    qs, qg = space.as_config(q_start_rad), space.as_config(q_goal_rad)
    cell = grid.cell(qs)
    if cell != grid.cell(qg):
        return None
    res = grid.resolution
    finer = next(
        (k for k in range(res + 1, MAX_RESOLUTION + 1)
         if space.grid(k).cell(qs) != space.grid(k).cell(qg)),
        None,
    )  # fmt: skip
    fix = (
        f"choose a finer --resolution (-l {finer} puts them in different cells)"
        if finer is not None
        else "start and goal are the same configuration: choose another goal"
    )
    where = f"start and goal lie in one cell {cell} at resolution {res}"
    step = np.minimum(0.25 * grid.cell_size, ONE_CELL_STEP_RAD)
    span = np.abs(np.stack([qg - qs, grid.centre(cell) - qs, qg - grid.centre(cell)]))
    if float(np.max(span / step)) * 2 > MAX_ONE_CELL_SAMPLES:
        raise InvalidProblem(f"{where}, too far apart to check their motion densely; {fix}")
    paths = {
        "the arm's straight motion between them": [qs, qg],
        "the motion from the start through the cell's centre to the goal": [
            qs, grid.centre(cell), qg,
        ],
    }  # fmt: skip
    n = 0
    for what, path in paths.items():
        samples = dense_samples(path, step, space.periodic)
        n += len(samples)
        hits = collision.in_collision_unchecked(samples)
        if hits.any():
            pair = collision.colliding_geoms(samples[int(np.argmax(hits))])
            geoms = f" ({pair[0][0]} and {pair[0][1]} touch)" if pair else ""
            raise InvalidProblem(f"{where}, and {what} collides{geoms}; {fix}")
    return (
        f"{where}: the planners have nothing to plan (P = 0); the arm's motion "
        f"between them was checked at {n} samples with MuJoCo and is "
        "collision free"
    )
