"""A* and BF on a known grid as compiled loops (numba), cell for cell the Python ones.

When the whole occupancy grid is known (an eager sensor) nothing has to go back
to Python during the search, so :func:`hdplan.planners.astar.plan_astar` and
:func:`hdplan.planners.bf.plan_bf` hand it to these kernels; the Python heap loops
stay for lazy sensing. Cells are flat C-order ids; the neighbours of a cell come in
:func:`hdplan.grid.neighbour_offsets` order, the heap orders entries by the same
keys as the Python tuples ((f, h, generation) for A*, (h, generation) for BF, all
distinct, so any heap pops them in the same order), and every float is computed by
the same operations in the same order (:func:`hdplan.grid.distance`, g + step, the
route lengths of the visit tree; S_lb, S_route and P rounded as ``math.fsum``), so
the results are identical: the tests compare both paths on seeded maps.

Memory: per grid cell reached 17 bytes for A* (g, the parent's visit index, the
cell's own, state bits; 5 for BF; pages are mapped only when written, so a short
search in a large grid touches little), 16 per visit (about 70 more while the
metrics are computed), and a padded copy of the grid (1 byte per cell). Index arrays
are int32 below 2^31 cells. Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from hdplan.grid import LENGTH_TOL, neighbour_offsets_array, offset_costs
from hdplan.kernels import cache as kernel_cache
from hdplan.planners.base import Budget, Problem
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
    if planner == "astar":
        g_cost, vis = np.empty(size), np.empty(size, dtype=index)
    counted = _EXPANDED if planner == "astar" else _VISITS  # what the limits count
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
        if planner == "astar":
            found = _astar(geometry, g.costs, cc, stop_at, LENGTH_TOL, LENGTH_TOL * 1e-3,
                           g_cost, pvis, vis, state, visits, vpar, heap, st)  # fmt: skip
        else:
            found = _bf(geometry, cc, stop_at, pvis, state, visits, vpar, heap, st)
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
def _decode(i: int, shape: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    for k in range(shape.shape[0] - 1, -1, -1):
        out[k] = i % shape[k]
        i //= shape[k]


@numba.njit(cache=True, nogil=True, inline="always")
def _metric(diff: np.ndarray) -> float:  # pragma: no cover
    """hdplan.grid.distance of |diff| (sorted decreasing in place), the same operations."""
    m = diff.shape[0]
    for k in range(m):
        diff[k] = abs(diff[k])
    for k in range(1, m):  # insertion sort, decreasing
        v = diff[k]
        j = k - 1
        while j >= 0 and diff[j] < v:
            diff[j + 1] = diff[j]
            j -= 1
        diff[j + 1] = v
    total = 0.0
    for k in range(m):
        nxt = diff[k + 1] if k + 1 < m else 0
        total += math.sqrt(k + 1) * (diff[k] - nxt)
    return total


@numba.njit(cache=True, nogil=True, inline="always")
def _row_less(H, i, j):  # type: ignore[no-untyped-def]  # pragma: no cover
    if H[i, 0] != H[j, 0]:
        return H[i, 0] < H[j, 0]
    if H[i, 1] != H[j, 1]:
        return H[i, 1] < H[j, 1]
    return H[i, 2] < H[j, 2]


@numba.njit(cache=True, nogil=True, inline="always")
def _row_push(H, n, fi, hi, ci, vi):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Put entry (fi, hi, ci, vi) into the heap of n rows (room for n + 1).

    A row is (f, h, generation, cell) of one float64 array, one row a move (1.5x
    faster than four arrays on maze512); rows are ordered by f, then h, then
    generation. Generations and cell ids are integers below 2^53, exact as floats."""
    pos = n
    while pos > 0:
        up = (pos - 1) >> 1
        fu = H[up, 0]
        if fi < fu or (fi == fu and (hi < H[up, 1] or (hi == H[up, 1] and ci < H[up, 2]))):
            H[pos, 0], H[pos, 1], H[pos, 2], H[pos, 3] = fu, H[up, 1], H[up, 2], H[up, 3]
            pos = up
        else:
            break
    H[pos, 0], H[pos, 1], H[pos, 2], H[pos, 3] = fi, hi, ci, vi


@numba.njit(cache=True, nogil=True, inline="always")
def _row_pop(H, n):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Remove the top row of the heap of n rows (it is read before); n - 1 remain."""
    n -= 1
    if n == 0:
        return
    fi, hi, ci, vi = H[n, 0], H[n, 1], H[n, 2], H[n, 3]
    pos = 0
    while True:
        a = 2 * pos + 1
        if a >= n:
            break
        s = a + 1 if a + 1 < n and _row_less(H, a + 1, a) else a
        fs = H[s, 0]
        if fs < fi or (fs == fi and (H[s, 1] < hi or (H[s, 1] == hi and H[s, 2] < ci))):
            H[pos, 0], H[pos, 1], H[pos, 2], H[pos, 3] = fs, H[s, 1], H[s, 2], H[s, 3]
            pos = s
        else:
            break
    H[pos, 0], H[pos, 1], H[pos, 2], H[pos, 3] = fi, hi, ci, vi


@numba.njit(cache=True, nogil=True)
def _grow_rows(a: np.ndarray) -> np.ndarray:  # pragma: no cover
    out = np.empty((2 * a.shape[0], a.shape[1]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True)
def _grow_f(a: np.ndarray) -> np.ndarray:  # pragma: no cover
    out = np.empty(2 * a.shape[0], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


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
    return _metric(diff)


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
        h0 = _metric(diff)
        heap[0, 0], heap[0, 1], heap[0, 2], heap[0, 3] = h0, h0 if h_key else 0.0, 0.0, start
        st[_COUNTER], st[_HEAP] = 1, 1
    return dp, diff


@numba.njit(cache=True, nogil=True)
def _astar(  # type: ignore[no-untyped-def]  # pragma: no cover
    geometry,
    costs,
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
    """A* from the state st (a fresh one: from the start) until it ends or has made
    stop_at expansions in all (EXPANSION_LIMIT; -1: no stop), when a call with the same
    arrays goes on; fills visits/vpar (flat ids, parent visit) and returns (status,
    visits, expansions, heap). geometry: :attr:`_Geometry.packed`; g, pvis, vis: read
    only where state says SEEN / VISITED; st: :data:`_COUNTER`, ... (int64)."""
    occ, shape, deltas, offsets, boxes, box_n, start, goal, goal_coords = geometry
    fresh = st[_COUNTER] == 0
    dp, diff = _start(start, shape, goal_coords, True, pvis, state, heap, st)
    if fresh:
        g[start] = 0.0
    counter, n_heap, n_visits, expansions = st[_COUNTER], st[_HEAP], st[_VISITS], st[_EXPANDED]
    status = NO_PATH
    while n_heap > 0:
        if stop_at >= 0 and expansions >= stop_at:
            status = EXPANSION_LIMIT
            break
        f, hp, p = heap[0, 0], heap[0, 1], np.int64(heap[0, 3])
        _row_pop(heap, n_heap)
        n_heap -= 1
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
        _to_goal(p, shape, goal_coords, dp)
        for k in range(deltas.shape[0]):
            n = p + deltas[k]
            if occ[n]:
                continue
            if not corner_cutting and _cut(p, k, occ, boxes, box_n):
                continue
            gn = gp + costs[k]
            sn = state[n]
            if sn & _SEEN and g[n] <= gn + tol_improve:
                continue
            g[n] = gn
            pvis[n] = me
            state[n] = (sn & _VISITED) | _SEEN  # re-opens an improved CLOSED cell
            hn = _h_step(dp, offsets, k, diff)
            if n_heap == heap.shape[0]:
                heap = _grow_rows(heap)
            _row_push(heap, n_heap, gn + hn, hn, counter, n)
            counter += 1
            n_heap += 1
    st[_COUNTER], st[_HEAP], st[_VISITS], st[_EXPANDED] = counter, n_heap, n_visits, expansions
    return status, n_visits, expansions, heap


@numba.njit(cache=True, nogil=True)
def _bf(geometry, corner_cutting, stop_at, pvis, state, visits, vpar, heap, st):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Best-first; as :func:`_astar` (state: SEEN only; the goal is the last visit)."""
    occ, shape, deltas, offsets, boxes, box_n, start, goal, goal_coords = geometry
    dp, diff = _start(start, shape, goal_coords, False, pvis, state, heap, st)
    counter, n_heap, n_visits = st[_COUNTER], st[_HEAP], st[_VISITS]
    status = NO_PATH
    while status == NO_PATH and n_heap > 0:
        if stop_at >= 0 and n_visits >= stop_at:
            status = EXPANSION_LIMIT
            break
        p = np.int64(heap[0, 3])
        _row_pop(heap, n_heap)
        n_heap -= 1
        me = n_visits
        visits[me] = p
        vpar[me] = pvis[p]
        n_visits += 1
        _to_goal(p, shape, goal_coords, dp)
        for k in range(deltas.shape[0]):
            n = p + deltas[k]
            if occ[n] or state[n]:
                continue
            if not corner_cutting and _cut(p, k, occ, boxes, box_n):
                continue
            state[n] = _SEEN
            pvis[n] = me
            if n == goal:
                status = SUCCESS
                break
            if n_heap == heap.shape[0]:
                heap = _grow_rows(heap)
            _row_push(heap, n_heap, _h_step(dp, offsets, k, diff), 0.0, counter, n)
            counter += 1
            n_heap += 1
    st[_COUNTER], st[_HEAP], st[_VISITS] = counter, n_heap, n_visits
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
    co = _coords(visits, shape)
    work = np.empty((3, visits.shape[0]), dtype=pvis.dtype)  # int32 below 2^31 cells
    dist, route = _tree_metrics(co, vpar, sqrt, work)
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
    pco = _coords(path, shape)
    steps = np.empty(max(0, n - 1))
    for k in range(n - 1):
        changed = 0
        for a in range(pco.shape[1]):
            if pco[k, a] != pco[k + 1, a]:
                changed += 1
        steps[k] = sqrt[changed]
    return ids, _unpadded(pco, shape), _fsum(dist), _fsum(route), _fsum(steps)


@numba.njit(cache=True, nogil=True)
def _coords(ids, shape):  # type: ignore[no-untyped-def]  # pragma: no cover
    """(n, m) cells of flat C-order ids."""
    m = shape.shape[0]
    out = np.empty((ids.shape[0], m), dtype=np.int64)
    for i in range(ids.shape[0]):
        x = ids[i]
        for k in range(m - 1, -1, -1):
            out[i, k] = x % shape[k]
            x //= shape[k]
    return out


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


@numba.njit(cache=True, nogil=True)
def _visit_metrics(visits, vpar, shape, sqrt):  # type: ignore[no-untyped-def]  # pragma: no cover
    """d(v_i, v_i+1) and the visit-tree route v_i -> v_i+1, as hdplan computes them.

    visits: flat ids in a grid of this shape; vpar: each visit's parent visit (-1:
    the root, visit 0)."""
    work = np.empty((3, visits.shape[0]), dtype=np.int64)
    return _tree_metrics(_coords(visits, shape), vpar, sqrt, work)


@numba.njit(cache=True, nogil=True)
def _tree_metrics(co, vpar, sqrt, work):  # type: ignore[no-untyped-def]  # pragma: no cover
    """:func:`_visit_metrics` of the visits' cells co (n, m); work: as for
    :func:`_consecutive_lcas`."""
    n, m = co.shape
    cost = np.zeros(n)
    for i in range(1, n):
        p = vpar[i]
        changed = 0
        for k in range(m):
            if co[i, k] != co[p, k]:
                changed += 1
        cost[i] = cost[p] + sqrt[changed]
    lca = _consecutive_lcas(vpar, work)
    diff = np.empty(m, dtype=np.int64)
    dist = np.empty(max(0, n - 1))
    route = np.empty(max(0, n - 1))
    for i in range(n - 1):
        for k in range(m):
            diff[k] = co[i, k] - co[i + 1, k]
        dist[i] = _metric(diff)
        route[i] = cost[i] + cost[i + 1] - 2.0 * cost[lca[i]]
    return dist, route


@numba.njit(cache=True, nogil=True)
def _consecutive_lcas(vpar, work):  # type: ignore[no-untyped-def]  # pragma: no cover
    """lca[i]: the lowest common ancestor of visits i and i + 1 in the visit tree
    (vpar: each visit's parent, -1 for the root, visit 0; parents come first).

    Tarjan's offline algorithm (1979) in one depth-first walk along first-child /
    next-sibling links: a finished visit points toward its parent (path halving),
    so it leads to its deepest unfinished ancestor; when a visit finishes, its lca
    with a finished neighbour in visit order is where that neighbour leads.
    Near-linear time; work: (3, n) scratch of any integer type (int32 is faster).
    """
    n = vpar.shape[0]
    lca = np.empty(max(0, n - 1), dtype=np.int64)
    if n < 2:
        return lca
    first, sib, up = work[0], work[1], work[2]
    first[:n] = -1
    for i in range(n - 1, 0, -1):
        p = vpar[i]
        sib[i] = first[p]
        first[p] = i
    for i in range(n):
        up[i] = i  # itself while unfinished
    u = 0
    while first[u] >= 0:
        u = first[u]
    while True:  # u: finished
        for w in (u - 1, u + 1):
            if 0 <= w < n and up[w] != w:
                r = w
                while up[up[r]] != up[r]:
                    up[r] = up[up[r]]
                    r = up[r]
                lca[min(u, w)] = up[r]
        if u == 0:
            return lca
        p = vpar[u]
        up[u] = p
        if sib[u] >= 0:
            u = sib[u]
            while first[u] >= 0:
                u = first[u]
        else:
            u = p


@numba.njit(cache=True, nogil=True)
def _fsum(xs):  # type: ignore[no-untyped-def]  # pragma: no cover
    """math.fsum of an array of finite floats: the exact sum, rounded once (half to
    even), as math.fsum rounds it (tests compare the two on hard cases).

    The sum is kept exact as an integer count of 2^-1074 (the least subnormal) in
    32-bit limbs held in int64 (carries propagated every 2^28 terms): each term adds
    its 53-bit mantissa, shifted by its exponent, to three limbs. NaN if a term is
    not finite."""
    bits = xs.view(np.int64)
    acc = np.zeros(_LIMBS, dtype=np.int64)
    for i in range(bits.shape[0]):
        b = bits[i]
        e = (b >> 52) & 0x7FF
        mant = b & 0xFFFFFFFFFFFFF
        if e == 0x7FF:
            return np.nan
        if e:  # normal: (2^52 + fraction) * 2^(e - 1075)
            mant |= 1 << 52
            e -= 1
        k, r = e >> 5, e & 31
        lo = (mant & 0xFFFFFFFF) << r
        hi = (mant >> 32) << r
        c0, c1, c2 = lo & 0xFFFFFFFF, (lo >> 32) + (hi & 0xFFFFFFFF), hi >> 32
        if b < 0:
            acc[k] -= c0
            acc[k + 1] -= c1
            acc[k + 2] -= c2
        else:
            acc[k] += c0
            acc[k + 1] += c1
            acc[k + 2] += c2
        if (i & 0xFFFFFFF) == 0xFFFFFFF:
            _carry(acc)
    _carry(acc)
    sign = 1.0
    if acc[-1] < 0:
        sign = -1.0
        acc = -acc
        _carry(acc)
    t = _LIMBS - 1
    while t >= 0 and acc[t] == 0:
        t -= 1
    if t < 0:
        return 0.0
    top = 31
    while (acc[t] >> top) & 1 == 0:
        top -= 1
    high = 32 * t + top  # the highest bit set
    if high <= 52:  # exact
        v = 0
        for k in range(t, -1, -1):
            v = (v << 32) | acc[k]
        return sign * math.ldexp(float(v), -1074)
    mant = 0
    for pos in range(high, high - 53, -1):
        mant = (mant << 1) | ((acc[pos >> 5] >> (pos & 31)) & 1)
    g = high - 53
    guard = (acc[g >> 5] >> (g & 31)) & 1
    sticky = (acc[g >> 5] & ((1 << (g & 31)) - 1)) != 0
    for k in range(g >> 5):
        sticky = sticky or acc[k] != 0
    if guard and (sticky or mant & 1):
        mant += 1
    return sign * math.ldexp(float(mant), high - 52 - 1074)


_LIMBS = 72  # 2^-1074 .. 2^1024 and room for the carries


@numba.njit(cache=True, nogil=True, inline="always")
def _carry(acc):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Limbs 0..-2 into [0, 2^32), the rest carried up (the last keeps the sign)."""
    for k in range(acc.shape[0] - 1):
        c = acc[k] >> 32
        acc[k] -= c << 32
        acc[k + 1] += c
