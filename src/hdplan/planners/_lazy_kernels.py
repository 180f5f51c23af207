"""A* and BF with lazy sensing as compiled loops that come back to Python to sense.

The searches of :func:`hdplan.planners.astar.search_astar` and
:func:`hdplan.planners.bf.search_bf`, cell for cell, on flat C-order cell ids
(:mod:`hdplan.cellstore`). One compiled call runs expansions until one meets
neighbours the robot does not know: it reserves them in the sensor's store
(:meth:`hdplan.Sensor.flat_store`) and returns; Python asks the world about them in
one call (:meth:`hdplan.Sensor.answers_for`, one check each, in the order the plain
loop's ``sensor.sense`` asks) and calls again, and the kernel resumes that
expansion. It returns also when an array needs room, and at the end.

The search's nodes are a second :class:`~hdplan.cellstore.CellStore` (record i:
node i's cell id; its state byte: CLOSED) with g, parent and first-visit index per
node. Heap keys, tie rules and float operations are those of the Python loops
(:mod:`hdplan.planners._grid_kernels` shares them), so the results are identical;
``tests/test_speed_identity.py`` compares the two paths field by field.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hdplan.cellstore import OBS, CellStore, find_slot, grown, reserve_many
from hdplan.grid import LENGTH_TOL, Cell, neighbour_offsets_array, offset_costs
from hdplan.planners import _grid_kernels as G
from hdplan.planners.base import Problem, Trace, cells_of
from hdplan.result import Status
from hdplan.sensing import Sensor

# What a call returns.
DONE, SENSE, ROOM = 0, 1, 2
# Fields of the int64 state array.
PHASE, NODE, HEAP, COUNTER, EXPANSIONS, VISITS, STATUS, PENDING_N, LIMIT = range(9)
_CLOSED = 1


def search(planner: str, problem: Problem, sensor: Sensor) -> Trace:
    """A* (``planner="astar"``) or BF (``"bf"``, start != goal) on a lazy sensor whose
    cells have flat ids (:func:`hdplan.planners.base.lazy_flat` says when)."""
    ws = _Workspace(planner, problem, sensor)
    kernel = _astar if planner == "astar" else _bf
    store = sensor.flat_store()
    st = ws.st
    while True:
        code = kernel(*ws.args)
        if code == SENSE:
            records = ws.pend[: st[PENDING_N]].copy()
            cells = sensor.cells_of(store.keys[records])
            store.fill(records, sensor.answers_for(records, cells))
        elif code == ROOM:
            ws.make_room()
        else:
            break
    n_vis = int(st[VISITS])
    visits = ws.nodes.keys[ws.visits[:n_vis]]
    dist, route = G._visit_metrics(visits, ws.vpar[:n_vis], ws.shape, ws.sqrt)
    status = G._STATUS[int(st[STATUS])]
    path: list[Cell] = []
    if status is Status.SUCCESS:
        path = cells_of(ws.nodes.keys[_trace(ws.parent, int(st[NODE]))], problem.shape)
    expansions = int(st[EXPANSIONS])
    return Trace(
        status=status,
        path=path,
        motion=path,
        visited=cells_of(visits[:expansions] if planner == "bf" else visits, problem.shape),
        expansions=expansions,
        S_lb=math.fsum(dist.tolist()),
        S_route=math.fsum(route.tolist()) if n_vis >= 2 else 0.0,
    )


class _Workspace:
    """The kernel's arrays; :attr:`args` is their tuple, rebuilt when one grows."""

    def __init__(self, planner: str, problem: Problem, sensor: Sensor) -> None:
        m = problem.ndim
        offs = neighbour_offsets_array(m).astype(np.int64)
        self.k = len(offs)
        self.offsets = offs
        self.costs = np.asarray(offset_costs(m), dtype=np.float64)
        boxes = _box_neighbours(offs.tolist())
        self.boxes = np.zeros((self.k, max(1, max(map(len, boxes)))), dtype=np.int64)
        self.box_n = np.asarray([len(b) for b in boxes], dtype=np.int64)
        for i, b in enumerate(boxes):
            self.boxes[i, : len(b)] = b
        self.shape = np.asarray(problem.shape, dtype=np.int64)
        self.sqrt = np.sqrt(np.arange(m + 1, dtype=np.float64))
        self.goal = np.asarray(problem.goal, dtype=np.int64)
        self.goal_id = sensor.flat_id(problem.goal)
        self.corner_cutting = problem.corner_cutting
        self.sensor = sensor
        self.nb = np.zeros(self.k, dtype=np.int64)  # the expansion's neighbour ids
        self.obs = np.zeros(self.k, dtype=np.bool_)
        self.pend = np.zeros(self.k, dtype=np.int64)  # the records to sense
        self.coords = np.zeros((2, m), dtype=np.int64)  # scratch: a cell, a difference
        self.nodes = CellStore()
        self.nodes.reserve(np.array([sensor.flat_id(problem.start)], dtype=np.int64))
        n = len(self.nodes.keys)
        self.g = np.zeros(n)
        self.parent = np.full(n, -1, dtype=np.int64)
        self.first = np.zeros(n, dtype=np.int64)  # first-visit index + 1; 0: not visited
        self.visits = np.zeros(1024, dtype=np.int64)  # node per visit
        self.vpar = np.zeros(1024, dtype=np.int64)  # visit index of its parent
        self.hf, self.hh = np.zeros(1024), np.zeros(1024)
        self.hc, self.hv = np.zeros(1024, dtype=np.int64), np.zeros(1024, dtype=np.int64)
        h0 = _start_h(self.coords, problem.start, self.goal)
        # The heap's keys: (f, h, generation) for A*, (h, 0, generation) for BF.
        self.hf[0], self.hh[0], self.hv[0] = h0, h0 if planner == "astar" else 0.0, 0
        self.st = np.zeros(9, dtype=np.int64)
        self.st[HEAP], self.st[COUNTER] = 1, 1
        limit = problem.max_expansions
        self.st[LIMIT] = -1 if limit is None else limit
        self.tol = np.array([LENGTH_TOL, LENGTH_TOL * 1e-3])
        sensor.flat_store().reserve_room(self.k)
        self._build()

    def make_room(self) -> None:
        """Room for one more expansion in every array (doubling where short)."""
        st, k = self.st, self.k
        self.sensor.flat_store().reserve_room(k)
        self.nodes.reserve_room(k)
        n = len(self.nodes.keys)
        if n > len(self.g):
            self.g, self.first = grown(self.g, n), grown(self.first, n)
            self.parent = grown(self.parent, n)
        if st[HEAP] + k > len(self.hf):
            size = 2 * (int(st[HEAP]) + k)
            self.hf, self.hh = grown(self.hf, size), grown(self.hh, size)
            self.hc, self.hv = grown(self.hc, size), grown(self.hv, size)
        if st[VISITS] + 2 > len(self.visits):
            size = 2 * len(self.visits)
            self.visits, self.vpar = grown(self.visits, size), grown(self.vpar, size)
        self._build()

    def _build(self) -> None:
        s, nd = self.sensor.flat_store(), self.nodes
        self.args = (
            self.st, self.nb, self.obs, self.pend, self.coords,
            self.offsets, self.costs, self.boxes, self.box_n, self.shape,
            self.goal, self.goal_id, self.corner_cutting, self.tol,
            s.slots, s.keys, s.states, s.count,
            nd.slots, nd.keys, nd.states, nd.count,
            self.g, self.parent, self.first, self.visits, self.vpar,
            self.hf, self.hh, self.hc, self.hv,
        )  # fmt: skip


def _box_neighbours(offsets: list[list[int]]) -> list[list[int]]:
    """Per move k: the neighbour indices of its box cells other than its two ends (the
    corner rule), which are neighbours of the same cell (:func:`hdplan.grid.box_cells`)."""
    index = {tuple(o): i for i, o in enumerate(offsets)}
    out = []
    for o in offsets:
        axes = [a for a, x in enumerate(o) if x]
        cells = []
        for bits in range(1, (1 << len(axes)) - 1):
            part = [0] * len(o)
            for i, a in enumerate(axes):
                if bits >> i & 1:
                    part[a] = o[a]
            cells.append(index[tuple(part)])
        out.append(cells)
    return out


def _start_h(scratch: np.ndarray, start: Cell, goal: np.ndarray) -> float:
    scratch[1] = np.asarray(start, dtype=np.int64) - goal
    return float(G._metric(scratch[1].copy()))


# -- compiled parts -------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def _trace(parent: np.ndarray, node: int) -> np.ndarray:  # pragma: no cover
    """The nodes from the root to ``node`` along parent (-1 at the root)."""
    n, i = 1, node
    while parent[i] >= 0:
        i = parent[i]
        n += 1
    out = np.empty(n, dtype=np.int64)
    i = node
    for k in range(n - 1, -1, -1):
        out[k] = i
        i = parent[i]
    return out


@numba.njit(cache=True, nogil=True)
def _room(st, k, s_keys, s_slots, s_count, n_keys, n_slots, n_count, g, hf, visits):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether every array has room for one more expansion."""
    if s_count[0] + k > s_keys.shape[0] or 2 * (s_count[0] + k) > s_slots.shape[0]:
        return False
    if n_count[0] + k > g.shape[0] or 2 * (n_count[0] + k) > n_slots.shape[0]:
        return False
    return st[HEAP] + k <= hf.shape[0] and st[VISITS] + 2 <= visits.shape[0]


@numba.njit(cache=True, nogil=True)
def _neighbours(node, st, nb, pend, coords, offsets, shape, s_slots, s_keys, s_states, s_count, n_keys):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The neighbour ids of ``node`` into nb (-1 outside the grid), its cell into
    coords[0], the unknown ones reserved; True if there are some (st[PENDING_N])."""
    m = shape.shape[0]
    key = n_keys[node]
    for a in range(m - 1, -1, -1):
        coords[0, a] = key % shape[a]
        key //= shape[a]
    for k in range(offsets.shape[0]):
        nid = 0
        for a in range(m):
            x = coords[0, a] + offsets[k, a]
            if x < 0 or x >= shape[a]:
                nid = -1
                break
            nid = nid * shape[a] + x
        nb[k] = nid
    n = reserve_many(s_slots, s_keys, s_states, s_count, nb, pend)
    st[PENDING_N] = n
    return n > 0


@numba.njit(cache=True, nogil=True)
def _classify(nb, obs, s_slots, s_keys, s_states):  # type: ignore[no-untyped-def]  # pragma: no cover
    """obs[k]: whether neighbour k is Obs (outside the grid: Obs); all are known."""
    for k in range(nb.shape[0]):
        nid = nb[k]
        obs[k] = nid < 0 or s_states[s_slots[find_slot(s_slots, s_keys, nid)]] == OBS


@numba.njit(cache=True, nogil=True, inline="always")
def _can_move(k, obs, boxes, box_n, corner_cutting):  # type: ignore[no-untyped-def]  # pragma: no cover
    if obs[k]:
        return False
    if not corner_cutting:
        for j in range(box_n[k]):
            if obs[boxes[k, j]]:
                return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _node(n_slots, n_keys, n_states, n_count, nid):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The node of cell id nid, or -1-slot where it would go."""
    s = find_slot(n_slots, n_keys, nid)
    j = n_slots[s]
    return j if j >= 0 else -1 - s


@numba.njit(cache=True, nogil=True, inline="always")
def _add_node(n_slots, n_keys, n_states, n_count, where, nid):  # type: ignore[no-untyped-def]  # pragma: no cover
    j = n_count[0]
    n_count[0] = j + 1
    n_keys[j] = nid
    n_states[j] = 0
    n_slots[-1 - where] = j
    return j


@numba.njit(cache=True, nogil=True, inline="always")
def _h_of(coords, k, offsets, goal):  # type: ignore[no-untyped-def]  # pragma: no cover
    """d(neighbour k of the cell in coords[0], goal): hdplan.grid.distance."""
    for a in range(goal.shape[0]):
        coords[1, a] = coords[0, a] + offsets[k, a] - goal[a]
    return G._metric(coords[1])


@numba.njit(cache=True, nogil=True, inline="always")
def _visit(node, st, parent, first, visits, vpar):  # type: ignore[no-untyped-def]  # pragma: no cover
    i = st[VISITS]
    first[node] = i + 1
    visits[i] = node
    vpar[i] = first[parent[node]] - 1 if parent[node] >= 0 else -1
    st[VISITS] = i + 1


@numba.njit(cache=True, nogil=True)
def _astar(  # type: ignore[no-untyped-def]  # pragma: no cover
    st, nb, obs, pend, coords, offsets, costs, boxes, box_n, shape, goal, goal_id,
    corner_cutting, tol, s_slots, s_keys, s_states, s_count,
    n_slots, n_keys, n_states, n_count, g, parent, first, visits, vpar, hf, hh, hc, hv,
):  # fmt: skip
    """A* until it must sense (SENSE), needs room (ROOM) or ends (DONE, st[STATUS])."""
    k_all = offsets.shape[0]
    while True:
        if st[PHASE] == 0:
            if st[HEAP] == 0:
                st[STATUS] = G.NO_PATH
                return DONE
            if st[LIMIT] >= 0 and st[EXPANSIONS] >= st[LIMIT]:
                st[STATUS] = G.EXPANSION_LIMIT
                return DONE
            if not _room(st, k_all, s_keys, s_slots, s_count, n_keys, n_slots, n_count, g, hf, visits):
                return ROOM
            f, hp, p = hf[0], hh[0], hv[0]
            G._pop(hf, hh, hc, hv, st[HEAP])
            st[HEAP] -= 1
            if n_states[p] & _CLOSED or f > g[p] + hp + tol[0]:
                continue  # a stale heap entry
            n_states[p] |= _CLOSED
            st[EXPANSIONS] += 1
            if first[p] == 0:
                _visit(p, st, parent, first, visits, vpar)
            if n_keys[p] == goal_id:
                st[STATUS], st[NODE] = G.SUCCESS, p
                return DONE
            st[NODE] = p
            if _neighbours(p, st, nb, pend, coords, offsets, shape, s_slots, s_keys, s_states, s_count, n_keys):
                st[PHASE] = 1
                return SENSE
        st[PHASE] = 0
        p = st[NODE]
        _classify(nb, obs, s_slots, s_keys, s_states)
        gp = g[p]
        for k in range(k_all):
            if not _can_move(k, obs, boxes, box_n, corner_cutting):
                continue
            gn = gp + costs[k]
            j = _node(n_slots, n_keys, n_states, n_count, nb[k])
            if j >= 0 and g[j] <= gn + tol[1]:
                continue
            if j < 0:
                j = _add_node(n_slots, n_keys, n_states, n_count, j, nb[k])
            g[j] = gn
            parent[j] = p
            n_states[j] = 0  # re-opens an improved CLOSED node
            hn = _h_of(coords, k, offsets, goal)
            G._push(hf, hh, hc, hv, st[HEAP], gn + hn, hn, st[COUNTER], j)
            st[COUNTER] += 1
            st[HEAP] += 1


@numba.njit(cache=True, nogil=True)
def _bf(  # type: ignore[no-untyped-def]  # pragma: no cover
    st, nb, obs, pend, coords, offsets, costs, boxes, box_n, shape, goal, goal_id,
    corner_cutting, tol, s_slots, s_keys, s_states, s_count,
    n_slots, n_keys, n_states, n_count, g, parent, first, visits, vpar, hf, hh, hc, hv,
):  # fmt: skip
    """Best-first, as :func:`_astar`; start != goal. On success the goal is the last
    visit (after the expansions)."""
    k_all = offsets.shape[0]
    while True:
        if st[PHASE] == 0:
            if st[HEAP] == 0:
                st[STATUS] = G.NO_PATH
                return DONE
            if st[LIMIT] >= 0 and st[VISITS] >= st[LIMIT]:
                st[STATUS] = G.EXPANSION_LIMIT
                return DONE
            if not _room(st, k_all, s_keys, s_slots, s_count, n_keys, n_slots, n_count, g, hf, visits):
                return ROOM
            p = hv[0]
            G._pop(hf, hh, hc, hv, st[HEAP])
            st[HEAP] -= 1
            _visit(p, st, parent, first, visits, vpar)
            st[EXPANSIONS] += 1
            st[NODE] = p
            if _neighbours(p, st, nb, pend, coords, offsets, shape, s_slots, s_keys, s_states, s_count, n_keys):
                st[PHASE] = 1
                return SENSE
        st[PHASE] = 0
        p = st[NODE]
        _classify(nb, obs, s_slots, s_keys, s_states)
        for k in range(k_all):
            if nb[k] < 0:
                continue
            j = _node(n_slots, n_keys, n_states, n_count, nb[k])
            if j >= 0 or not _can_move(k, obs, boxes, box_n, corner_cutting):
                continue
            j = _add_node(n_slots, n_keys, n_states, n_count, j, nb[k])
            parent[j] = p
            if nb[k] == goal_id:
                st[STATUS], st[NODE] = G.SUCCESS, j
                _visit(j, st, parent, first, visits, vpar)
                return DONE
            G._push(hf, hh, hc, hv, st[HEAP], _h_of(coords, k, offsets, goal), 0.0, st[COUNTER], j)
            st[COUNTER] += 1
            st[HEAP] += 1
