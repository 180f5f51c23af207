"""The learned path's A* (:func:`hdplan.planners.refine.refine_path`) as a compiled loop.

The search of the Python loop, pop for pop: the same heap keys (f, h, a counter),
the same stale-entry and improvement tests, the same float operations (h is
:func:`hdplan.grid.distances` computed as :func:`hdplan.kernels.metric.metric`
computes it). Its nodes are the records of the sensor's own
:class:`~hdplan.cellstore.CellStore` (found through its hash table: a probe a
neighbour, where the Python loop searches a sorted index); the records that are not
Free are never entered. Node numbers never order the heap (the counter does), so the
path is the Python loop's, cell for cell. It returns to Python every
:data:`hdplan.planners.refine.CLOCK_EVERY` pops when there is a deadline (the Python loop
reads the clock there), when the heap needs room, and at the end; the state lives
in arrays, so a call resumes the last. ``tests/test_refine.py`` compares the two
paths; the Python loop is reached with ``refine_path(..., compiled=False)`` or
``hdplan.plan(..., refine=True, compiled=False)``. The njit code is not measured by
coverage, the twin is.
"""

from __future__ import annotations

import numba
import numpy as np

from hdplan.cellstore import FREE, find_slot
from hdplan.kernels import cache as kernel_cache
from hdplan.kernels import heap as H
from hdplan.kernels import metric

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

# What a call returns (st[CODE]).
RUNNING, FOUND, NONE, CLOCK, ROOM = 0, 1, 2, 3, 4
# Fields of st: the code, the heap's rows, the counter, the pops, the clock's period
# (0: no deadline), the goal's position, the node to expand next (-1: pop one).
CODE, HEAP, COUNTER, POPS, CLOCK_EVERY, GOAL, NEXT = range(7)
STATE = 8


@numba.njit(cache=True, nogil=True)
def search(  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    st, slots, keys, states, shape, periods, goal, offs, deltas, costs, box, tols,
    g, parent, closed, heap, pos, free, diff, cell,
):  # fmt: skip
    """Run the learned path's A* until it ends (FOUND, NONE), must ask the clock
    (CLOCK) or needs heap room for one more expansion (ROOM); st[CODE] says which.

    slots, keys, states: the store (:class:`hdplan.cellstore.CellStore`), whose FREE
    records are the nodes; periods: (m,) the period of a circular axis, 0 elsewhere;
    deltas: (K,) each offset's change of the id (for a cell whose neighbours are all
    inside the grid);
    box: (K, K) the box table (:func:`hdplan.planners.refine._box_table`), (0, 0) with corner
    cutting; tols: LENGTH_TOL, IMPROVEMENT_TOL; g, parent, closed per record; heap:
    rows (f, h, counter, record) of :mod:`hdplan.kernels.heap`;
    pos, free, diff, cell: scratch of K, K, m, m entries.
    """
    m, k_all = len(shape), len(costs)
    corner_cutting = box.shape[0] == 0
    length_tol, improvement_tol = tols[0], tols[1]
    while True:
        if st[HEAP] == 0:
            st[CODE] = NONE
            return
        if st[HEAP] + k_all > len(heap):
            st[CODE] = ROOM
            return
        if st[CLOCK_EVERY] > 0 and (st[POPS] + 1) % st[CLOCK_EVERY] == 0 and st[CODE] != CLOCK:
            st[CODE] = CLOCK  # the Python loop reads the clock before this pop
            return
        st[CODE] = RUNNING
        st[POPS] += 1
        f, h, i = heap[0, 0], heap[0, 1], int(heap[0, 3])
        H.pop(heap, st[HEAP])
        st[HEAP] -= 1
        if closed[i] or f > g[i] + h + length_tol:
            continue  # a stale heap entry
        if i == st[GOAL]:
            st[CODE] = FOUND
            return
        closed[i] = True
        metric.decode(keys[i], shape, cell)
        interior = True  # every neighbour inside the grid, none wrapped
        for a in range(m):
            if cell[a] == 0 or cell[a] == shape[a] - 1:
                interior = False
        for k in range(k_all):  # each neighbour's record if it is known Free, else -1
            inside = True
            if interior:
                lin = keys[i] + deltas[k]
            else:
                lin = 0
                for a in range(m):
                    v = cell[a] + offs[k, a]
                    if periods[a] > 0:
                        v %= periods[a]
                    if v < 0 or v >= shape[a]:
                        inside = False
                    lin = lin * shape[a] + v
            p = -1
            if inside:
                j = slots[find_slot(slots, keys, lin)]
                if j >= 0 and states[j] == FREE:
                    p = j
            pos[k] = p
        for k in range(k_all):
            ok = pos[k] >= 0
            if ok and not corner_cutting:
                for j in range(k_all):
                    if box[k, j] and pos[j] < 0:
                        ok = False
                        break
            free[k] = ok
        gi = g[i]
        for k in range(k_all):
            if not free[k]:
                continue
            j = pos[k]
            gn = gi + costs[k]
            if not (gn < g[j] - improvement_tol) or closed[j]:
                continue
            metric.decode(keys[j], shape, diff)
            for a in range(m):
                d = abs(diff[a] - goal[a])
                if periods[a] > 0 and periods[a] - d < d:
                    d = periods[a] - d
                diff[a] = d
            hh = metric.metric(diff)
            g[j] = gn
            parent[j] = i
            H.push(heap, st[HEAP], gn + hh, hh, float(st[COUNTER]), float(j))
            st[HEAP] += 1
            st[COUNTER] += 1


@numba.njit(cache=True, nogil=True)
def trace(parent, goal):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """The positions from the start to goal, following parent (-1 at the start)."""
    n = 1
    x = goal
    while parent[x] >= 0:
        x = parent[x]
        n += 1
    out = np.empty(n, dtype=np.int64)
    x = goal
    for k in range(n - 1, -1, -1):
        out[k] = x
        x = parent[x]
    return out
