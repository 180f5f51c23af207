"""The robot's knowledge of the map, learnt only by sensing.

A :class:`Sensor` stands between a planner and a :class:`hdplan.World`. It caches
every answer, so a cell is never checked twice, and counts the distinct in-grid
cells it asked about: each is one collision check. Cells outside the grid are Obs
(docs/design.md, section 1) and cost nothing. What it knows grows with what was
sensed, never with the grid: a dict of tuples for the planners that ask cell by
cell, or, once a planner on flat cell ids takes it (:meth:`Sensor.flat_store`, HD-I),
a :class:`hdplan.cellstore.CellStore` of about 20 bytes per cell.

On a circular axis (``periods``, see :mod:`hdplan.grid`) the sensor brings every
cell it is asked about back into the grid modulo the axis's size before looking
it up, so a cell one step past the seam is the cell on the other side of it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from hdplan import cellstore
from hdplan.batching import MEMORY_SHARE, physical_memory
from hdplan.cellstore import FREE, OBS, OUTSIDE, UNKNOWN, CellStore, flat_ids_fit
from hdplan.errors import InvalidOption, InvalidProblem, TimeLimitReached
from hdplan.grid import Cell, Periods, box_cells, in_grid, make_periods, wrap
from hdplan.world import CompiledWorld, GridWorld, TimedGridWorld, UncheckedWorld, World

if TYPE_CHECKING:
    from hdplan.mujoco.native import CompiledChecker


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
      store: The compact store of what is known, once :meth:`flat_store` made it
        (None before).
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
        # What is known: a dict of tuples (the planners that ask cell by cell), until a
        # planner on flat ids takes the compact store (flat_store(), hdplan.cellstore).
        self.store: CellStore | None = None
        self._obs: dict[Cell, bool] = {}
        # The cells of the last sense() call and their states: the next can_move()
        # calls of a planner's expansion ask about these.
        self._recent: dict[Cell, bool] = {}
        self._shape_ids = np.asarray(self.shape, dtype=np.int64)
        self._strides = np.asarray(
            [math.prod(self.shape[k + 1 :]) for k in range(self.ndim)], dtype=np.int64
        )
        self._checks = 0
        # The flat path's cells come from in-grid ids: a world may skip checking them.
        self._ask_unchecked = (
            world.is_obs_unchecked if isinstance(world, UncheckedWorld) else world.is_obs_many
        )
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
        if self.store is not None:
            return self._checks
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
        if self.store is None:
            return tuple(self._obs)
        keys = self.store.keys[: len(self.store)][self.store.known_mask()]
        return tuple(map(tuple, self.cells_of(keys).tolist()))

    def known_free_cells(self) -> np.ndarray:
        """(n, m) int: every cell known to be Free (sensed, or the whole map if eager)."""
        if self._dense is not None:
            return np.argwhere(~self._dense).astype(np.int64)
        if self.store is not None:
            n = len(self.store)
            return self.cells_of(self.store.keys[:n][self.store.states[:n] == FREE])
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
        if self.store is None:
            return self._obs.get(cell)
        state = self.store.state(self.flat_id(cell))
        return None if state == UNKNOWN else state == OBS

    # -- flat ids (hdplan.cellstore) -----------------------------------------------

    @property
    def can_go_flat(self) -> bool:
        """Whether :meth:`flat_store` can switch this sensor to flat ids (lazy, and
        every cell's id fits in int64)."""
        return self.store is not None or (self._dense is None and flat_ids_fit(self.shape))

    def flat_store(self) -> CellStore:
        """The compact store of what is known, keyed by flat ids; the first call moves
        what the dict knows into it (in order) and keeps it there from then on.

        Planners that work on flat ids (HD-I) take it; tuple queries keep working
        (through :attr:`store`), cell by cell slower than the dict, in 20-35 bytes per
        cell instead of 200-300.

        Raises:
          ValueError: The sensor is eager or the grid has 2^62 cells or more
            (:attr:`can_go_flat` is False).
        """
        if self.store is not None:
            return self.store
        if not self.can_go_flat:
            raise ValueError("flat ids need a lazy sensor on a grid of fewer than 2^62 cells")
        store = CellStore(2 * len(self._obs))
        if self._obs:
            ids = self.flat_ids(np.asarray(list(self._obs), dtype=np.int64))
            store.fill(store.reserve(ids), np.fromiter(self._obs.values(), bool, len(ids)))
        self._checks = len(self._obs)
        self._obs = {}
        self.store = store
        return store

    def flat_id(self, cell: Cell) -> int:
        """The cell's id (C order), or -1 (OUTSIDE) for a cell outside the grid."""
        key = 0
        for x, n in zip(cell, self.shape, strict=True):
            if not 0 <= x < n:
                return OUTSIDE
            key = key * n + x
        return key

    def flat_ids(self, cells: np.ndarray) -> np.ndarray:
        """(n,) int64 ids of (n, m) int cells, -1 (OUTSIDE) for those outside the grid."""
        c = np.asarray(cells, dtype=np.int64).reshape(-1, self.ndim)
        ids = c @ self._strides
        ids[((c < 0) | (c >= self._shape_ids)).any(axis=1)] = OUTSIDE
        return ids

    def cells_of(self, ids: np.ndarray) -> np.ndarray:
        """(n, m) int64 cells of (n,) ids >= 0."""
        out = np.empty((len(ids), self.ndim), dtype=np.int64)
        cellstore.unravel(np.asarray(ids, dtype=np.int64), self._shape_ids, out)
        return out

    def compiled_checker(self) -> CompiledChecker | None:
        """The world's collision check for compiled code on the flat path (a lazy
        :class:`hdplan.world.CompiledWorld` that offers one), or None. Compiled code
        that checks reserved records itself stores their answers and reports them
        (:meth:`count_compiled`)."""
        if self._dense is not None or not isinstance(self.world, CompiledWorld):
            return None
        return self.world.compiled_checker()

    def count_compiled(self, n: int) -> None:
        """Count n records of :attr:`store` that compiled code checked and filled through
        :meth:`compiled_checker` (each a check, as :meth:`answers_for` counts them)."""
        if n:
            assert isinstance(self.world, CompiledWorld)
            self._checks += n
            self.world.count_compiled(n)

    def classify_reserved(self, records: np.ndarray) -> None:
        """Ask the world about records of :attr:`store` reserved (PENDING), in one call."""
        assert self.store is not None
        cells = self.cells_of(self.store.keys[records])
        self.store.fill(records, self.answers_for(records, cells))

    def answers_for(self, records: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """The world's answers (True = Obs) for reserved records of :attr:`store`, their
        cells given, in one call; each counts as a check. The caller stores them
        (:meth:`hdplan.cellstore.CellStore.fill`, or compiled code); if the world
        raises, the records are given up (they stay unknown)."""
        assert self.store is not None
        try:
            answers = self._ask_unchecked(np.asarray(cells, dtype=np.intp))
        except BaseException:
            self.store.abandon(records)
            raise
        self._checks += len(records)
        return np.asarray(answers, dtype=bool)

    # -- sensing -------------------------------------------------------------------

    def is_obs(self, cell: Cell) -> bool:
        """Whether a cell is Obs, sensing it if it is not known yet."""
        if self.periods:
            cell = wrap(cell, self.periods)
        if self.store is None:
            return self._is_obs_dict(cell)
        v = self._recent.get(cell)
        if v is not None:
            return v
        key = self.flat_id(cell)
        state = self.store.state(key)
        if state != UNKNOWN:
            return state == OBS
        records = self.store.reserve(np.array([key], dtype=np.int64))
        self.classify_reserved(records)
        return bool(self.store.states[records[0]] == OBS)

    def _is_obs_dict(self, cell: Cell) -> bool:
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
        if self.store is None:
            self._sense_dict(cells)
            return
        todo = list(cells)
        if not todo:
            return
        ids = self.flat_ids(np.asarray(todo, dtype=np.int64))
        records = self.store.reserve(ids)
        if len(records):
            self.classify_reserved(records)
        self._recent = dict(zip(todo, (self.store.states_of(ids) == OBS).tolist(), strict=True))

    def _sense_dict(self, cells: Iterable[Cell]) -> None:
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
