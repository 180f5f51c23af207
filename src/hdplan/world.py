"""Worlds: what answers "is this cell of the digital map Obs?".

A world knows the true map; planners never read it directly. They ask a
:class:`hdplan.sensing.Sensor`, which caches every answer and counts each distinct
cell it asked about as one collision check.

Three protocols, each a capability a sensor asks for by ``isinstance``:

- :class:`World`: the shape and "which of these cells are Obs?" (all a planner needs);
- :class:`GridWorld`: also the whole grid at once, ``occupancy()`` (every world of
  this package: :class:`ArrayWorld`, :class:`hdplan.MujocoWorld`), which an eager
  sensor takes instead of asking cell by cell;
- :class:`TimedGridWorld`: a grid that takes time to classify and can stop at a
  deadline, ``occupancy_by(deadline)`` (:class:`hdplan.MujocoWorld`);
- :class:`UncheckedWorld`: also "which of these cells are Obs?" for cells its caller
  has already checked, ``is_obs_unchecked(cells)`` (:class:`hdplan.MujocoWorld`),
  which a sensor on flat cell ids takes: its cells come from in-grid ids, and a
  lazy planner asks about one or two cells a call, so the checks of
  ``is_obs_many`` would cost more than the cells' collision checks;
- :class:`CompiledWorld`: a check that compiled code calls itself,
  ``compiled_checker()`` (:class:`hdplan.MujocoWorld`: MuJoCo's collision check;
  :class:`ArrayWorld`: a lookup in its array; :mod:`hdplan.mujoco.native`), which the
  lazy A*, BF and HD-I loops take: they classify the cells they meet without coming
  back to Python.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidProblem

if TYPE_CHECKING:
    from hdplan.mujoco.native import CompiledChecker


@runtime_checkable
class World(Protocol):
    """The interface every world implements.

    Attributes:
      shape: Cells per axis, one entry per dimension (m >= 2).
    """

    @property
    def shape(self) -> tuple[int, ...]: ...

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        """Classify cells.

        Args:
          cells: (n, m) int, in-grid cell indices.

        Returns:
          (n,) bool, True where the cell is Obs.
        """
        ...


@runtime_checkable
class GridWorld(World, Protocol):
    """A world that can give its whole grid at once."""

    def occupancy(self) -> npt.NDArray[np.bool_]:
        """The whole grid, True = Obs, of shape ``self.shape``; read-only."""
        ...


@runtime_checkable
class TimedGridWorld(GridWorld, Protocol):
    """A grid world whose whole grid takes time to classify."""

    def occupancy_by(self, deadline: float | None) -> npt.NDArray[np.bool_]:
        """:meth:`occupancy`, stopping when ``time.perf_counter()`` passes ``deadline``.

        Raises:
          hdplan.errors.TimeLimitReached: The deadline passed first.
        """
        ...


@runtime_checkable
class UncheckedWorld(World, Protocol):
    """A world with a lean call for cells known to be valid."""

    def is_obs_unchecked(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        """:meth:`World.is_obs_many` without checking its argument.

        Args:
          cells: (n, m) intp, every cell in the grid (the caller checked them).

        Returns:
          (n,) bool, True where the cell is Obs.
        """
        ...


@runtime_checkable
class CompiledWorld(World, Protocol):
    """A world whose check compiled code can call itself."""

    def compiled_checker(self) -> CompiledChecker | None:
        """The check for compiled code (:class:`hdplan.mujoco.native.CompiledChecker`),
        or None where this world cannot offer one now."""
        ...

    def count_compiled(self, n: int) -> None:
        """Count n cells checked by compiled code through :meth:`compiled_checker`."""
        ...


class ArrayWorld:
    """A world backed by a boolean occupancy array (True = Obs).

    Args:
      occupancy: (n1, ..., nm) bool, m >= 2. 2-D maps are indexed [row, column]
        = [y, x]; voxel maps [x, y, z].
    """

    def __init__(self, occupancy: npt.ArrayLike) -> None:
        occ = np.asarray(occupancy)
        if occ.dtype != np.bool_:
            raise InvalidProblem(
                f"occupancy must be a boolean array (True = Obs), got dtype {occ.dtype}; "
                "convert it with `occupancy.astype(bool)` or `occupancy > 0`"
            )
        if occ.ndim < 2:
            raise InvalidProblem(
                f"occupancy must have at least 2 dimensions, got shape {occ.shape}"
            )
        if min(occ.shape) < 1:
            raise InvalidProblem(f"occupancy has an empty axis: shape {occ.shape}")
        self._occ: npt.NDArray[np.bool_] = occ
        self._checker: CompiledChecker | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self._occ.shape)

    def occupancy(self) -> npt.NDArray[np.bool_]:
        """The map, True = Obs (a read-only view of the array given)."""
        view = self._occ.view()
        view.flags.writeable = False
        return view

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        cells = np.asarray(cells, dtype=np.intp).reshape(-1, self._occ.ndim)
        return np.asarray(self._occ[tuple(cells.T)], dtype=bool)

    def compiled_checker(self) -> CompiledChecker:
        """The lookup of this world's cells for compiled code (the
        :class:`CompiledWorld` protocol): the lazy loops read the array themselves,
        each cell one check, in the order they would ask :meth:`is_obs_many`. A
        C-contiguous array is read in place; any other is copied once."""
        if self._checker is None:
            from hdplan.mujoco.native import array_checker  # numba: only when planning

            self._checker = array_checker(self._occ)
        return self._checker

    def count_compiled(self, n: int) -> None:
        """Nothing to count: an array world keeps no statistics (the sensor counts)."""

    def __getstate__(self) -> dict[str, object]:
        return {**self.__dict__, "_checker": None}  # rebuilt by the copy when asked

    def __repr__(self) -> str:
        return f"ArrayWorld(shape={self.shape}, obs={int(self._occ.sum())})"
