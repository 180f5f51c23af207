"""D* Lite's search as compiled loops (numba), vertex for vertex the Python one.

:class:`hdplan.planners.dstar_loop.DStarLiteRun` keeps g, rhs, the queue's live keys and
the belief in dicts; on a grid whose padded cells fit dense arrays (:data:`MAX_CELLS`)
:class:`hdplan.planners.dstar_arrays.CompiledRun` keeps them in arrays over the
padded grid and runs ComputeShortestPath (:func:`compute`), the edge updates after a
sensing (:func:`update_edges`, with the plan test :meth:`blocks_plan
<hdplan.planners.dstar_loop.DStarLiteRun.blocks_plan>`) and the robot's next cell
(:func:`best_move`) here; the robot's loop and its sensing stay in Python.

Every cost is an integer (units of 2^-32 cell) in both, so the keys are the same
numbers; infinity is :data:`INF`, and a sum with it stays :data:`INF` where the Python
sum with ``math.inf`` does. The queue is the binary heap of :mod:`hdplan.kernels.heap`,
rows (k1, k2, vertex, vertex);
a row is live when it equals the vertex's live key (``vert[u, K1] - 1, vert[u, K2]``), where the
Python loop asks for the very tuple stored in ``entry``. The two agree: a live key
is always in the heap, and rows with the same values belong to one vertex and are
interchangeable, so whichever of them comes first is processed with the same values
and the others are skipped, in both. Rows of distinct values pop in value order in
any heap. The belief per cell (``flags``, two bits) mirrors the Python ``_Belief``
dict: UNKNOWN (not read yet: Free unless the sensor knows Obs, which the caller
writes as OBS when it learns it), FREE (read as Free) and OBS; every read here marks
an UNKNOWN cell FREE, at the same reads as the Python loop, since which cells were
read decides which cells a later sensing reports as changed.

A call returns DONE, ROOM (the heap needs room for one more expansion: the caller
grows it and calls again), CLOCK (with a time limit, before the expansions at which
the Python loop reads the clock: the caller asks the Budget and calls again, the
expansion then goes on) or LIMIT (the expansion limit). Compiled once and cached on
disk (``cache=True``). The Python twin (``hdplan.plan(..., compiled=False)``) is
:class:`~hdplan.planners.dstar_loop.DStarLiteRun`; the njit code is not measured by
coverage, the twin is.
"""

from __future__ import annotations

import numba
import numpy as np

from hdplan.kernels import cache as kernel_cache
from hdplan.kernels import heap as H

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

#: The padded grids that get dense arrays (41 bytes a padded cell, zeroed memory mapped
#: where written: a short run in a large grid touches little); larger ones run
#: on the Python dicts.
MAX_CELLS = 2**26
#: Infinity of g, rhs and keys; finite values stay below 2^61.
INF = 2**62
# What compute() returns.
DONE, ROOM, CLOCK, LIMIT = 0, 1, 2, 3
# Columns of vert: g and rhs (stored as INF - value: zeroed rows are INF), the live
# key (stored as k1 + 1, k2; K1 = 0: none), so that the arrays start as zeroed
# memory, mapped only where written.
G, RHS, K1, K2 = range(4)
# Belief (the low two bits of flags) and the other flag bits.
UNKNOWN, FREE, OBS, BELIEF = 0, 1, 2, 3
G_SET, VISITED, IN_XS, IN_RECOMPUTE = 4, 8, 16, 32
# Fields of st: the robot's cell id, the goal's, k_m, expansions, heap rows, cells
# with a g (the Python dict's length), visits recorded, the expansion limit (-1:
# none), the clock period (0: no time limit), the last clocked expansion + 1; from
# SC: the robot's cell (m), m + 1 scratch entries, the CU cell (m, :func:`_h_near`).
START, GOAL, KM, EXPANSIONS, HEAP_N, G_COUNT, N_VISITS, LIMIT, CLOCK_EVERY, CLOCKED = range(10)
SC = 16
# Columns of moves (one row per neighbour offset, neighbour_offsets order): flat
# delta, cost, number of box deltas, the box deltas (B), number of the offsets whose
# box holds this one, those offsets.
DELTA, COST, NBOX, BOX = range(4)
# geo: m, corner cutting, the largest move cost, then the padded strides (m), the
# padded shape (m) and the metric's weights round(sqrt(k) * 2^32), k = 0..m.
NDIM, CC, WMAX, STRIDES = range(4)


@numba.njit(cache=True, nogil=True, inline="always")
def _get(vert, u, col):  # type: ignore[no-untyped-def]  # pragma: no cover
    """g (col G) or rhs (RHS) of u: stored as INF - value, so that zeroed memory is INF."""
    return INF - vert[u, col]


@numba.njit(cache=True, nogil=True, inline="always")
def _put(vert, u, col, x):  # type: ignore[no-untyped-def]  # pragma: no cover
    vert[u, col] = INF - x


@numba.njit(cache=True, nogil=True, inline="always")
def _blocked(flags, i):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether cell i is believed Obs; a first read believes it Free."""
    f = flags[i]
    b = f & BELIEF
    if b == UNKNOWN:
        flags[i] = f | FREE
        return False
    return b == OBS


@numba.njit(cache=True, nogil=True, inline="always")
def _box_blocked(flags, moves, k, u):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether a box cell of move k out of u is believed Obs (read in order, to the first)."""
    for b in range(moves[k, NBOX]):
        if _blocked(flags, u + moves[k, BOX + b]):
            return True
    return False


@numba.njit(cache=True, nogil=True, inline="always")
def _set_cell(st, geo, u):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Cell u's coordinates into st's CU entries (the cell :func:`_h_near` measures from)."""
    m = geo[NDIM]
    cu = SC + 2 * m + 1
    for j in range(m):
        st[cu + j] = (u // geo[STRIDES + j]) % geo[STRIDES + m + j] - 1


@numba.njit(cache=True, nogil=True)
def _h_near(st, geo, offs, k):  # type: ignore[no-untyped-def]  # pragma: no cover
    """The metric (``dstar_loop._metric``) from the robot's cell to the cell at offset
    ``offs[k]`` from the CU cell (:func:`_set_cell`; k = -1: that cell itself), without
    a division: the neighbours of an expanded cell are measured from its coordinates."""
    m = geo[NDIM]
    d = st[SC + m : SC + 2 * m + 1]
    cu = SC + 2 * m + 1
    for j in range(m):
        x = st[cu + j] + (offs[k, j] if k >= 0 else 0)
        v = abs(x - st[SC + j])
        i = j
        while i > 0 and d[i - 1] < v:  # descending
            d[i] = d[i - 1]
            i -= 1
        d[i] = v
    d[m] = 0
    w = STRIDES + 2 * m
    total = 0
    for i in range(m):
        total += geo[w + i + 1] * (d[i] - d[i + 1])
    return total


@numba.njit(cache=True, nogil=True)
def _update_vertex(st, vert, heap, n, geo, offs, u, k):  # type: ignore[no-untyped-def]  # pragma: no cover
    """UpdateVertex(u): its live key (pushed) when g != rhs, none otherwise; the new n.
    u is the cell at offset k from the CU cell (:func:`_h_near`)."""
    gu, ru = _get(vert, u, G), _get(vert, u, RHS)
    if gu != ru:
        mu = gu if gu < ru else ru
        k1 = mu + _h_near(st, geo, offs, k) + st[KM]
        vert[u, K1], vert[u, K2] = k1 + 1, mu
        H.push(heap, n, k1, mu, u, u)
        return n + 1
    vert[u, K1] = 0
    return n


@numba.njit(cache=True, nogil=True)
def best_move(vert, flags, moves, s):  # type: ignore[no-untyped-def]  # pragma: no cover
    """(argmin, min, its offset) over the successors s' of s of c(s, s') + g(s'), s
    believed Free; (-1, INF, -1) when none has a finite g. Ties: the first offset."""
    best, best_v, best_k = -1, INF, -1
    for k in range(moves.shape[0]):
        t = s + moves[k, DELTA]
        gt = _get(vert, t, G)
        if gt == INF or _blocked(flags, t) or _box_blocked(flags, moves, k, s):
            continue
        v = moves[k, COST] + gt
        if v < best_v:
            best, best_v, best_k = t, v, k
    return best, best_v, best_k


@numba.njit(cache=True, nogil=True)
def compute(st, vert, flags, heap, visits, moves, offs, geo):  # type: ignore[no-untyped-def]  # pragma: no cover
    """ComputeShortestPath (``_DStarLite.compute``) until done or a return code."""
    n_moves = moves.shape[0]
    s, goal, km = st[START], st[GOAL], st[KM]
    n = st[HEAP_N]
    cap = heap.shape[0]
    code = DONE
    while n > 0:
        if n + n_moves + 1 > cap:
            code = ROOM
            break
        t1, t2, u = heap[0, 0], heap[0, 1], heap[0, 2]
        if vert[u, K1] != t1 + 1 or vert[u, K2] != t2:
            H.pop(heap, n)  # stale
            n -= 1
            continue
        gs, rs = _get(vert, s, G), _get(vert, s, RHS)
        ms = gs if gs < rs else rs
        mk = INF if ms == INF else ms + km
        if not (t1 < mk or (t1 == mk and t2 < ms) or rs > gs):
            break
        gu, ru = _get(vert, u, G), _get(vert, u, RHS)
        mu = gu if gu < ru else ru
        _set_cell(st, geo, u)
        k1 = INF if mu == INF else mu + _h_near(st, geo, offs, -1) + km
        if t1 < k1 or (t1 == k1 and t2 < mu):  # k_old < k_new: U.Update(u, k_new)
            vert[u, K1], vert[u, K2] = k1 + 1, mu
            H.sift_down(heap, n, k1, mu, u, u)
            continue
        e = st[EXPANSIONS]
        if st[LIMIT] >= 0 and e >= st[LIMIT]:
            code = LIMIT
            break
        every = st[CLOCK_EVERY]
        if every and (e & (every - 1)) == 0 and st[CLOCKED] != e + 1:
            st[CLOCKED] = e + 1
            code = CLOCK
            break
        st[EXPANSIONS] = e + 1
        f = flags[u]
        if not f & VISITED:
            visits[st[N_VISITS]] = u
            st[N_VISITS] += 1
        if not f & G_SET:
            st[G_COUNT] += 1
        flags[u] = f | VISITED | G_SET
        H.pop(heap, n)
        n -= 1
        vert[u, K1] = 0
        if gu > ru:  # overconsistent: g(u) = rhs(u), relax the predecessors
            _put(vert, u, G, ru)
            for k in range(n_moves):
                s2 = u + moves[k, DELTA]
                v = moves[k, COST] + ru
                if v >= _get(vert, s2, RHS) or s2 == goal or _blocked(flags, s2):
                    continue
                if _box_blocked(flags, moves, k, u):
                    continue
                _put(vert, s2, RHS, v)
                g2 = _get(vert, s2, G)
                if g2 != v:
                    m2 = g2 if g2 < v else v
                    k2 = m2 + _h_near(st, geo, offs, k) + km
                    vert[s2, K1], vert[s2, K2] = k2 + 1, m2
                    H.push(heap, n, k2, m2, s2, s2)
                    n += 1
                else:
                    vert[s2, K1] = 0
        else:  # underconsistent: g(u) = inf, repair what came through u
            _put(vert, u, G, INF)
            for k in range(n_moves):
                s2 = u + moves[k, DELTA]
                if _get(vert, s2, RHS) != moves[k, COST] + gu or s2 == goal or _blocked(flags, s2):
                    continue
                if _box_blocked(flags, moves, k, u):
                    continue
                _put(vert, s2, RHS, best_move(vert, flags, moves, s2)[1])
                n = _update_vertex(st, vert, heap, n, geo, offs, s2, k)
            n = _update_vertex(st, vert, heap, n, geo, offs, u, -1)
    st[HEAP_N] = n
    return code


@numba.njit(cache=True, nogil=True)
def _blocks_plan(st, vert, flags, moves, geo, changed):  # type: ignore[no-untyped-def]  # pragma: no cover
    """``_DStarLite.blocks_plan`` for the cells of changed (marked IN_XS); -1 where
    the plan's chain meets a cell without a successor of finite g (the Python
    loop's assertion)."""
    floor = INF
    for x in changed:
        if _get(vert, x, G) < floor:
            floor = _get(vert, x, G)
    if floor < INF:
        floor -= geo[WMAX]
    s, goal = st[START], st[GOAL]
    v, n = _get(vert, s, RHS), st[G_COUNT]
    while s != goal and v >= floor and n > 0:
        t, _, k = best_move(vert, flags, moves, s)
        if t < 0:
            return -1
        if flags[t] & IN_XS:
            return 1
        if not geo[CC]:
            for b in range(moves[k, NBOX]):
                if flags[s + moves[k, BOX + b]] & IN_XS:
                    return 1
        s, v, n = t, _get(vert, t, G), n - 1
    return 0


@numba.njit(cache=True, nogil=True)
def update_edges(st, vert, flags, heap, moves, offs, through, geo, changed):  # type: ignore[no-untyped-def]  # pragma: no cover
    """``_DStarLite.update_edges`` for the cells of changed (believed OBS now, no
    repeats; heap room for len(changed) * (moves + 1) rows): 1 when one blocked the
    plan, else 0; -1 as :func:`_blocks_plan`."""
    n_moves = moves.shape[0]
    last = n_moves - 1
    goal = st[GOAL]
    for x in changed:  # c_old: the cost before these cells turned Obs
        flags[x] = (flags[x] & ~BELIEF) | FREE | IN_XS
    hit = _blocks_plan(st, vert, flags, moves, geo, changed)
    for x in changed:
        flags[x] &= ~IN_XS
    if hit < 0:
        return hit
    recompute = np.empty(len(changed) * n_moves, dtype=np.int64)
    n_re = 0
    for x in changed:
        for k in range(n_moves):
            # Offsets come in opposite pairs, k and last - k: u steps to x by move k.
            u = x + moves[last - k, DELTA]
            if flags[u] & IN_RECOMPUTE or _blocked(flags, u):
                continue
            ru = _get(vert, u, RHS)
            if ru == INF:
                continue
            for j in range(through[k, 0] + 1):
                k2 = k if j == 0 else through[k, j]
                v = u + moves[k2, DELTA]
                if _blocked(flags, v) or _box_blocked(flags, moves, k2, u):
                    continue
                gv = _get(vert, v, G)
                if gv != INF and ru == moves[k2, COST] + gv:
                    flags[u] |= IN_RECOMPUTE
                    recompute[n_re] = u
                    n_re += 1
                    break
    for x in changed:
        flags[x] = (flags[x] & ~BELIEF) | OBS
    n = st[HEAP_N]
    for x in changed:
        if x != goal:
            _put(vert, x, RHS, INF)
        _set_cell(st, geo, x)
        n = _update_vertex(st, vert, heap, n, geo, offs, x, -1)
    for i in range(n_re):
        u = recompute[i]
        flags[u] &= ~IN_RECOMPUTE
        if u != goal and not _blocked(flags, u):
            _put(vert, u, RHS, best_move(vert, flags, moves, u)[1])
        _set_cell(st, geo, u)
        n = _update_vertex(st, vert, heap, n, geo, offs, u, -1)
    st[HEAP_N] = n
    return hit
