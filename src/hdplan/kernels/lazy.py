"""A* and BF with lazy sensing as compiled loops that come back to Python to sense.

The searches of :func:`hdplan.planners.astar.search_astar` and
:func:`hdplan.planners.bf.search_bf`, cell for cell, on flat C-order cell ids
(:mod:`hdplan.cellstore`). One compiled call runs expansions until one meets
neighbours the robot does not know: it reserves them in the sensor's store
(:meth:`hdplan.Sensor.flat_store`) and returns; Python asks the world about them in
one call (:meth:`hdplan.Sensor.answers_for`, one check each, in the order the plain
loop's ``sensor.sense`` asks) and calls again, and the kernel resumes that
expansion. On a world with a compiled checker (:mod:`hdplan.mujoco.native`, a lazy
:class:`hdplan.MujocoWorld`) the kernel checks up to 64 such cells itself and goes on.
It returns also when an array needs room, under a time limit before the expansions
at which the Python loops read the clock, and at the end.

The search's nodes are a second :class:`~hdplan.cellstore.CellStore` (record i:
node i's cell id; its state byte: CLOSED) with g, parent and first-visit index per
node. Heap keys, tie rules and float operations are those of the Python loops (the
heap of :mod:`hdplan.kernels.heap` and the metric of :mod:`hdplan.kernels.metric`,
which :mod:`hdplan.kernels.grid` shares), so the results are identical;
``tests/test_speed_identity.py`` compares the two paths field by field. The Python
loops are reached with ``hdplan.plan(..., compiled=False)``; the njit code is not
measured by coverage, its twins are.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hdplan.cellstore import FREE, OBS, CellStore, find_slot, grown, reserve_one
from hdplan.grid import LENGTH_TOL, Cell, neighbour_offsets_array, offset_costs
from hdplan.kernels import cache as kernel_cache
from hdplan.kernels import grid as G
from hdplan.kernels import heap as H
from hdplan.kernels import metric
from hdplan.mujoco.native import ENABLED, MAX_CELLS, NO_CHECKER, check_cells
from hdplan.problem import Budget, Problem, Trace, cells_of
from hdplan.result import Status
from hdplan.sensing import Sensor

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

# What a call returns.
DONE, SENSE, ROOM, CLOCK = 0, 1, 2, 3
# Fields of the state (the first NST entries of the work array). CLOCK_EVERY: with a
# time limit, the kernel returns CLOCK before the expansions at which the Python
# loops read the clock (Budget.EXPANSIONS_PER_CHECK); CLOCKED: the last such + 1.
PHASE, NODE, HEAP, COUNTER, EXPANSIONS, VISITS, STATUS, PENDING_N, LIMIT = range(9)
CLOCK_EVERY, CLOCKED = 9, 10
# Cells the kernel checked itself (a world's compiled checker, hdplan.mujoco.native).
CHECKED = 11
NST = 16
# Entries of the problem array: the goal's id, the corner rule, A* (else BF), m, then
# the shape and the goal cell.
GOAL_ID, CORNER_CUTTING, ASTAR, NDIM, SHAPE = range(5)
_CLOSED = 1


def search(planner: str, problem: Problem, sensor: Sensor) -> Trace:
    """A* (``planner="astar"``) or BF (``"bf"``, start != goal) on a lazy sensor whose
    cells have flat ids (:func:`hdplan.planners.compiled.lazy_flat` says when)."""
    budget = Budget(problem, wrap_up=0.2)  # as the Python loops
    ws = _Workspace(planner, problem, sensor)
    st, pend, ans, pcells, args = ws.st, ws.pend, ws.ans, ws.pcells, ws.args
    if budget.deadline is not None:
        st[CLOCK_EVERY] = Budget.EXPANSIONS_PER_CHECK
    answers_for = sensor.answers_for
    stopped: Status | None = None
    try:
        while True:
            code = _search(*args)
            if code == SENSE:  # the kernel stores the answers when it resumes
                n = int(st[PENDING_N])
                ans[:n] = answers_for(pend[:n], pcells[:n])
            elif code == ROOM:
                ws.make_room()
                args = ws.args
            elif code == CLOCK:
                stopped = budget.exceeded(int(st[EXPANSIONS]))
                if stopped is not None:
                    break
            else:
                break
    finally:  # the cells the kernel checked itself are in the store: count them
        sensor.count_compiled(int(st[CHECKED]))
    n_vis = int(st[VISITS])
    keys = ws.nodes.keys
    visits = keys[ws.vis[:n_vis, 0]]
    vpar = np.ascontiguousarray(ws.vis[:n_vis, 1])
    dist, route = metric.visit_metrics(visits, vpar, ws.prob[SHAPE : SHAPE + problem.ndim], ws.sqrt)
    status = stopped or G._STATUS[int(st[STATUS])]
    path: list[Cell] = []
    if status is Status.SUCCESS:
        path = cells_of(keys[_trace(ws.link, int(st[NODE]))], problem.shape)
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
    """The kernel's arrays, few of them (each argument of a compiled call costs time
    to unbox); :attr:`args` is their tuple, rebuilt when one grows.

    Attributes:
      work: int64 scratch: the state (NST), the expansion's neighbour ids (K), the
        records to sense (K), Obs per neighbour (K), the world's answers (K), each
        neighbour's record in the store (K), the cells to sense (K x m), two cells (2 x m).
      table: (K, m + W + 1) int64 per move: its offset, the neighbour indices of its
        box cells (the corner rule), their number.
      prob: int64: GOAL_ID, CORNER_CUTTING, ASTAR, NDIM, the shape, the goal cell.
      fl: float: the two tolerances, the move costs (K).
      g, link (parent node, first-visit index + 1), vis (node, visit index of its
        parent), heap (rows f, h, generation, node; float64, :mod:`hdplan.kernels.heap`): per
        node, visit, entry.
    """

    def __init__(self, planner: str, problem: Problem, sensor: Sensor) -> None:
        m = problem.ndim
        offs = neighbour_offsets_array(m).astype(np.int64)
        k = self.k = len(offs)
        boxes = _box_neighbours(offs.tolist())
        width = max(1, max(map(len, boxes)))
        self.table = np.zeros((k, m + width + 1), dtype=np.int64)
        self.table[:, :m] = offs
        for i, b in enumerate(boxes):
            self.table[i, m : m + len(b)] = b
            self.table[i, -1] = len(b)
        self.prob = np.asarray(
            [sensor.flat_id(problem.goal), problem.corner_cutting, planner == "astar", m,
             *problem.shape, *problem.goal], dtype=np.int64,
        )  # fmt: skip
        self.fl = np.concatenate([[LENGTH_TOL, LENGTH_TOL * 1e-3], offset_costs(m)])
        self.sqrt = np.sqrt(np.arange(m + 1, dtype=np.float64))
        self.sensor = sensor
        self.work = np.zeros(NST + 5 * k + k * m + 2 * m, dtype=np.int64)
        self.st = self.work[:NST]
        self.pend = self.work[NST + k : NST + 2 * k]
        self.ans = self.work[NST + 3 * k : NST + 4 * k]
        self.pcells = self.work[NST + 5 * k : NST + 5 * k + k * m].reshape(k, m)
        self.nodes = CellStore()
        self.nodes.reserve(np.array([sensor.flat_id(problem.start)], dtype=np.int64))
        n = len(self.nodes.keys)
        self.g = np.zeros(n)
        self.link = np.zeros((n, 2), dtype=np.int64)
        self.link[0, 0] = -1  # the root has no parent
        self.vis = np.zeros((1024, 2), dtype=np.int64)
        self.heap = np.zeros((1024, 4))
        h0 = metric.metric(np.subtract(problem.start, problem.goal, dtype=np.int64))
        # The heap's keys: (f, h, generation) for A*, (h, 0, generation) for BF; the
        # start is generation 0, node 0.
        self.heap[0, :2] = h0, h0 if planner == "astar" else 0.0
        self.st[HEAP], self.st[COUNTER] = 1, 1
        self.st[LIMIT] = -1 if problem.max_expansions is None else problem.max_expansions
        sensor.flat_store().reserve_room(k)
        # The world's check for the kernel to call itself, else it returns SENSE.
        self.checker = sensor.compiled_checker() or NO_CHECKER
        self._build()

    def make_room(self) -> None:
        """Room for one more expansion in every array (doubling where short)."""
        st, k = self.st, self.k
        self.sensor.flat_store().reserve_room(k)
        self.nodes.reserve_room(k)
        n = len(self.nodes.keys)
        if n > len(self.g):
            self.g, self.link = grown(self.g, n), _grown_rows(self.link, n)
        if st[HEAP] + k > len(self.heap):
            self.heap = _grown_rows(self.heap, 2 * (int(st[HEAP]) + k))
        if st[VISITS] + 2 > len(self.vis):
            self.vis = _grown_rows(self.vis, 2 * len(self.vis))
        self._build()

    def _build(self) -> None:
        s, nd = self.sensor.flat_store(), self.nodes
        self.args = (
            self.work, self.table, self.prob, self.fl,
            s.slots, s.keys, s.states, s.count, nd.slots, nd.keys, nd.states, nd.count,
            self.g, self.link, self.vis, self.heap,
            self.checker.ints, self.checker.floats, self.checker.qpos, self.checker.occ,
        )  # fmt: skip


def _grown_rows(a: np.ndarray, size: int) -> np.ndarray:
    """A zeroed (size, ...) array holding a's rows first (:func:`hdplan.cellstore.grown`)."""
    out = np.zeros((size, *a.shape[1:]), dtype=a.dtype)
    out[: len(a)] = a
    return out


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


# -- compiled parts -------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def _trace(link: np.ndarray, node: int) -> np.ndarray:  # pragma: no cover
    """The nodes from the root to ``node`` along the parents (link[:, 0], -1 at the root)."""
    n, i = 1, node
    while link[i, 0] >= 0:
        i = link[i, 0]
        n += 1
    out = np.empty(n, dtype=np.int64)
    i = node
    for k in range(n - 1, -1, -1):
        out[k] = i
        i = link[i, 0]
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _views(work, table, prob):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The parts of the work, move and problem arrays (see :class:`_Workspace`)."""
    k = table.shape[0]
    m = prob[NDIM]
    width = table.shape[1] - m - 1
    st = work[:NST]
    nb = work[NST : NST + k]
    pend = work[NST + k : NST + 2 * k]
    obs = work[NST + 2 * k : NST + 3 * k]
    ans = work[NST + 3 * k : NST + 4 * k]
    rec = work[NST + 4 * k : NST + 5 * k]
    pcells = work[NST + 5 * k : NST + 5 * k + k * m].reshape((k, m))
    coords = work[NST + 5 * k + k * m : NST + 5 * k + k * m + 2 * m].reshape((2, m))
    offsets, boxes, box_n = table[:, :m], table[:, m : m + width], table[:, m + width]
    shape, goal = prob[SHAPE : SHAPE + m], prob[SHAPE + m : SHAPE + 2 * m]
    return st, nb, pend, obs, ans, rec, pcells, coords, offsets, boxes, box_n, shape, goal


@numba.njit(cache=True, nogil=True, inline="always")
def _room(st, k, s_keys, s_slots, s_count, n_slots, n_count, g, heap, vis):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether every array has room for one more expansion."""
    if s_count[0] + k > s_keys.shape[0] or 2 * (s_count[0] + k) > s_slots.shape[0]:
        return False
    if n_count[0] + k > g.shape[0] or 2 * (n_count[0] + k) > n_slots.shape[0]:
        return False
    return st[HEAP] + k <= heap.shape[0] and st[VISITS] + 2 <= vis.shape[0]


@numba.njit(cache=True, nogil=True, inline="always")
def _neighbours(  # type: ignore[no-untyped-def]  # pragma: no cover
    node, st, nb, rec, pend, pcells, coords, offsets, shape, s_slots, s_keys, s_states, s_count,
    n_keys,
):  # fmt: skip
    """The neighbour ids of ``node`` into nb (-1 outside the grid), their records in the
    store into rec, its cell into coords[0]; the unknown ones reserved as
    :func:`hdplan.cellstore.reserve_many` does (pend, their cells pcells); True if any."""
    m = shape.shape[0]
    metric.decode(n_keys[node], shape, coords[0])
    for k in range(offsets.shape[0]):
        nid = 0
        for a in range(m):
            x = coords[0, a] + offsets[k, a]
            if x < 0 or x >= shape[a]:
                nid = -1
                break
            nid = nid * shape[a] + x
        nb[k] = nid
    n = 0
    for k in range(offsets.shape[0]):  # reserve_many, keeping each neighbour's record
        nid = nb[k]
        if nid < 0:
            rec[k] = -1
            continue
        j = reserve_one(s_slots, s_keys, s_states, s_count, nid)
        if j >= 0:
            rec[k] = j
            continue
        rec[k] = pend[n] = -1 - j
        metric.decode(nid, shape, pcells[n])
        n += 1
    st[PENDING_N] = n
    return n > 0


@numba.njit(cache=True, nogil=True, inline="always")
def _classify(st, rec, obs, pend, ans, s_states):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Store the answers for the records sensed; obs[k]: whether neighbour k is Obs."""
    for i in range(st[PENDING_N]):
        s_states[pend[i]] = OBS if ans[i] else FREE
    st[PENDING_N] = 0
    for k in range(rec.shape[0]):
        obs[k] = rec[k] < 0 or s_states[rec[k]] == OBS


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
def _node(n_slots, n_keys, nid):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The node of cell id nid, or -1 - the slot where it would go."""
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
    return metric.metric(coords[1])


@numba.njit(cache=True, nogil=True, inline="always")
def _visit(node, st, link, vis):  # type: ignore[no-untyped-def]  # pragma: no cover
    i = st[VISITS]
    link[node, 1] = i + 1
    vis[i, 0] = node
    par = link[node, 0]
    vis[i, 1] = link[par, 1] - 1 if par >= 0 else -1
    st[VISITS] = i + 1


@numba.njit(cache=True, nogil=True)
def _search(  # type: ignore[no-untyped-def]  # pragma: no cover
    work, table, prob, fl, s_slots, s_keys, s_states, s_count,
    n_slots, n_keys, n_states, n_count, g, link, vis, heap, ck_ints, ck_floats, qpos, ck_occ,
):  # fmt: skip
    """A* or BF (prob[ASTAR]) until it must sense (SENSE), needs room (ROOM) or ends
    (DONE, st[STATUS]). BF: start != goal; on success the goal is its last visit.
    With a compiled checker (ck_ints[ENABLED]) it checks up to ck_ints[MAX_CELLS]
    unknown cells itself (st[CHECKED] counts them) and returns SENSE only for more."""
    st, nb, pend, obs, ans, rec, pcells, coords, offsets, boxes, box_n, shape, goal = _views(
        work, table, prob
    )
    k_all, goal_id, cc = offsets.shape[0], prob[GOAL_ID], prob[CORNER_CUTTING] != 0
    astar = prob[ASTAR] != 0
    tol, tol_improve, costs = fl[0], fl[1], fl[2:]
    while True:
        if st[PHASE] == 0:
            if st[HEAP] == 0:
                st[STATUS] = G.NO_PATH
                return DONE
            if st[LIMIT] >= 0 and st[EXPANSIONS] >= st[LIMIT]:
                st[STATUS] = G.EXPANSION_LIMIT
                return DONE
            e = st[EXPANSIONS]
            if st[CLOCK_EVERY] > 0 and e % st[CLOCK_EVERY] == 0 and st[CLOCKED] != e + 1:
                st[CLOCKED] = e + 1
                return CLOCK  # Python reads the clock, then calls again
            if not _room(st, k_all, s_keys, s_slots, s_count, n_slots, n_count, g, heap, vis):
                return ROOM
            f, hp, p = heap[0, 0], heap[0, 1], int(heap[0, 3])
            H.pop(heap, st[HEAP])
            st[HEAP] -= 1
            if astar and (n_states[p] & _CLOSED or f > g[p] + hp + tol):
                continue  # a stale heap entry
            n_states[p] |= _CLOSED
            st[EXPANSIONS] += 1
            if link[p, 1] == 0:  # BF expands a node once, A* may again
                _visit(p, st, link, vis)
            if n_keys[p] == goal_id:  # A* only: BF stops when it generates the goal
                st[STATUS], st[NODE] = G.SUCCESS, p
                return DONE
            st[NODE] = p
            if _neighbours(p, st, nb, rec, pend, pcells, coords, offsets, shape,
                           s_slots, s_keys, s_states, s_count, n_keys):  # fmt: skip
                n = st[PENDING_N]
                if ck_ints[ENABLED] == 0 or n > ck_ints[MAX_CELLS]:
                    st[PHASE] = 1
                    return SENSE
                check_cells(ck_ints, ck_floats, qpos, ck_occ, pcells, n, ans)
                st[CHECKED] += n
        st[PHASE] = 0
        p = st[NODE]
        _classify(st, rec, obs, pend, ans, s_states)
        gp = g[p]
        for k in range(k_all):
            # The move rule, then the node (the Python loops test BF's "seen" first:
            # both are plain tests, so either order gives the same generation).
            if not _can_move(k, obs, boxes, box_n, cc):
                continue
            j = _node(n_slots, n_keys, nb[k])
            if astar:  # g + step, a node reached more cheaply redirected
                gn = gp + costs[k]
                if j >= 0 and g[j] <= gn + tol_improve:
                    continue
            elif j >= 0:
                continue  # BF: a node is generated once
            if j < 0:
                j = _add_node(n_slots, n_keys, n_states, n_count, j, nb[k])
            link[j, 0] = p
            if not astar and nb[k] == goal_id:
                st[STATUS], st[NODE] = G.SUCCESS, j
                _visit(j, st, link, vis)
                return DONE
            hn = _h_of(coords, k, offsets, goal)
            if astar:
                g[j] = gn
                n_states[j] = 0  # re-opens an improved CLOSED node
                H.push(heap, st[HEAP], gn + hn, hn, st[COUNTER], j)
            else:
                H.push(heap, st[HEAP], hn, 0.0, st[COUNTER], j)
            st[COUNTER] += 1
            st[HEAP] += 1
