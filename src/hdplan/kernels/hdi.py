"""HD-I's expansion on flat cell ids, compiled (numba): the 3^m - 1 neighbours of the
expanded node as ids, their sensing reserved in one batch, the Fig. 7 candidate rule,
the corner rule, tree insertion and OPEN pushes as one loop.

:func:`advance` runs one expansion per call: it finishes the candidates of the last
expanded node, selects the next one (:mod:`hdplan.kernels.select`), moves
the robot to it and reserves its unknown neighbours; Python
(:func:`hdplan.planners.hdi._search_flat`) asks the world about those in one batch
and calls again. On a world with a compiled checker (:mod:`hdplan.mujoco.native`)
it checks them itself and goes on to the next expansion, back to Python only where
the search's budget must be asked (or at the events below). It also returns at the
events that need Python: a candidate is the goal, or a candidate lowers c (the
look-ahead toward the goal senses cells off the neighbourhood, through the sensor);
Python then resumes it at that candidate.

The operations are those of the plain loop (the tests compare the two): the same
candidate order (neighbour offsets in lexicographic order), the same floats
(``hdplan.grid.distance`` as :func:`hdplan.kernels.metric.metric`, move costs from
``hdplan.grid.move_cost``, tree costs cost(parent) + step). Its Python twin is the
plain loop of :func:`hdplan.planners.hdi.search_hdi` (``hdplan.plan(...,
compiled=False)``); the njit code is not measured by coverage, the twin is.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from hdplan.cellstore import FREE, OBS, find_slot, lookup_one, reserve_many
from hdplan.grid import move_cost, neighbour_offsets
from hdplan.kernels import cache as kernel_cache
from hdplan.kernels.metric import metric
from hdplan.kernels.select import select
from hdplan.mujoco.native import ENABLED, MAX_CELLS, check_cells
from hdplan.tree import _move_anchor

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

# What advance() stopped at (st[CODE]): an expansion made, its unknown neighbours
# reserved (SENSE); a candidate is the goal (GOAL) or lowers c (LOWERED); OPEN is
# empty (EMPTY); the caller asked to stop before the next selection (STOPPED).
SENSE, GOAL, LOWERED, EMPTY, STOPPED, ROOM = 0, 1, 2, 3, 4, 5
_DONE = -1

# The state array st shared with the caller (int64).
CODE = 0  # out: what advance() stopped at
NODE = 1  # the node being expanded (-1: none)
OPEN = 2  # |OPEN|
J = 3  # the candidate offset to resume at
MARK = 4  # a LOWERED candidate the caller keeps (-1: none)
CLOSEST = 5  # the tree node where c last fell (-1: none)
MOTION = 6  # node ids written to motion
TARGETS = 7  # node ids written to targets
RESERVED = 8  # out: neighbours reserved for sensing (their records and cells)
ANCHOR = 9  # the robot's node
MAX_DEPTH = 10  # the deepest node's depth
STOP = 11  # in: 1 to stop before the next selection (a limit)
FILL = 12  # in: answers (states of the last call's reserved records) to store first
GOAL_ID = 13  # the goal's id
SEEDS = 14  # the selection's seeds
CC = 15  # 1: corner cutting
TOUCH = 16  # columns of the touch table in tab (after the m offset columns)
MIN_H = 17  # the OPEN index of the lowest h (-1: to be found), the selection's seed
# With a compiled checker (hdplan.mujoco.native) advance() checks the neighbourhood
# itself and goes on to the next expansion where the caller's Budget would not stop
# it (below LIMIT, and not at a multiple of CLOCK_EVERY, where it reads the clock).
EXPANSIONS = 18  # in: the caller's expansion count
EXPANDED = 19  # out: expansions made and sensed inside the call (the caller adds them)
LIMIT = 20  # the expansion limit (-1: none)
CLOCK_EVERY = 21  # with a time limit, Budget.EXPANSIONS_PER_CHECK (0: none)
CHECKED = 22  # out: cells checked by the compiled checker (the caller counts them)
STATE_SIZE = 23


@functools.cache
def tables(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per neighbour offset (lexicographic order, :func:`hdplan.grid.neighbour_offsets`):

    Returns:
      offsets: (K, m) int64, K = 3^m - 1.
      touch: (K, D) int32, the offsets that are neighbours of each offset (paper
        Fig. 7's relation), -1-padded.
      box: (K, B) int32, the other cells of the box spanned by the centre and the
        offset (the corner rule), as offset indices, -1-padded.
      step: (K,) float64, the move cost to each offset (``hdplan.grid.move_cost``).
    """
    offs = np.array(neighbour_offsets(m), dtype=np.int8)
    # Axis by axis (an (K, K, m) array would take 3^2m * m bytes).
    touch = ~np.eye(len(offs), dtype=bool)  # |a - b| <= 1 on every axis, a != b
    box = ~np.eye(len(offs), dtype=bool)  # b_k in {0, a_k} on every axis, b != a
    for k in range(m):
        a, b = offs[:, None, k], offs[None, :, k]
        touch &= np.abs(a - b) <= 1
        box &= (b == 0) | (b == a)
    zero = (0,) * m
    step = np.array([move_cost(zero, tuple(o)) for o in offs.tolist()], dtype=np.float64)
    return offs.astype(np.int64), _padded(touch), _padded(box), step


@functools.cache
def packed_table(m: int) -> np.ndarray:
    """The offsets, touch and box tables of :func:`tables` side by side (read-only):
    int16 while they fit (m <= 9), int32 beyond."""
    offsets, touch, box, _ = tables(m)
    small = len(offsets) < np.iinfo(np.int16).max
    tab = np.concatenate([offsets, touch, box], axis=1, dtype=np.int16 if small else np.int32)
    tab.flags.writeable = False
    return tab


def _padded(table: np.ndarray) -> np.ndarray:
    """Each row's True columns, in order, -1-padded: (K, max count) int32."""
    counts = table.sum(axis=1)
    width = max(1, int(counts.max()))
    out = np.full((len(table), width), -1, dtype=np.int32)
    rows, cols = np.nonzero(table)
    out[rows, np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)] = cols
    return out


class Workspace:
    """The arrays :func:`advance` works in, packed into few (each argument of a
    compiled call costs its unboxing), with named views for the caller.

    Args:
      shape: The grid's shape.
      goal: The goal's id and cell.
      c: The distance to the goal the search must beat.
      alpha, seeds, tie, tol: HD-I's weight; the selection's seeds and tie; the
        length tolerance.
      corner_cutting: The movement rule.
    """

    def __init__(
        self,
        shape: tuple[int, ...],
        goal: int,
        goal_cell: tuple[int, ...],
        c: float,
        *,
        alpha: float,
        seeds: int,
        tie: float,
        tol: float,
        corner_cutting: bool,
    ) -> None:
        m = len(shape)
        offsets, touch, _, step = tables(m)
        k = self.k = len(offsets)
        self.shape = np.asarray(shape, dtype=np.int64)
        self.tab = packed_table(m)
        self.wi = np.zeros(STATE_SIZE + m + 2 * k, dtype=np.int64)
        self.st = self.wi[:STATE_SIZE]
        self.st[NODE] = self.st[MARK] = self.st[CLOSEST] = -1
        self.st[GOAL_ID], self.st[SEEDS], self.st[CC] = goal, seeds, corner_cutting
        self.st[TOUCH] = touch.shape[1]
        self.wi[STATE_SIZE : STATE_SIZE + m] = goal_cell
        self.records = self.wi[STATE_SIZE + m + k :]
        self.wc = np.zeros((2 * k, m), dtype=np.int64)
        self.nb_cells, self.cells = self.wc[:k], self.wc[k:]
        self.wb = np.zeros(3 * k, dtype=np.bool_)
        self.answers = self.wb[2 * k :]
        self.fl = np.concatenate([[c, 0.0, alpha, tie, tol], step]).astype(np.float64)


@numba.njit(cache=True, nogil=True)
def advance(
    wi: np.ndarray,
    wc: np.ndarray,
    wb: np.ndarray,
    fl: np.ndarray,
    tab: np.ndarray,
    shape: np.ndarray,
    slots: np.ndarray,
    keys: np.ndarray,
    states: np.ndarray,
    count: np.ndarray,
    tree_slots: np.ndarray,
    tree_keys: np.ndarray,
    tree_count: np.ndarray,
    parent: np.ndarray,
    depth: np.ndarray,
    cost: np.ndarray,
    jump: np.ndarray,
    on_path: np.ndarray,
    open_ids: np.ndarray,
    open_h: np.ndarray,
    motion: np.ndarray,
    targets: np.ndarray,
    ck_ints: np.ndarray,
    ck_floats: np.ndarray,
    qpos: np.ndarray,
    ck_occ: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Finish the expansion of st[NODE] (its candidates, from st[J] on), then select
    and expand the next node, up to the sensing of its neighbourhood; with a
    compiled checker (ck_ints, ck_floats, qpos, ck_occ:
    :class:`hdplan.mujoco.native.CompiledChecker`)
    check it here and go on (see EXPANDED), returning SENSE with nothing reserved
    (the answers to fill) where the caller's budget must be asked.

    The arrays are a :class:`Workspace`'s (wi, wc, wb, fl, tab, shape), the sensor's
    store (slots, keys, states, count), the tree's nodes' ids (tree_*), the
    :class:`hdplan.tree.SearchTree` arrays, OPEN, and the buffers of the node ids
    walked (motion) and expanded (targets). fl[0] is c (in), fl[1] the distance of a
    GOAL / LOWERED candidate (out). The first st[FILL] answers (wb's last third) are
    the states of the records reserved by the last call. ROOM: nothing done but that
    fill; the caller makes room (K = 3^m - 1 more store records, tree nodes, OPEN
    entries; lifting rows for depth st[MAX_DEPTH] + 1; 2 st[MAX_DEPTH] + 2 motion and
    1 target entries) and calls again.
    """
    k_all = tab.shape[0]
    m = len(shape)
    st = wi[:STATE_SIZE]
    nb = wi[STATE_SIZE + m : STATE_SIZE + m + k_all]
    records = wi[STATE_SIZE + m + k_all :]
    answers = wb[2 * k_all :]
    while not _step(
        st, nb, records, answers, wi, wc, wb, fl, tab, shape, slots, keys, states, count,
        tree_slots, tree_keys, tree_count, parent, depth, cost, jump, on_path, open_ids,
        open_h, motion, targets, ck_ints, ck_floats, qpos, ck_occ,
    ):  # fmt: skip
        pass


@numba.njit(cache=True, nogil=True, inline="always")
def _step(  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    st, nb, records, answers, wi, wc, wb, fl, tab, shape, slots, keys, states, count,
    tree_slots, tree_keys, tree_count, parent, depth, cost, jump, on_path, open_ids,
    open_h, motion, targets, ck_ints, ck_floats, qpos, ck_occ,
):  # fmt: skip
    """One pass of :func:`advance`: True when it returns to the caller (st[CODE])."""
    k_all = tab.shape[0]
    m = len(shape)
    for i in range(st[FILL]):
        states[records[i]] = OBS if answers[i] else FREE
    st[FILL] = 0
    md = st[MAX_DEPTH]
    n_rec, n_nodes = count[0] + k_all, tree_count[0] + k_all
    if (
        n_rec > len(keys)
        or 2 * n_rec > len(slots)
        or n_nodes > len(tree_keys)
        or 2 * n_nodes > len(tree_slots)
        or n_nodes > len(parent)
        or st[OPEN] + k_all > len(open_ids)
        or st[MOTION] + 2 * md + 2 > len(motion)
        or st[TARGETS] + 1 > len(targets)
    ):
        st[CODE] = ROOM
        return True
    nb_cells = wc[:k_all]
    d_touch = st[TOUCH]
    if st[NODE] >= 0:
        code = _candidates(
            st, fl, st[CC] != 0, st[GOAL_ID], wi[STATE_SIZE : STATE_SIZE + m],
            tab[:, m : m + d_touch], tab[:, m + d_touch :], fl[5:], nb, nb_cells,
            wb[:k_all], wb[k_all : 2 * k_all], slots, keys, states,
            tree_slots, tree_keys, tree_count, parent, depth, cost, jump, open_ids, open_h,
        )  # fmt: skip
        if code != _DONE:
            st[CODE] = code
            return True
        st[NODE] = -1
    n = st[OPEN]
    if n == 0:
        st[CODE] = EMPTY
        return True
    if st[STOP]:
        st[CODE] = STOPPED
        return True
    anchor = st[ANCHOR]
    k = 0
    if n > 1:
        mh = st[MIN_H]
        if mh < 0:
            mh = 0
            for i in range(1, n):
                if open_h[i] < open_h[mh]:
                    mh = i
        no_lifting = parent.reshape((1, parent.shape[0]))  # unused with use_jump
        k = select(
            open_ids[:n], open_h[:n], fl[2], anchor, on_path, no_lifting, cost, st[SEEDS],
            fl[3], mh, parent, jump, True,
        )  # fmt: skip
        st[MIN_H] = mh
    node = open_ids[k]
    n -= 1
    open_ids[k] = open_ids[n]
    open_h[k] = open_h[n]
    st[OPEN] = n
    if st[MIN_H] == k:
        st[MIN_H] = -1
    elif st[MIN_H] == n:
        st[MIN_H] = k
    route = _move_anchor(parent, on_path, anchor, node)
    t = st[MOTION]
    for r in range(1, len(route)):
        motion[t] = route[r]
        t += 1
    st[MOTION] = t
    targets[st[TARGETS]] = node
    st[TARGETS] += 1
    st[ANCHOR] = node
    st[NODE] = node
    st[J] = 0
    st[MARK] = -1
    # The neighbourhood: ids (-1 outside the grid), cells, the unknown ones reserved.
    pc = np.empty(m, dtype=np.int64)  # the expanded cell
    x = tree_keys[node]
    for a in range(m - 1, -1, -1):
        pc[a] = x % shape[a]
        x //= shape[a]
    for j in range(k_all):
        key = 0
        inside = True
        for a in range(m):
            v = pc[a] + tab[j, a]
            nb_cells[j, a] = v
            if v < 0 or v >= shape[a]:
                inside = False
            key = key * shape[a] + v
        nb[j] = key if inside else -1
    r = reserve_many(slots, keys, states, count, nb, records)
    cells = wc[k_all:]
    for i in range(r):
        x = keys[records[i]]
        for a in range(m - 1, -1, -1):
            cells[i, a] = x % shape[a]
            x //= shape[a]
    st[RESERVED] = r
    st[CODE] = SENSE
    if ck_ints[ENABLED] == 0 or r > ck_ints[MAX_CELLS]:
        return True
    check_cells(ck_ints, ck_floats, qpos, ck_occ, cells, r, answers)
    st[CHECKED] += r
    st[RESERVED], st[FILL] = 0, r
    e = st[EXPANSIONS] + st[EXPANDED] + 1  # the caller's count after this expansion
    if (st[LIMIT] >= 0 and e >= st[LIMIT]) or (st[CLOCK_EVERY] > 0 and e % st[CLOCK_EVERY] == 0):
        return True  # the caller counts it and asks its budget
    st[EXPANDED] += 1
    return False


@numba.njit(cache=True, nogil=True)
def _candidates(
    st: np.ndarray,
    fl: np.ndarray,
    corner_cutting: bool,
    goal: int,
    goal_cell: np.ndarray,
    touch: np.ndarray,
    box: np.ndarray,
    step: np.ndarray,
    nb: np.ndarray,
    nb_cells: np.ndarray,
    obs: np.ndarray,
    near: np.ndarray,
    slots: np.ndarray,
    keys: np.ndarray,
    states: np.ndarray,
    tree_slots: np.ndarray,
    tree_keys: np.ndarray,
    tree_count: np.ndarray,
    parent: np.ndarray,
    depth: np.ndarray,
    cost: np.ndarray,
    jump: np.ndarray,
    open_ids: np.ndarray,
    open_h: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """The candidates of st[NODE] from offset st[J] on (plan_hdi's plain loop).

    Each Free neighbour of an Obs neighbour (near) that is not in the tree and that
    the robot may step to becomes a tree node and an OPEN entry, unless it is the
    goal or lowers c = fl[0] by more than tol: then st[J] = its offset, fl[1] = its
    distance, and GOAL / LOWERED is returned; the caller resumes at st[J] (with
    st[MARK] = st[J] for a LOWERED candidate it keeps: it becomes st[CLOSEST]).
    """
    node = st[NODE]
    j0 = st[J]
    mark = st[MARK]
    c = fl[0]
    tol = fl[4]
    k_all = len(nb)
    m = nb_cells.shape[1]
    if j0 == 0 and mark < 0:  # every neighbour is known now: the Fig. 7 rule
        any_obs = False
        for j in range(k_all):
            o = lookup_one(slots, keys, states, nb[j]) == OBS
            obs[j] = o
            near[j] = False
            any_obs = any_obs or o
        if not any_obs:
            return _DONE
        for i in range(k_all):
            if obs[i]:
                for t in range(touch.shape[1]):
                    j = touch[i, t]
                    if j < 0:
                        break
                    near[j] = True
        for j in range(k_all):
            near[j] = near[j] and not obs[j]
    n_open = st[OPEN]
    diff = np.empty(m, dtype=np.int64)
    for j in range(j0, k_all):
        if not near[j]:
            continue
        key = nb[j]
        s = find_slot(tree_slots, tree_keys, key)
        if tree_slots[s] >= 0:
            continue
        if not corner_cutting:
            blocked = False
            for t in range(box.shape[1]):
                b = box[j, t]
                if b < 0:
                    break
                if obs[b]:
                    blocked = True
                    break
            if blocked:
                continue
        if key == goal:
            st[J], st[OPEN] = j, n_open
            return GOAL
        for a in range(m):
            diff[a] = nb_cells[j, a] - goal_cell[a]
        d = metric(diff)
        if j != mark and d < c - tol:
            st[J], st[OPEN] = j, n_open
            fl[1] = d
            return LOWERED
        i = tree_count[0]
        tree_count[0] = i + 1
        tree_keys[i] = key
        tree_slots[s] = i
        parent[i] = node
        dep = depth[node] + 1
        depth[i] = dep
        if dep > st[MAX_DEPTH]:
            st[MAX_DEPTH] = dep
        cost[i] = cost[node] + step[j]
        # Skew-binary jump pointer (Myers 1983): O(log depth) steps to any ancestor.
        jp = jump[node]
        if depth[node] - depth[jp] == depth[jp] - depth[jump[jp]]:
            jump[i] = jump[jp]
        else:
            jump[i] = node
        if j == mark:
            st[CLOSEST] = i
        open_ids[n_open] = i
        open_h[n_open] = d
        if st[MIN_H] >= 0 and d < open_h[st[MIN_H]]:
            st[MIN_H] = n_open
        n_open += 1
    st[OPEN] = n_open
    return _DONE
