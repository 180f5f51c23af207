"""A* and BF on a known grid as one compiled loop (numba), cell for cell the Python ones.

When the whole occupancy grid is known (an eager sensor) nothing has to go back
to Python during the search, so :func:`hdplan.planners.astar.search_astar` and
:func:`hdplan.planners.bf.search_bf` hand it to :func:`_best_first`, one loop for both
(the priority rule a flag: A*'s f = g + h, BF's h); lazy sensing runs in the loop of
:mod:`hdplan.kernels.lazy`, and the Python heap loops are the twins of both
(``hdplan.plan(..., compiled=False)``). Cells are flat C-order ids of the grid padded
by one cell of Obs; the neighbours of a cell come in
:func:`hdplan.grid.neighbour_offsets` order, the heap (:mod:`hdplan.kernels.heap`)
orders entries by the same keys as the Python tuples ((f, h, generation) for A*, (h,
generation) for BF, all distinct, so any heap pops them in the same order), and every
float is computed by the same operations in the same order (:mod:`hdplan.kernels.metric`:
:func:`hdplan.grid.distance`, g + step, the route lengths of the visit tree; S_lb,
S_route and P rounded as ``math.fsum``), so the results are identical: the tests
compare both paths on seeded maps. (The lazy loop's nodes live in a hash store; here
every padded cell is a node in dense arrays, which the lazy loop cannot afford, and
which is 1.5-2.5x faster than running the lazy loop on the known grid.)

Memory: per grid cell reached 17 bytes for A* (g, the parent's visit index, the
cell's own, state bits; 5 for BF; pages are mapped only when written, so a short
search in a large grid touches little), 16 per visit (about 70 more while the
metrics are computed), and a padded copy of the grid (1 byte per cell). Index arrays
are int32 below 2^31 cells. Compiled once and cached on disk (``cache=True``); the
njit code is not measured by coverage, its Python twins are.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from hdplan.grid import LENGTH_TOL, neighbour_offsets_array, offset_costs
from hdplan.kernels import cache as kernel_cache
from hdplan.kernels import heap as H
from hdplan.kernels import metric
from hdplan.problem import Budget, Problem
from hdplan.result import Status

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

# Status codes the kernels return.
NO_PATH, SUCCESS, EXPANSION_LIMIT = 0, 1, 2
_STATUS = {
    NO_PATH: Status.NO_PATH,
    SUCCESS: Status.SUCCESS,
    EXPANSION_LIMIT: Status.EXPANSION_LIMIT,
}
# Cell states (bits; BF: SEEN only). VISITED: its first visit is recorded.
_SEEN, _CLOSED, _VISITED = 1, 2, 4
# A search's state between calls (int64, zeros: not started): the next generation, the
# heap's size, the visits and (A*) the expansions made.
_COUNTER, _HEAP, _VISITS, _EXPANDED = range(4)


class GridSearch(NamedTuple):
    """What a kernel found: flat ids and the sums the metrics need.

    Attributes:
      status: SUCCESS, NO_PATH or EXPANSION_LIMIT.
      path: Flat ids from start to goal (empty without success).
      visits: Flat ids of the visits (expansions, BF: and the goal) in order.
      expansions: Number of expansions.
      S_lb: Sum of d(v_i, v_i+1) over consecutive visits (math.fsum).
      S_route: Sum of the visit-tree routes between consecutive visits (math.fsum).
      P: The path's length (:func:`hdplan.grid.path_length`; 0 without success).
    """

    status: Status
    path: npt.NDArray[np.int64]
    visits: npt.NDArray[np.int64]
    expansions: int
    S_lb: float
    S_route: float
    P: float


def search(planner: str, occ: npt.NDArray[np.bool_], problem: Problem) -> GridSearch:
    """A* (``planner="astar"``, see :func:`hdplan.planners.astar.search_astar`) or
    best-first (``"bf"``, start != goal, see :func:`hdplan.planners.bf.search_bf`) on
    a known grid, True = Obs.

    Under a time limit the kernel stops before each expansion at which the Python
    loops read the clock (every ``Budget.EXPANSIONS_PER_CHECK``), Python asks the same
    :class:`hdplan.planners.base.Budget`, and the kernel goes on where it stopped.
    """
    g = _Geometry(occ, problem.start, problem.goal)
    cc, limit = problem.corner_cutting, problem.max_expansions
    limit = -1 if limit is None else limit
    budget = None if problem.time_limit is None else Budget(problem, wrap_up=0.2)
    # Per padded cell (pages mapped when first written: a short search in a large grid
    # touches little memory): the parent's visit index, the state bits and, for A*,
    # g and the cell's own visit index. Visits: at most one per Free cell (+ start).
    size = g.occ.shape[0]
    index = np.int32 if size < 2**31 else np.int64
    pvis = np.empty(size, dtype=index)
    state = np.zeros(size, dtype=np.uint8)
    visits = np.empty(size - int(np.count_nonzero(g.occ)) + 1, dtype=np.int64)
    vpar = np.empty_like(visits)
    geometry = g.packed
    heap, st = np.empty((1024, 4)), np.zeros(4, dtype=np.int64)
    astar = planner == "astar"
    # g and the cells' own visit index: A*'s (BF's are empty).
    g_cost, vis = np.empty(size if astar else 0), np.empty(size if astar else 0, dtype=index)
    counted = _EXPANDED if astar else _VISITS  # what the limits count
    stopped: Status | None = None
    while True:
        stop_at = limit
        if budget is not None:  # as the Python loops: the budget before an expansion
            done = int(st[counted])
            stopped = budget.exceeded(done)
            if stopped is not None:
                break
            every = Budget.EXPANSIONS_PER_CHECK
            clock = (done // every + 1) * every  # the next expansion count read
            stop_at = clock if limit < 0 else min(limit, clock)
        found = _best_first(geometry, g.costs, astar, cc, stop_at, LENGTH_TOL,
                            LENGTH_TOL * 1e-3, g_cost, pvis, vis, state, visits, vpar, heap,
                            st)  # fmt: skip
        status, n_visits, expansions, heap = found
        if budget is None or status != EXPANSION_LIMIT:
            break
    if stopped is not None:  # the budget stopped it between two calls
        status = NO_PATH
        n_visits, expansions = int(st[_VISITS]), int(st[counted])
    ids, path, s_lb, s_route, length = _finish(
        status == SUCCESS, visits[:n_visits], vpar[:n_visits], pvis, g.goal, g.shape, g.sqrt
    )
    return GridSearch(
        status=stopped or _STATUS[int(status)],
        path=path,
        visits=ids,
        expansions=int(expansions),
        S_lb=float(s_lb),
        S_route=float(s_route),
        P=float(length),
    )


class _Geometry:
    """The grid flattened, and the neighbourhood as flat-id deltas."""

    def __init__(self, occ: npt.NDArray[np.bool_], start: tuple[int, ...], goal: tuple[int, ...]):
        m = occ.ndim
        # A border of Obs one cell wide: every neighbour of a grid cell is then a cell
        # of the padded grid, and the search needs no bounds tests (outside is Obs).
        padded = np.ones(tuple(n + 2 for n in occ.shape), dtype=np.bool_)
        padded[(slice(1, -1),) * m] = occ
        self.occ = padded.reshape(-1)
        self.shape = np.asarray(padded.shape, dtype=np.int64)
        strides = np.ones(m, dtype=np.int64)
        for k in range(m - 2, -1, -1):
            strides[k] = strides[k + 1] * self.shape[k + 1]
        offs = neighbour_offsets_array(m).astype(np.int64)
        self.offsets = offs
        self.deltas = offs @ strides
        self.costs = np.asarray(offset_costs(m), dtype=np.float64)
        # The box cells of each move other than its two ends (the corner rule), as deltas.
        boxes: list[list[int]] = []
        for o in offs:
            axes = np.flatnonzero(o)
            cells = []
            for bits in range(1, (1 << len(axes)) - 1):
                cells.append(
                    int(sum(o[a] * strides[a] for i, a in enumerate(axes) if bits >> i & 1))
                )
            boxes.append(cells)
        width = max(1, max(len(b) for b in boxes))
        self.boxes = np.zeros((len(offs), width), dtype=np.int64)
        self.box_n = np.zeros(len(offs), dtype=np.int64)
        for i, b in enumerate(boxes):
            self.boxes[i, : len(b)] = b
            self.box_n[i] = len(b)
        self.start = int(np.ravel_multi_index(tuple(x + 1 for x in start), padded.shape))
        self.goal = int(np.ravel_multi_index(tuple(x + 1 for x in goal), padded.shape))
        self.goal_coords = np.asarray(goal, dtype=np.int64) + 1
        self.sqrt = np.sqrt(np.arange(m + 1, dtype=np.float64))

    @property
    def packed(self) -> tuple[Any, ...]:
        """The kernels' geometry argument: the padded grid (flat), its shape, the
        neighbours' flat-id deltas and offsets, the corner rule's box deltas and their
        number per move, start and goal (padded flat ids), the goal's padded cell."""
        return (self.occ, self.shape, self.deltas, self.offsets, self.boxes, self.box_n,
                self.start, self.goal, self.goal_coords)  # fmt: skip


# -- compiled parts -------------------------------------------------------------------


@numba.njit(cache=True, nogil=True, inline="always")
def _cut(p, k, occ, boxes, box_n):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether the corner rule forbids move k from p: a cell of its box is Obs."""
    for j in range(box_n[k]):
        if occ[p + boxes[k, j]]:
            return True
    return False


@numba.njit(cache=True, nogil=True, inline="always")
def _to_goal(p, shape, goal_coords, out):  # type: ignore[no-untyped-def]  # pragma: no cover
    """out = the cell of flat id p minus the goal cell."""
    for k in range(shape.shape[0] - 1, -1, -1):
        out[k] = p % shape[k] - goal_coords[k]
        p //= shape[k]


@numba.njit(cache=True, nogil=True, inline="always")
def _h_step(dp, offsets, k, diff):  # type: ignore[no-untyped-def]  # pragma: no cover
    """d(n, goal) of the neighbour k of a cell that lies dp from the goal."""
    for a in range(dp.shape[0]):
        diff[a] = dp[a] + offsets[k, a]
    return metric.metric(diff)


@numba.njit(cache=True, nogil=True)
def _start(start, shape, goal_coords, h_key, pvis, state, heap, st):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Two cell buffers; on a fresh state st (nothing run yet) also the start seen, with
    no parent, as the heap's one row (key f, key h, generation; cell), f = d(start,
    goal) and h = that too (h_key) or 0."""
    m = shape.shape[0]
    dp = np.empty(m, dtype=np.int64)
    diff = np.empty(m, dtype=np.int64)
    if st[_COUNTER] == 0:
        pvis[start] = -1
        state[start] = _SEEN
        _to_goal(start, shape, goal_coords, diff)
        h0 = metric.metric(diff)
        heap[0, 0], heap[0, 1], heap[0, 2], heap[0, 3] = h0, h0 if h_key else 0.0, 0.0, start
        st[_COUNTER], st[_HEAP] = 1, 1
    return dp, diff


@numba.njit(cache=True, nogil=True)
def _best_first(  # type: ignore[no-untyped-def]  # pragma: no cover
    geometry,
    costs,
    astar,
    corner_cutting,
    stop_at,
    tol,
    tol_improve,
    g,
    pvis,
    vis,
    state,
    visits,
    vpar,
    heap,
    st,
):
    """A* (astar: f = g + h, the goal test when popped, an improved node redirected and
    re-opened) or BF (h, the goal test when generated, nodes never re-opened) from the
    state st (a fresh one: from the start) until it ends or has made stop_at
    expansions in all (EXPANSION_LIMIT; -1: no stop), when a call with the same arrays
    goes on; fills visits/vpar (flat ids, parent visit) and returns (status, visits,
    expansions, heap). geometry: :attr:`_Geometry.packed`; g, pvis, vis: read only
    where state says SEEN / VISITED (A*; BF: state SEEN only, g and vis unused, the
    goal its last visit); st: :data:`_COUNTER`, ... (int64)."""
    occ, shape, deltas, offsets, boxes, box_n, start, goal, goal_coords = geometry
    fresh = st[_COUNTER] == 0
    dp, diff = _start(start, shape, goal_coords, astar, pvis, state, heap, st)
    if fresh and astar:
        g[start] = 0.0
    counter, n_heap, n_visits, expansions = st[_COUNTER], st[_HEAP], st[_VISITS], st[_EXPANDED]
    status = NO_PATH
    while status == NO_PATH and n_heap > 0:
        if stop_at >= 0 and (expansions if astar else n_visits) >= stop_at:
            status = EXPANSION_LIMIT
            break
        f, hp, p = heap[0, 0], heap[0, 1], np.int64(heap[0, 3])
        H.pop(heap, n_heap)
        n_heap -= 1
        gp = 0.0
        if astar:
            sp = state[p]
            if sp & _CLOSED or f > g[p] + hp + tol:
                continue
            expansions += 1
            if sp & _VISITED:
                me = vis[p]
            else:
                me = n_visits
                vis[p] = me
                visits[me] = p
                vpar[me] = pvis[p]
                n_visits += 1
            state[p] = sp | _CLOSED | _VISITED
            if p == goal:
                status = SUCCESS
                break
            gp = g[p]
        else:
            me = n_visits
            visits[me] = p
            vpar[me] = pvis[p]
            n_visits += 1
        _to_goal(p, shape, goal_coords, dp)
        for k in range(deltas.shape[0]):
            n = p + deltas[k]
            if occ[n]:
                continue
            if not corner_cutting and _cut(p, k, occ, boxes, box_n):
                continue
            sn = state[n]
            if astar:
                gn = gp + costs[k]
                if sn & _SEEN and g[n] <= gn + tol_improve:
                    continue
                g[n] = gn
                pvis[n] = me
                state[n] = (sn & _VISITED) | _SEEN  # re-opens an improved CLOSED cell
                hn = _h_step(dp, offsets, k, diff)
                if n_heap == heap.shape[0]:
                    heap = H.grown(heap)
                H.push(heap, n_heap, gn + hn, hn, counter, n)
            else:
                if sn:
                    continue  # BF: a cell is generated once
                state[n] = _SEEN
                pvis[n] = me
                if n == goal:
                    status = SUCCESS
                    break
                if n_heap == heap.shape[0]:
                    heap = H.grown(heap)
                H.push(heap, n_heap, _h_step(dp, offsets, k, diff), 0.0, counter, n)
            counter += 1
            n_heap += 1
    st[_COUNTER], st[_HEAP], st[_VISITS] = counter, n_heap, n_visits
    if astar:
        st[_EXPANDED] = expansions
    else:
        expansions = n_visits
        if status == SUCCESS:  # the goal is the last visit
            visits[n_visits] = goal
            vpar[n_visits] = pvis[goal]
            n_visits += 1
    return status, n_visits, expansions, heap


@numba.njit(cache=True, nogil=True)
def _finish(success, visits, vpar, pvis, goal, shape, sqrt):  # type: ignore[no-untyped-def]  # pragma: no cover
    """From a search's visits (padded flat ids): their flat ids in the grid itself, the
    path's (start..goal through the parents' visits; empty without success), S_lb,
    S_route and the path's length, as hdplan computes them."""
    co = metric.coords(visits, shape)
    work = np.empty((3, visits.shape[0]), dtype=pvis.dtype)  # int32 below 2^31 cells
    dist, route = metric.tree_metrics(co, vpar, sqrt, work)
    ids = _unpadded(co, shape)
    n = 0
    if success:
        n = 1
        i = goal
        while pvis[i] >= 0:
            i = visits[pvis[i]]
            n += 1
    path = np.empty(n, dtype=np.int64)
    i = goal
    for k in range(n - 1, -1, -1):
        path[k] = i
        if k > 0:
            i = visits[pvis[i]]
    pco = metric.coords(path, shape)
    steps = np.empty(max(0, n - 1))
    for k in range(n - 1):
        changed = 0
        for a in range(pco.shape[1]):
            if pco[k, a] != pco[k + 1, a]:
                changed += 1
        steps[k] = sqrt[changed]
    return ids, _unpadded(pco, shape), metric.fsum(dist), metric.fsum(route), metric.fsum(steps)


@numba.njit(cache=True, nogil=True)
def _unpadded(co, shape):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Flat ids in the grid inside the one-cell border of cells co of the padded grid."""
    out = np.empty(co.shape[0], dtype=np.int64)
    for i in range(co.shape[0]):
        x = 0
        for k in range(co.shape[1]):
            x = x * (shape[k] - 2) + co[i, k] - 1
        out[i] = x
    return out
