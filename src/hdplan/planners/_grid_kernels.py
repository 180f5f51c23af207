"""A* and BF on a known grid as compiled loops (numba), cell for cell the Python ones.

When the whole occupancy grid is known (an eager sensor) nothing has to go back
to Python during the search, so :func:`hdplan.planners.astar.plan_astar` and
:func:`hdplan.planners.bf.plan_bf` hand it to these kernels; the Python heap loops
stay for lazy sensing. Cells are flat C-order ids; the neighbours of a cell come in
:func:`hdplan.grid.neighbour_offsets` order, the heap orders entries by the same
keys as the Python tuples ((f, h, generation) for A*, (h, generation) for BF, all
distinct), and every float is computed by the same operations in the same order
(:func:`hdplan.grid.distance`, g + step, the route lengths of the visit tree), so
the results are identical: the tests compare both paths on seeded maps.

Memory: up to 26 bytes per grid cell reached (g, parent, flags; zeroed pages are
mapped only when written) and a padded copy of the grid (1 byte per cell).
Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from hdplan.grid import LENGTH_TOL, neighbour_offsets_array, offset_costs
from hdplan.result import Status

if TYPE_CHECKING:  # base imports this module's result type the same way
    from hdplan.planners.base import Problem

# Status codes the kernels return.
NO_PATH, SUCCESS, EXPANSION_LIMIT = 0, 1, 2
_STATUS = {
    NO_PATH: Status.NO_PATH,
    SUCCESS: Status.SUCCESS,
    EXPANSION_LIMIT: Status.EXPANSION_LIMIT,
}
# A* cell states (bits).
_SEEN, _CLOSED = 1, 2


class GridSearch(NamedTuple):
    """What a kernel found: flat ids and the sums the metrics need.

    Attributes:
      status: SUCCESS, NO_PATH or EXPANSION_LIMIT.
      path: Flat ids from start to goal (empty without success).
      visits: Flat ids of the visits (expansions, BF: and the goal) in order.
      expansions: Number of expansions.
      S_lb: Sum of d(v_i, v_i+1) over consecutive visits (math.fsum).
      S_route: Sum of the visit-tree routes between consecutive visits (math.fsum).
    """

    status: Status
    path: npt.NDArray[np.int64]
    visits: npt.NDArray[np.int64]
    expansions: int
    S_lb: float
    S_route: float


def search(planner: str, occ: npt.NDArray[np.bool_], problem: Problem) -> GridSearch:
    """A* (``planner="astar"``, see :func:`hdplan.planners.astar.search_astar`) or
    best-first (``"bf"``, start != goal, see :func:`hdplan.planners.bf.search_bf`) on
    a known grid, True = Obs."""
    g = _Geometry(occ, problem.start, problem.goal)
    cc, limit = problem.corner_cutting, problem.max_expansions
    limit = -1 if limit is None else limit
    if planner == "astar":
        found = _astar(g.occ, g.shape, g.deltas, g.costs, g.boxes, g.box_n, g.start, g.goal,
                       g.goal_coords, cc, limit, LENGTH_TOL, LENGTH_TOL * 1e-3)  # fmt: skip
    else:
        found = _bf(g.occ, g.shape, g.deltas, g.boxes, g.box_n, g.start, g.goal,
                    g.goal_coords, cc, limit)  # fmt: skip
    return _finish(g, *found)


class _Geometry:
    """The grid flattened, and the neighbourhood as flat-id deltas."""

    def __init__(self, occ: npt.NDArray[np.bool_], start: tuple[int, ...], goal: tuple[int, ...]):
        m = occ.ndim
        # A border of Obs one cell wide: every neighbour of a grid cell is then a cell
        # of the padded grid, and the search needs no bounds tests (outside is Obs).
        padded = np.ones(tuple(n + 2 for n in occ.shape), dtype=np.bool_)
        padded[(slice(1, -1),) * m] = occ
        self.padded_shape = padded.shape
        self.occ = padded.reshape(-1)
        self.shape = np.asarray(padded.shape, dtype=np.int64)
        strides = np.ones(m, dtype=np.int64)
        for k in range(m - 2, -1, -1):
            strides[k] = strides[k + 1] * self.shape[k + 1]
        self.strides = strides
        offs = neighbour_offsets_array(m).astype(np.int64)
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

    def unpad(self, flat: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        """Padded flat ids as flat ids of the grid itself."""
        coords = np.unravel_index(flat, self.padded_shape)
        inner = tuple(n - 2 for n in self.padded_shape)
        return np.asarray(np.ravel_multi_index(tuple(c - 1 for c in coords), inner), dtype=np.int64)


def _finish(
    g: _Geometry,
    status: int,
    path: npt.NDArray[np.int64],
    visits: npt.NDArray[np.int64],
    vpar: npt.NDArray[np.int64],
    expansions: int,
) -> GridSearch:
    dist, route = _visit_metrics(visits, vpar, g.shape, g.sqrt)
    return GridSearch(
        status=_STATUS[int(status)],
        path=g.unpad(path),
        visits=g.unpad(visits),
        expansions=int(expansions),
        S_lb=math.fsum(dist.tolist()),
        S_route=math.fsum(route.tolist()) if len(visits) >= 2 else 0.0,
    )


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
def _less(f: np.ndarray, h: np.ndarray, c: np.ndarray, i: int, j: int) -> bool:  # pragma: no cover
    if f[i] != f[j]:
        return f[i] < f[j]
    if h[i] != h[j]:
        return h[i] < h[j]
    return c[i] < c[j]


@numba.njit(cache=True, nogil=True, inline="always")
def _push(f, h, c, v, n, fi, hi, ci, vi):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Put entry (fi, hi, ci, vi) into the heap of n entries (room for n + 1)."""
    pos = n
    while pos > 0:
        up = (pos - 1) >> 1
        if fi < f[up] or (fi == f[up] and (hi < h[up] or (hi == h[up] and ci < c[up]))):
            f[pos], h[pos], c[pos], v[pos] = f[up], h[up], c[up], v[up]
            pos = up
        else:
            break
    f[pos], h[pos], c[pos], v[pos] = fi, hi, ci, vi


@numba.njit(cache=True, nogil=True, inline="always")
def _pop(f, h, c, v, n):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Remove the top of the heap of n entries (it is read before); n - 1 remain."""
    n -= 1
    if n == 0:
        return
    fi, hi, ci, vi = f[n], h[n], c[n], v[n]
    pos = 0
    while True:
        a = 2 * pos + 1
        if a >= n:
            break
        b = a + 1
        s = b if b < n and _less(f, h, c, b, a) else a
        if f[s] < fi or (f[s] == fi and (h[s] < hi or (h[s] == hi and c[s] < ci))):
            f[pos], h[pos], c[pos], v[pos] = f[s], h[s], c[s], v[s]
            pos = s
        else:
            break
    f[pos], h[pos], c[pos], v[pos] = fi, hi, ci, vi


@numba.njit(cache=True, nogil=True)
def _grow_f(a: np.ndarray) -> np.ndarray:  # pragma: no cover
    out = np.empty(2 * a.shape[0], dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _neighbour(p, k, deltas, occ, boxes, box_n, corner_cutting):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Flat id of neighbour k of p if the robot may step there, else -1 (padded grid)."""
    n = p + deltas[k]
    if occ[n]:
        return -1
    if not corner_cutting:
        for j in range(box_n[k]):
            if occ[p + boxes[k, j]]:
                return -1
    return n


@numba.njit(cache=True, nogil=True, inline="always")
def _h(n, shape, goal_coords, nc, diff):  # type: ignore[no-untyped-def]  # pragma: no cover
    _decode(n, shape, nc)
    for a in range(shape.shape[0]):
        diff[a] = nc[a] - goal_coords[a]
    return _metric(diff)


@numba.njit(cache=True, nogil=True)
def _trace(parent: np.ndarray, goal: int) -> np.ndarray:  # pragma: no cover
    n = 1
    i = goal
    while parent[i] > 0:
        i = parent[i] - 1
        n += 1
    out = np.empty(n, dtype=np.int64)
    i = goal
    for k in range(n - 1, -1, -1):
        out[k] = i
        i = parent[i] - 1
    return out


@numba.njit(cache=True, nogil=True)
def _astar(  # type: ignore[no-untyped-def]  # pragma: no cover
    occ,
    shape,
    deltas,
    costs,
    boxes,
    box_n,
    start,
    goal,
    goal_coords,
    corner_cutting,
    max_expansions,
    tol,
    tol_improve,
):
    size = occ.shape[0]
    m = shape.shape[0]
    # Zeroed (or unread) until a cell is reached, so the OS maps the pages lazily: a
    # short search in a large grid touches little memory. Ids are stored plus one.
    g = np.empty(size)  # read only where state has SEEN
    parent = np.zeros(size, dtype=np.int64)  # parent + 1; 0: none
    state = np.zeros(size, dtype=np.uint8)  # SEEN | CLOSED
    visit_index = np.zeros(size, dtype=np.int64)  # visit + 1; 0: not visited
    visits = np.empty(1024, dtype=np.int64)
    vpar = np.empty(1024, dtype=np.int64)
    n_visits = 0
    hf = np.empty(1024)
    hh = np.empty(1024)
    hc = np.empty(1024, dtype=np.int64)
    hv = np.empty(1024, dtype=np.int64)
    nc = np.empty(m, dtype=np.int64)
    diff = np.empty(m, dtype=np.int64)
    counter = 0
    h0 = _h(start, shape, goal_coords, nc, diff)
    g[start] = 0.0
    state[start] = _SEEN
    hf[0], hh[0], hc[0], hv[0] = h0, h0, counter, start
    counter += 1
    n_heap = 1
    status = NO_PATH
    expansions = 0
    path = np.empty(0, dtype=np.int64)
    while n_heap > 0:
        if max_expansions >= 0 and expansions >= max_expansions:
            status = EXPANSION_LIMIT
            break
        f, hp, p = hf[0], hh[0], hv[0]
        _pop(hf, hh, hc, hv, n_heap)
        n_heap -= 1
        if state[p] & _CLOSED or f > g[p] + hp + tol:
            continue
        state[p] |= _CLOSED
        expansions += 1
        if visit_index[p] == 0:
            if n_visits == visits.shape[0]:
                visits = _grow_f(visits)
                vpar = _grow_f(vpar)
            visit_index[p] = n_visits + 1
            visits[n_visits] = p
            vpar[n_visits] = visit_index[parent[p] - 1] - 1 if parent[p] > 0 else -1
            n_visits += 1
        if p == goal:
            status = SUCCESS
            path = _trace(parent, goal)
            break
        gp = g[p]
        for k in range(deltas.shape[0]):
            n = _neighbour(p, k, deltas, occ, boxes, box_n, corner_cutting)
            if n < 0:
                continue
            gn = gp + costs[k]
            if state[n] & _SEEN and g[n] <= gn + tol_improve:
                continue
            g[n] = gn
            parent[n] = p + 1
            state[n] = _SEEN  # re-opens an improved CLOSED cell
            hn = _h(n, shape, goal_coords, nc, diff)
            if n_heap == hf.shape[0]:
                hf, hh, hc, hv = _grow_f(hf), _grow_f(hh), _grow_f(hc), _grow_f(hv)
            _push(hf, hh, hc, hv, n_heap, gn + hn, hn, counter, n)
            counter += 1
            n_heap += 1
    return status, path, visits[:n_visits].copy(), vpar[:n_visits].copy(), expansions


@numba.njit(cache=True, nogil=True)
def _bf(  # type: ignore[no-untyped-def]  # pragma: no cover
    occ,
    shape,
    deltas,
    boxes,
    box_n,
    start,
    goal,
    goal_coords,
    corner_cutting,
    max_expansions,
):
    size = occ.shape[0]
    m = shape.shape[0]
    parent = np.zeros(size, dtype=np.int64)  # parent + 1; 0: none (pages mapped lazily)
    seen = np.zeros(size, dtype=np.bool_)
    visit_index = np.zeros(size, dtype=np.int64)  # visit + 1
    visits = np.empty(1024, dtype=np.int64)
    vpar = np.empty(1024, dtype=np.int64)
    n_visits = 0
    hf = np.empty(1024)
    hh = np.zeros(1024)
    hc = np.empty(1024, dtype=np.int64)
    hv = np.empty(1024, dtype=np.int64)
    nc = np.empty(m, dtype=np.int64)
    diff = np.empty(m, dtype=np.int64)
    counter = 0
    seen[start] = True
    hf[0], hc[0], hv[0] = _h(start, shape, goal_coords, nc, diff), counter, start
    counter += 1
    n_heap = 1
    status = NO_PATH
    path = np.empty(0, dtype=np.int64)
    while status == NO_PATH and n_heap > 0:
        if max_expansions >= 0 and n_visits >= max_expansions:
            status = EXPANSION_LIMIT
            break
        p = hv[0]
        _pop(hf, hh, hc, hv, n_heap)
        n_heap -= 1
        if n_visits == visits.shape[0]:
            visits = _grow_f(visits)
            vpar = _grow_f(vpar)
        visit_index[p] = n_visits + 1
        visits[n_visits] = p
        vpar[n_visits] = visit_index[parent[p] - 1] - 1 if parent[p] > 0 else -1
        n_visits += 1
        for k in range(deltas.shape[0]):
            n = _neighbour(p, k, deltas, occ, boxes, box_n, corner_cutting)
            if n < 0 or seen[n]:
                continue
            seen[n] = True
            parent[n] = p + 1
            if n == goal:
                status = SUCCESS
                path = _trace(parent, goal)
                break
            if n_heap == hf.shape[0]:
                hf, hh, hc, hv = _grow_f(hf), _grow_f(hh), _grow_f(hc), _grow_f(hv)
            _push(hf, hh, hc, hv, n_heap, _h(n, shape, goal_coords, nc, diff), 0.0, counter, n)
            counter += 1
            n_heap += 1
    expansions = n_visits
    if status == SUCCESS:  # the goal is the last visit
        if n_visits == visits.shape[0]:
            visits = _grow_f(visits)
            vpar = _grow_f(vpar)
        visits[n_visits] = goal
        vpar[n_visits] = visit_index[parent[goal] - 1] - 1
        n_visits += 1
    return status, path, visits[:n_visits].copy(), vpar[:n_visits].copy(), expansions


@numba.njit(cache=True, nogil=True)
def _visit_metrics(visits, vpar, shape, sqrt):  # type: ignore[no-untyped-def]  # pragma: no cover
    """d(v_i, v_i+1) and the visit-tree route v_i -> v_i+1, as hdplan computes them."""
    n = visits.shape[0]
    m = shape.shape[0]
    cost = np.zeros(n)
    depth = np.zeros(n, dtype=np.int64)
    a = np.empty(m, dtype=np.int64)
    b = np.empty(m, dtype=np.int64)
    diff = np.empty(m, dtype=np.int64)
    for i in range(1, n):
        j = vpar[i]
        _decode(visits[i], shape, a)
        _decode(visits[j], shape, b)
        changed = 0
        for k in range(m):
            if a[k] != b[k]:
                changed += 1
        cost[i] = cost[j] + sqrt[changed]
        depth[i] = depth[j] + 1
    # Skew-binary jump pointers (Myers 1983), one per visit: the lca of two visits in
    # O(log depth) steps without a lifting table. A jump's depth depends on the depth
    # alone, so two visits of equal depth jump to equal depths.
    par = vpar.copy()
    jump = np.zeros(n, dtype=np.int64)
    if n > 0:
        par[0] = 0  # the root is its own parent and jump
    for i in range(1, n):
        p = par[i]
        q = jump[p]
        jump[i] = jump[q] if depth[p] - depth[q] == depth[q] - depth[jump[q]] else p
    dist = np.empty(max(0, n - 1))
    route = np.empty(max(0, n - 1))
    for i in range(n - 1):
        _decode(visits[i], shape, a)
        _decode(visits[i + 1], shape, b)
        for k in range(m):
            diff[k] = a[k] - b[k]
        dist[i] = _metric(diff)
        x, y = i, i + 1
        if depth[x] < depth[y]:
            x, y = y, x
        while depth[x] > depth[y]:
            x = jump[x] if depth[jump[x]] >= depth[y] else par[x]
        while x != y:
            if jump[x] != jump[y]:
                x, y = jump[x], jump[y]
            else:
                x, y = par[x], par[y]
        route[i] = cost[i] + cost[i + 1] - 2.0 * cost[x]
    return dist, route
