"""The learned path: the shortest path through what the robot itself sensed as Free.

A sensor-based planner (HD-I, Class1) selects its path while it explores: straight
runs and, around each obstacle, the tree route from the hit node to the leave
node. When it reaches the goal it has sensed far more Free cells than that path
uses, and the shortest path through those cells is often much shorter. This
module finds it with A* restricted to the cells the robot's sensor classified as
Free: no new collision check, no knowledge of the map beyond the robot's own.

The selected path's cells are all known Free (the robot stood on them), so the
learned path is never longer than it: P_refined <= P.

The known Free cells are indexed once (sorted linear indices); each expansion
finds which of its 3^m - 1 neighbours are known Free by binary search. The search
runs compiled (:mod:`hdplan.kernels.refine`, the same pops, keys and floats)
wherever it can, and as the Python loop below otherwise (``compiled=False``, grids
of 2^62 cells or more, m > 8, a circular axis of fewer than 3 cells).
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from hdplan.cellstore import FREE, CellStore, flat_ids_fit
from hdplan.grid import (
    IMPROVEMENT_TOL,
    LENGTH_TOL,
    Cell,
    distances,
    neighbour_offsets_array,
    offset_costs,
    path_length,
)
from hdplan.planners.base import Problem
from hdplan.result import PlanResult
from hdplan.sensing import Sensor

IntArray = npt.NDArray[np.int64]

# The learned path's search reads the clock every this many heap pops (a pop costs
# some microseconds: the deadline is overrun by well under a millisecond).
CLOCK_EVERY = 64


#: Seconds between progress lines of a long learned-path search (the first after as long).
PROGRESS_EVERY = 5.0


def refine_path(
    problem: Problem,
    sensor: Sensor,
    *,
    deadline: float | None = None,
    progress: Callable[[str], None] | None = None,
    compiled: bool = True,
) -> tuple[Cell, ...]:
    """The shortest path from start to goal through cells the sensor knows are Free.

    A* on the problem's grid (its movement rule and circular axes), where a cell
    may be entered only if the sensor has classified it Free; without corner
    cutting the cells of a move's box must be known Free too. Nothing is sensed:
    ``sensor.checks`` is unchanged.

    Args:
      deadline: A ``time.perf_counter()`` time; the search gives up when it passes
        (read every :data:`CLOCK_EVERY` expansions). None: no limit.
      progress: Called with one line every :data:`PROGRESS_EVERY` seconds while the
        search runs (cells closed of the known Free ones); None: silent.
      compiled: Search with the compiled loop where it applies (the same path), or
        always with the Python loop (False).

    Returns:
      The path, start to goal; empty when the known Free cells do not connect them,
      or when the deadline passed first.
    """
    start, goal, per = problem.start, problem.goal, problem.periods
    if sensor.known(start) is not False or sensor.known(goal) is not False:
        return ()
    m = problem.ndim
    offs = neighbour_offsets_array(m).astype(np.int64)
    costs = offset_costs(m)
    # box[k, j]: offset j is a corner of offset k's box (k itself included).
    box = None if problem.corner_cutting else _box_table(offs)
    fits = flat_ids_fit(problem.shape)
    if compiled and fits and m <= MAX_COMPILED_DIM and all(p == 0 or p >= 3 for p in per):
        return _compiled(sensor, problem, offs, costs, box, deadline, progress)

    cells = sensor.known_free_cells()
    shape = np.asarray(problem.shape, dtype=np.int64)
    index: _Index | _DictIndex
    if fits:
        lin = np.ravel_multi_index(tuple(cells.T), problem.shape)
        order = np.argsort(lin)
        cells = cells[order]
        index = _Index(lin[order], shape, per)
    else:  # linear indices would overflow int64: look cells up one by one
        index = _DictIndex(cells, shape, per)
    s, t = index.find(np.asarray([start]))[0], index.find(np.asarray([goal]))[0]
    n = len(cells)
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=bool)
    g[s] = 0.0
    h0 = float(distances(cells[[s]], goal, per)[0])
    counter = itertools.count()
    heap: list[tuple[float, float, int, int]] = [(h0, h0, next(counter), int(s))]
    pops = closed_n = 0
    began = time.perf_counter()
    said = began
    while heap:
        pops += 1
        if pops % CLOCK_EVERY == 0 and (deadline is not None or progress is not None):
            now = time.perf_counter()
            if deadline is not None and now > deadline:
                return ()
            if progress is not None and now - said >= PROGRESS_EVERY:
                said = now
                progress(
                    f"refining: {closed_n:,} of the {n:,} known Free cells searched, "
                    f"{now - began:.0f} s"
                )
        f, h, _, i = heapq.heappop(heap)
        if closed[i] or f > g[i] + h + LENGTH_TOL:
            continue  # a stale heap entry
        if i == t:
            out = [i]
            while parent[out[-1]] >= 0:
                out.append(int(parent[out[-1]]))
            return tuple(tuple(int(x) for x in cells[k]) for k in reversed(out))
        closed[i] = True
        closed_n += 1
        pos = index.find(cells[i] + offs)  # -1 where not known Free
        free = pos >= 0
        if box is not None:
            free &= ~(box & ~free[None, :]).any(axis=1)
        j, step = pos[free], costs[free]
        gn = g[i] + step
        better = (gn < g[j] - IMPROVEMENT_TOL) & ~closed[j]
        if not better.any():
            continue
        j, gn = j[better], gn[better]
        hs = distances(cells[j], goal, per)
        g[j] = gn
        parent[j] = i
        for jj, gg, hh in zip(j.tolist(), gn.tolist(), hs.tolist(), strict=True):
            heapq.heappush(heap, (gg + hh, hh, next(counter), jj))
    return ()


# The compiled loop's h is numpy's sum of m terms, added in order, for m <= 8 only.
MAX_COMPILED_DIM = 8


def _compiled(
    sensor: Sensor,
    problem: Problem,
    offs: IntArray,
    costs: npt.NDArray[np.float64],
    box: npt.NDArray[np.bool_] | None,
    deadline: float | None,
    progress: Callable[[str], None] | None,
) -> tuple[Cell, ...]:
    """:func:`refine_path`'s loop, compiled (:mod:`hdplan.kernels.refine`), on
    the records of the sensor's store (a store of the known Free cells where the
    sensor keeps a dict)."""
    from hdplan.kernels import refine as K

    store = sensor.store
    if store is None:  # a sensor on a dict: its Free cells in a store of their own
        cells = sensor.known_free_cells()
        store = CellStore(len(cells))
        store.fill(store.reserve(sensor.flat_ids(cells)), np.zeros(len(cells), dtype=bool))
    shape = np.asarray(problem.shape, dtype=np.int64)
    n, m, k = len(store), problem.ndim, len(offs)
    s, t = (store.record(sensor.flat_id(c)) for c in (problem.start, problem.goal))
    goal = np.asarray(problem.goal, dtype=np.int64)
    periods = np.zeros(m, dtype=np.int64)
    if problem.periods:
        periods[:] = problem.periods
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=bool)
    g[s] = 0.0
    h0 = float(distances(np.asarray([problem.start]), problem.goal, problem.periods)[0])
    heap = np.zeros((max(1024, 2 * k), 4))
    heap[0] = h0, h0, 0.0, float(s)
    st = np.zeros(K.STATE, dtype=np.int64)
    st[K.HEAP], st[K.COUNTER], st[K.GOAL] = 1, 1, t
    # The clock is read where the Python loop reads it: every CLOCK_EVERY pops with a
    # deadline; for progress lines alone, less often.
    st[K.CLOCK_EVERY] = (
        CLOCK_EVERY if deadline is not None else 0 if progress is None else 64 * CLOCK_EVERY
    )
    box_t = np.zeros((0, 0), dtype=np.bool_) if box is None else box
    strides = np.cumprod((1, *problem.shape[:0:-1]), dtype=np.int64)[::-1]
    deltas = np.ascontiguousarray(offs @ strides, dtype=np.int64)
    tols = np.asarray([LENGTH_TOL, IMPROVEMENT_TOL])
    scratch = (np.empty(k, dtype=np.int64), np.empty(k, dtype=np.bool_),
               np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64))  # fmt: skip
    began = said = time.perf_counter()
    while True:
        K.search(
            st, store.slots, store.keys, store.states, shape, periods, goal, offs, deltas,
            costs, box_t, tols, g, parent, closed, heap, *scratch,
        )  # fmt: skip
        code = st[K.CODE]
        if code == K.CLOCK:
            now = time.perf_counter()
            if deadline is not None and now > deadline:
                return ()
            if progress is not None and now - said >= PROGRESS_EVERY:
                said = now
                free = int(np.count_nonzero(store.states[:n] == FREE))
                progress(
                    f"refining: {int(closed.sum()):,} of the {free:,} known Free cells "
                    f"searched, {now - began:.0f} s"
                )
        elif code == K.ROOM:
            grown = np.zeros((2 * len(heap), 4))
            grown[: len(heap)] = heap
            heap = grown
        elif code == K.FOUND:
            ids = store.keys[K.trace(parent, t)]
            return tuple(tuple(int(x) for x in c) for c in sensor.cells_of(ids))
        else:
            return ()


class _Index:
    """Positions of cells among the known Free ones, by sorted linear index."""

    def __init__(self, keys: IntArray, shape: IntArray, periods: tuple[int, ...]) -> None:
        self.keys, self.shape = keys, shape
        self.periodic = np.asarray(periods, dtype=np.int64) > 0 if periods else None
        self.strides = np.array(
            [int(np.prod(shape[k + 1 :])) for k in range(len(shape))], dtype=np.int64
        )

    def find(self, cells: IntArray) -> IntArray:
        """(k,) int: each cell's position, or -1 where it is outside or not known Free."""
        c = np.asarray(cells, dtype=np.int64)
        if self.periodic is not None:
            c = np.where(self.periodic, np.mod(c, self.shape), c)
        inside = ((c >= 0) & (c < self.shape)).all(axis=1)
        lin = np.where(inside, c @ self.strides, -1)
        pos = np.minimum(np.searchsorted(self.keys, lin), len(self.keys) - 1)
        return np.where(inside & (self.keys[pos] == lin), pos, -1)


class _DictIndex:
    """:class:`_Index` for grids too large for int64 linear indices (slower)."""

    def __init__(self, cells: IntArray, shape: IntArray, periods: tuple[int, ...]) -> None:
        self.pos = {tuple(int(x) for x in c): k for k, c in enumerate(cells)}
        self.shape = shape
        self.periodic = np.asarray(periods, dtype=np.int64) > 0 if periods else None

    def find(self, cells: IntArray) -> IntArray:
        c = np.asarray(cells, dtype=np.int64)
        if self.periodic is not None:
            c = np.where(self.periodic, np.mod(c, self.shape), c)
        get = self.pos.get
        return np.fromiter((get(tuple(r), -1) for r in c.tolist()), dtype=np.int64, count=len(c))


def _box_table(offs: IntArray) -> npt.NDArray[np.bool_]:
    """(K, K) bool: offset j is a non-zero corner of the box spanned by 0 and offset k."""
    a, b = offs[:, None, :], offs[None, :, :]
    return np.asarray(((b == 0) | (b == a)).all(axis=2), dtype=bool)


def with_refined_path(
    result: PlanResult,
    problem: Problem,
    sensor: Sensor,
    *,
    deadline: float | None = None,
    progress: Callable[[str], None] | None = None,
    compiled: bool = True,
) -> PlanResult:
    """The result with ``refined_path`` and ``P_refined`` set.

    Unchanged unless successful, or when the ``deadline`` (as for
    :func:`refine_path`) passes before the learned path is found: its fields then
    stay empty (``P_refined`` None). compiled: as for :func:`refine_path`.
    """
    if not result.success:
        return result
    path = refine_path(problem, sensor, deadline=deadline, progress=progress, compiled=compiled)
    if not path:  # the deadline passed (after a success the selected path is known Free)
        return result
    return dataclasses.replace(result, refined_path=path, P_refined=path_length(path))
