"""The robot's knowledge of the map, learnt only by sensing.

A :class:`Sensor` stands between a planner and a :class:`hdplan.World`. It caches
every answer, so a cell is never checked twice, and counts the distinct in-grid
cells it asked about: each is one collision check. Cells outside the grid are Obs
(algorithms.md, section 1) and cost nothing. The store is a dict, so memory grows
with what was sensed, never with the grid: a 6-D grid of 64 cells per axis plans
lazily in a few megabytes.

On a circular axis (``periods``, see :mod:`hdplan.grid`) the sensor brings every
cell it is asked about back into the grid modulo the axis's size before looking
it up, so a cell one step past the seam is the cell on the other side of it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable

import numpy as np

from hdplan.errors import InvalidOption, InvalidProblem, TimeLimitReached
from hdplan.grid import Cell, Periods, box_cells, in_grid, make_periods, wrap
from hdplan.world import GridWorld, TimedGridWorld, World


class Sensor:
    """Cached, counted access to a world's cells.

    Args:
      world: The world that knows the true map.
      eager: Classify every cell before planning (model-based planners on a known
        map). Every cell then counts as a check.
      deadline: Eager: a ``time.perf_counter()`` value at which to stop
        classifying (raises :class:`hdplan.errors.TimeLimitReached`).
      periodic: One bool per axis, True where the axis is circular; () for none.

    Attributes:
      periods: The circular axes as :mod:`hdplan.grid` takes them (() for none).
    """

    def __init__(
        self,
        world: World,
        *,
        eager: bool = False,
        deadline: float | None = None,
        periodic: tuple[bool, ...] = (),
    ) -> None:
        self.world = world
        self.shape: tuple[int, ...] = tuple(int(n) for n in world.shape)
        self.ndim = len(self.shape)
        self.periods: Periods = make_periods(self.shape, periodic)
        self._obs: dict[Cell, bool] = {}
        self._dense: np.ndarray | None = None
        self.eager = eager
        if eager:
            self._dense = _classify_all(world, self.shape, deadline)

    # -- knowledge -----------------------------------------------------------------

    @property
    def checks(self) -> int:
        """Number of distinct in-grid cells classified (one collision check each)."""
        if self._dense is not None:
            return int(self._dense.size)
        return len(self._obs)

    @property
    def occupancy(self) -> np.ndarray | None:
        """The whole grid (True = Obs) when the sensor is eager, else None. Read-only view."""
        if self._dense is None:
            return None
        view = self._dense.view()
        view.flags.writeable = False
        return view

    @property
    def sensed(self) -> tuple[Cell, ...]:
        """Every classified cell, in the order it was first sensed."""
        return tuple(self._obs)

    def known_free_cells(self) -> np.ndarray:
        """(n, m) int: every cell known to be Free (sensed, or the whole map if eager)."""
        if self._dense is not None:
            return np.argwhere(~self._dense).astype(np.int64)
        free = [c for c, v in self._obs.items() if not v]
        return np.asarray(free, dtype=np.int64).reshape(len(free), self.ndim)

    def known(self, cell: Cell) -> bool | None:
        """The cached state of a cell (True = Obs), or None if never sensed."""
        if self.periods:
            cell = wrap(cell, self.periods)
        if not in_grid(cell, self.shape):
            return True
        if self._dense is not None:
            return bool(self._dense[cell])
        return self._obs.get(cell)

    # -- sensing -------------------------------------------------------------------

    def is_obs(self, cell: Cell) -> bool:
        """Whether a cell is Obs, sensing it if it is not known yet."""
        if self.periods:
            cell = wrap(cell, self.periods)
        v = self._obs.get(cell)
        if v is not None:
            return v
        if not in_grid(cell, self.shape):
            return True
        if self._dense is not None:
            v = bool(self._dense[cell])
            self._obs[cell] = v
            return v
        v = bool(self.world.is_obs_many(np.asarray([cell], dtype=np.intp))[0])
        self._obs[cell] = v
        return v

    def is_free(self, cell: Cell) -> bool:
        """Whether a cell is Free, sensing it if it is not known yet."""
        return not self.is_obs(cell)

    def sense(self, cells: Iterable[Cell]) -> None:
        """Sense every unknown in-grid cell of ``cells`` in one call to the world.

        Worlds that check collisions in batches (MuJoCo) are much faster this way.
        """
        if self._dense is not None:
            return
        if self.periods:
            cells = (wrap(c, self.periods) for c in cells)
        todo = [c for c in dict.fromkeys(cells) if c not in self._obs and in_grid(c, self.shape)]
        if not todo:
            return
        answers = self.world.is_obs_many(np.asarray(todo, dtype=np.intp))
        for c, v in zip(todo, answers.tolist(), strict=True):
            self._obs[c] = bool(v)

    def can_move(self, a: Cell, b: Cell, corner_cutting: bool) -> bool:
        """Whether the robot may step from cell a to its neighbour b.

        Args:
          corner_cutting: True: b need only be Free (the paper's digital map).
            False: every cell of the box spanned by a and b must be Free (Moving AI).
        """
        if self.is_obs(b):
            return False
        if corner_cutting:
            return True
        return not any(self.is_obs(c) for c in box_cells(a, b))


def _classify_all(world: World, shape: tuple[int, ...], deadline: float | None) -> np.ndarray:
    """The whole grid, True = Obs, from the world's ``occupancy`` or cell by cell.

    Raises:
      InvalidOption: The grid would take more than a quarter of physical memory.
      TimeLimitReached: The deadline passed first.
    """
    if isinstance(world, TimedGridWorld):
        grid = world.occupancy_by(deadline)
    elif isinstance(world, GridWorld):
        grid = world.occupancy()
    else:
        grid = _classify_cells(world, shape, deadline)
    arr = np.asarray(grid, dtype=bool)
    if arr.shape != shape:
        raise InvalidProblem(f"world.occupancy() has shape {arr.shape}, expected {shape}")
    return arr


_CHUNK = 1 << 16  # cells classified per call when a world has no occupancy()


def _classify_cells(world: World, shape: tuple[int, ...], deadline: float | None) -> np.ndarray:
    from hdplan.mujoco_world import MEMORY_SHARE, physical_memory

    n = math.prod(shape)
    phys = physical_memory()
    if phys is not None and n > MEMORY_SHARE * phys:
        raise InvalidOption(
            f"eager sensing needs the whole grid of {n:,} cells (shape {shape}), more than "
            f"{MEMORY_SHARE:.0%} of this machine's memory; plan lazily (eager=False)"
        )
    flat = np.empty(n, dtype=bool)
    for lo in range(0, n, _CHUNK):
        hi = min(n, lo + _CHUNK)
        idx = np.stack(np.unravel_index(np.arange(lo, hi), shape), axis=1)
        flat[lo:hi] = world.is_obs_many(idx)
        if deadline is not None and hi < n and time.perf_counter() > deadline:
            raise TimeLimitReached(f"classified {hi:,} of {n:,} cells")
    return flat.reshape(shape)
