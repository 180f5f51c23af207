"""The robot's knowledge of the map, learnt only by sensing.

A :class:`Sensor` stands between a planner and a :class:`hdplan.World`. It caches
every answer, so a cell is never checked twice, and counts the distinct in-grid
cells it asked about: each is one collision check. Cells outside the grid are Obs
(algorithms.md, section 1) and cost nothing. The store is a dict, so memory grows
with what was sensed, never with the grid: a 6-D grid of 64 cells per axis plans
lazily in a few megabytes.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from hdplan.errors import InvalidProblem
from hdplan.grid import Cell, box_cells, in_grid
from hdplan.world import World


class Sensor:
    """Cached, counted access to a world's cells.

    Args:
      world: The world that knows the true map.
      eager: Classify every cell before planning (model-based planners on a known
        map). Every cell then counts as a check.
    """

    def __init__(self, world: World, *, eager: bool = False) -> None:
        self.world = world
        self.shape: tuple[int, ...] = tuple(int(n) for n in world.shape)
        self.ndim = len(self.shape)
        self._obs: dict[Cell, bool] = {}
        self._dense: np.ndarray | None = None
        self.eager = eager
        if eager:
            self._dense = _classify_all(world, self.shape)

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

    def known(self, cell: Cell) -> bool | None:
        """The cached state of a cell (True = Obs), or None if never sensed."""
        if not in_grid(cell, self.shape):
            return True
        if self._dense is not None:
            return bool(self._dense[cell])
        return self._obs.get(cell)

    # -- sensing -------------------------------------------------------------------

    def is_obs(self, cell: Cell) -> bool:
        """Whether a cell is Obs, sensing it if it is not known yet."""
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


def _classify_all(world: World, shape: tuple[int, ...]) -> np.ndarray:
    """The whole grid, True = Obs, from ``world.occupancy()`` or cell by cell."""
    occupancy = getattr(world, "occupancy", None)
    grid = occupancy() if callable(occupancy) else occupancy
    if grid is None:
        idx = np.indices(shape).reshape(len(shape), -1).T
        grid = world.is_obs_many(idx).reshape(shape)
    arr = np.asarray(grid, dtype=bool)
    if arr.shape != shape:
        raise InvalidProblem(f"world.occupancy() has shape {arr.shape}, expected {shape}")
    return arr
