"""The digital map's grid over joint space: cells <-> joint values.

A :class:`JointGrid` is m joint ranges [rad] cut into 2**l cells per axis
(docs/design.md, section 1). Cell k of an axis covers
[θmin + k·Δ, θmin + (k + 1)·Δ), Δ = (θmax - θmin) / 2**l, and its centre, the
configuration the planners stand for it, is θ = θmin + (k + 0.5)·Δ
(:func:`cell_centres`, the one place that formula is written). A value on the
upper limit belongs to the last cell.

An axis may be circular (a continuous joint, range one turn): its values are
taken modulo 2 pi into [θmin, θmin + 2 pi) before they are cut into cells
(:func:`wrap_periodic`), and a step along it goes the short way round
(:func:`circular_steps`). Straight joint-space motions are sampled densely by
:func:`dense_samples` (the one-cell check, the shortcut, the peers' re-check).

The grid knows nothing of MuJoCo or of scenes: a :class:`hdplan.Scene` hands one
out (``scene.grid(l)``) to the world, the targets and the renderer.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from functools import cached_property

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, InvalidProblem

Cell = tuple[int, ...]
RealArray = npt.NDArray[np.float64]

# The finest grid, l = 30: a cell index k < 2**30 and its centre's k + 0.5 stay
# exact in int64 and float64 arithmetic, and no machine holds a finer eager grid.
MAX_RESOLUTION = 30

# A joint value this close outside its range [rad] is on the boundary, not outside
# (an MJCF range written as 3.14159265 must still admit 180 degrees).
RANGE_TOL = 1e-6


def check_resolution(resolution: int) -> int:
    """The resolution l as an int, checked to be in [1, MAX_RESOLUTION].

    Raises:
      InvalidOption: Not an int, or out of range.
    """
    if isinstance(resolution, bool) or not isinstance(resolution, int | np.integer):
        raise InvalidOption(
            f"resolution must be an int (cells per axis = 2**l), got {resolution!r}"
        )
    r = int(resolution)
    if not 1 <= r <= MAX_RESOLUTION:
        raise InvalidOption(
            f"resolution must be in [1, {MAX_RESOLUTION}] (cells per axis = 2**l), got {r}"
        )
    return r


def cell_centres(lows: RealArray, cell_size: RealArray, cells: npt.ArrayLike) -> RealArray:
    """θ = θmin + (k + 0.5)·Δ for each cell, unchecked (the callers check the cells).

    Args:
      lows: (m,) float, θmin of each axis [rad].
      cell_size: (m,) float, Δ of each axis [rad].
      cells: (n, m) int.

    Returns:
      (n, m) float [rad].
    """
    return np.asarray(lows + (np.asarray(cells) + 0.5) * cell_size, dtype=np.float64)


def wrap_periodic(q_rad: RealArray, lows: RealArray, periodic: Sequence[bool]) -> RealArray:
    """A copy of (m,) or (n, m) joint values with each circular axis brought into
    [low, low + 2 pi)."""
    q = np.array(q_rad, dtype=np.float64)
    per = np.asarray(periodic, dtype=bool)
    if per.any():
        lo = lows[per]
        q[..., per] = lo + np.mod(q[..., per] - lo, 2 * math.pi)
    return q


def circular_steps(dq_rad: npt.ArrayLike, periodic: Sequence[bool]) -> RealArray:
    """Joint-space steps with each circular axis's step taken the short way, in [-pi, pi).

    Args:
      dq_rad: (k, m) float, differences between consecutive waypoints [rad].
      periodic: (m,) bool, True for each circular axis; () for none.
    """
    dq = np.array(dq_rad, dtype=np.float64)
    per = np.asarray(periodic, dtype=bool)
    if per.any():
        dq[:, per] = np.mod(dq[:, per] + math.pi, 2 * math.pi) - math.pi
    return dq


def dense_samples(
    path_rad: npt.ArrayLike, step_rad: npt.ArrayLike, periodic: Sequence[bool] = ()
) -> RealArray:
    """Samples of a joint-space path no farther apart than ``step_rad`` on any axis.

    Args:
      path_rad: (k, m) float, waypoints joined by straight motions [rad], k >= 1.
      step_rad: (m,) float > 0, the largest step on each axis [rad].
      periodic: (m,) bool, True for each circular axis, whose motions go the short
        way round (samples past the seam are not wrapped back); () for none.

    Returns:
      (n, m) float: every waypoint, and evenly spaced points on each motion.
    """
    q = np.asarray(path_rad, dtype=np.float64)
    step = np.asarray(step_rad, dtype=np.float64)
    steps = circular_steps(np.diff(q, axis=0), periodic)
    parts = []
    for a, d in zip(q[:-1], steps, strict=True):
        k = max(1, math.ceil(float(np.max(np.abs(d) / step))))
        t = np.arange(k, dtype=np.float64)[:, None] / k
        parts.append(a + t * d)
    parts.append(q[-1:])
    return np.concatenate(parts, axis=0)


@dataclasses.dataclass(frozen=True)
class JointGrid:
    """m joint ranges cut into 2**l cells per axis.

    Args:
      ranges_rad: (m, 2) float, [low, high] of each axis [rad], low < high, m >= 1.
      resolution: l in [1, :data:`MAX_RESOLUTION`]; each axis has 2**l cells.
      periodic: (m,) bool, True for each circular axis; () for none.

    Attributes:
      ranges_rad: The ranges, as a tuple of (low, high) pairs [rad].
      resolution: l.
      periodic: (m,) bool.

    Raises:
      InvalidOption: A bad resolution, ranges or periodic flags.
    """

    ranges_rad: tuple[tuple[float, float], ...]
    resolution: int
    periodic: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "resolution", check_resolution(self.resolution))
        arr = np.asarray(self.ranges_rad, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
            raise InvalidOption(
                f"ranges_rad must be (m, 2) [rad], one (low, high) per axis, got shape {arr.shape}"
            )
        if not (np.all(np.isfinite(arr)) and np.all(arr[:, 0] < arr[:, 1])):
            raise InvalidOption(
                f"ranges_rad must be finite with low < high on every axis, got {arr.tolist()}"
            )
        object.__setattr__(self, "ranges_rad", tuple((float(lo), float(hi)) for lo, hi in arr))
        per = tuple(bool(p) for p in self.periodic) or (False,) * len(arr)
        if len(per) != len(arr):
            raise InvalidOption(
                f"periodic must have one flag per axis ({len(arr)}), got {len(per)}"
            )
        object.__setattr__(self, "periodic", per)

    # -- the grid ----------------------------------------------------------------------

    @property
    def ndim(self) -> int:
        """Number of axes m."""
        return len(self.ranges_rad)

    @property
    def cells_per_axis(self) -> int:
        """2**l."""
        return 1 << self.resolution

    @property
    def shape(self) -> tuple[int, ...]:
        """(2**l,) * m."""
        return (self.cells_per_axis,) * self.ndim

    @cached_property
    def ranges(self) -> RealArray:
        """(m, 2) float, the ranges [rad], read-only."""
        out = np.array(self.ranges_rad, dtype=np.float64)
        out.flags.writeable = False
        return out

    @cached_property
    def cell_size(self) -> RealArray:
        """(m,) float, Δ of each axis [rad], read-only."""
        r = self.ranges
        out = np.asarray((r[:, 1] - r[:, 0]) / self.cells_per_axis, dtype=np.float64)
        out.flags.writeable = False
        return out

    # -- cells <-> configurations ------------------------------------------------------

    def centres(self, cells: npt.ArrayLike) -> RealArray:
        """The configurations at cells' centres.

        Args:
          cells: (n, m) int, in-grid indices.

        Returns:
          (n, m) float [rad].

        Raises:
          ValueError: Wrong shape, or a cell outside the grid.
        """
        c = np.asarray(cells)
        if c.ndim != 2 or c.shape[1] != self.ndim:
            raise ValueError(f"cells must be (n, {self.ndim}) int, got shape {c.shape}")
        n = self.cells_per_axis
        if c.size and (c.min() < 0 or c.max() >= n):
            raise ValueError(
                f"cells must be in the grid, 0 <= index < {n} at resolution {self.resolution}"
            )
        return cell_centres(self.ranges[:, 0], self.cell_size, c)

    def centre(self, cell: Sequence[int]) -> RealArray:
        """The configuration at one cell's centre, (m,) float [rad]."""
        return self.centres(np.asarray(cell, dtype=np.intp).reshape(1, -1))[0]

    def wrap(self, q_rad: npt.ArrayLike) -> RealArray:
        """(m,) joint values [rad] with each circular axis brought into its range."""
        return wrap_periodic(np.asarray(q_rad, dtype=np.float64), self.ranges[:, 0], self.periodic)

    def cell(self, q_rad: npt.ArrayLike) -> Cell:
        """The cell that contains a configuration (circular axes wrapped first).

        Args:
          q_rad: (m,) float [rad].

        Raises:
          InvalidProblem: Wrong shape, not finite, or a value outside its axis's range
            (by more than :data:`RANGE_TOL`).
        """
        q = np.asarray(q_rad, dtype=np.float64)
        if q.shape != (self.ndim,) or not np.all(np.isfinite(q)):
            raise InvalidProblem(
                f"a configuration is ({self.ndim},) finite float [rad], got {q.tolist()}"
            )
        q = self.wrap(q)
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        line = ~np.asarray(self.periodic, dtype=bool)
        if np.any(line & ((q < lo - RANGE_TOL) | (q > hi + RANGE_TOL))):
            raise InvalidProblem(
                f"configuration {q.tolist()} [rad] is outside the grid's ranges "
                f"{self.ranges.tolist()} [rad]"
            )
        n = self.cells_per_axis
        k = np.floor((q - lo) / self.cell_size).astype(np.int64)
        return tuple(int(x) for x in np.clip(k, 0, n - 1))
