"""HD-I (paper 3.4, docs/design.md 8): Class1's straight motion, with the boundary of
each obstacle searched by a modified best-first in any dimension m >= 2.

After a hit, OPEN nodes are scored q = alpha * m + h, where m is the length of the
tree route from the robot's node to the candidate and h its distance to the goal.
Every expansion re-scores all of OPEN (m depends on where the robot stands); the
routes come from :class:`hdplan.tree.SearchTree` in a few array operations.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable
from typing import Any

import numpy as np

from hdplan.cellstore import CellStore, grown
from hdplan.errors import InvalidOption
from hdplan.grid import (
    LENGTH_TOL,
    Cell,
    distance,
    move_cost,
    neighbour_offsets_array,
    neighbours,
)
from hdplan.kernels import hdi as _hdi_kernel
from hdplan.kernels import select as _select_kernel
from hdplan.mujoco.native import NO_CHECKER
from hdplan.planners.base import Budget, Options, PlannerSpec, Problem, Trace, option
from hdplan.planners.straight import go_straight, lookahead_free, straight_end
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor
from hdplan.tree import SearchTree


def search_hdi(problem: Problem, sensor: Sensor, options: HdiOptions) -> Trace:
    """HD-I in an m-dimensional unknown map (m >= 2), with :class:`HdiOptions`: the
    Python loop on tuples (its compiled twin: :func:`kernel_hdi`).

    A candidate n_i of an expanded node n_p is a Free neighbour of n_p (that the
    robot may step to) which is itself a neighbour of an Obs neighbour of n_p
    (paper Fig. 7; cells outside the grid are Obs). Ties in q are broken by the
    lower h, then by the earlier node.

    When OPEN empties after c fell below the hit node's distance at a node whose
    way to the goal was blocked (lookahead), the robot leaves from that closest
    node all the same instead of reporting no path; a neighbouring obstacle, not
    the traced one, blocked it (docs/design.md, 8). "No path" is reported only when
    the whole boundary was searched and nothing came closer than the hit node.
    """
    return _search(problem, sensor, options, flat=False)


def kernel_hdi(problem: Problem, sensor: Sensor, options: HdiOptions) -> Trace | None:
    """:func:`search_hdi` with each boundary search on flat cell ids, compiled
    (:func:`_search_flat`, :mod:`hdplan.kernels.hdi`): the same trace; None where it
    does not apply (an eager sensor, a circular axis, a grid too large for int64 ids)."""
    if not _flat_ok(sensor, problem.periods):
        return None
    return _search(problem, sensor, options, flat=True)


def _search(problem: Problem, sensor: Sensor, options: HdiOptions, *, flat: bool) -> Trace:
    """:func:`search_hdi` (flat False) or :func:`kernel_hdi` (flat True, where
    :func:`_flat_ok`)."""
    alpha, lookahead = options.alpha, options.lookahead
    assert alpha is not None, "HdiOptions.resolve fills in the paper's alpha"
    start, goal, cc = problem.start, problem.goal, problem.corner_cutting
    per = problem.periods  # () unless an axis is circular (hdplan.grid)
    budget = Budget(problem, wrap_up=0.1)  # the motion's metrics
    motion: list[Cell] = [start]
    path: list[Cell] = [start]
    targets: list[Cell] = [start]  # the cells the robot headed for, in order (for S_lb)
    visited: dict[Cell, None] = {start: None}
    hits: list[Cell] = []
    leaves: list[Cell] = []
    c = distance(start, goal, per)
    cur = start
    expansions = 0
    status: Status | None = None

    # touches[i, j]: neighbour offsets i and j are themselves neighbours (paper Fig. 7).
    touches = _touch_table(problem.ndim)

    def walk(cells: list[Cell]) -> None:
        motion.extend(cells)
        for x in cells:
            visited[x] = None

    while status is None:
        # Step 2: straight toward the goal.
        steps = go_straight(sensor, cur, goal, cc, budget, per)
        walk(steps)
        path += steps
        targets += steps
        cur = motion[-1]
        status = straight_end(cur, goal, budget, hits)
        if status is not None:
            break
        c = min(c, distance(cur, goal, per))

        # Steps 3-6: modified best-first around the obstacle, rooted at the hit node.
        if flat:  # cells as flat ids, compiled expansion
            status, cur, c, expansions = _search_flat(
                sensor, cur, goal, c, cc, alpha, lookahead, budget, expansions,
                walk, path, targets, visited, leaves,
            )  # fmt: skip
            continue
        tree = SearchTree(cur)
        open_ids = np.zeros(1024, dtype=np.intp)
        open_h = np.zeros(1024, dtype=np.float64)
        open_ids[0], open_h[0], n_open = 0, distance(cur, goal, per), 1
        closest: int | None = None  # the tree node where c last fell
        left = False
        while status is None and not left:
            if n_open == 0:
                if closest is None:
                    status = Status.NO_PATH
                    break
                # Every node closer than the hit had its way to the goal blocked:
                # leave from the closest one all the same (see the docstring).
                walk([tree.cells[i] for i in tree.move_anchor(closest)[1:]])
                cur = tree.cells[closest]
                targets.append(cur)
                path += [tree.cells[i] for i in tree.path_to_root(closest)[-2::-1]]
                leaves.append(cur)
                break
            limit = budget.exceeded(expansions)
            if limit is not None:
                status = limit
                break
            k = _select(tree, open_ids[:n_open], open_h[:n_open], alpha)
            node = int(open_ids[k])
            n_open -= 1
            open_ids[k], open_h[k] = open_ids[n_open], open_h[n_open]
            expansions += 1
            walk([tree.cells[i] for i in tree.move_anchor(node)[1:]])
            p = tree.cells[node]
            targets.append(p)
            visited[p] = None

            nbrs = neighbours(p, per)
            sensor.sense(nbrs)
            obs = np.fromiter((sensor.is_obs(o) for o in nbrs), dtype=bool, count=len(nbrs))
            if not obs.any():
                continue
            near_obs = touches[:, obs].any(axis=1) & ~obs
            for j in np.flatnonzero(near_obs).tolist():
                n = nbrs[j]
                if n in tree or not sensor.can_move(p, n, cc):
                    continue
                if n == goal:
                    walk([n])
                    targets.append(n)
                    path += [tree.cells[i] for i in tree.path_to_root(node)[-2::-1]] + [n]
                    status = Status.SUCCESS
                    break
                d = distance(n, goal, per)
                lowered = d < c - LENGTH_TOL
                if lowered:
                    c = d
                    if lookahead_free(sensor, n, goal, lookahead, cc, per):
                        walk([n])
                        targets.append(n)
                        path += [tree.cells[i] for i in tree.path_to_root(node)[-2::-1]] + [n]
                        leaves.append(n)
                        cur = n
                        left = True
                        break
                i = tree.add(n, node, move_cost(p, n))
                if lowered:
                    closest = i
                if n_open == len(open_ids):
                    open_ids = np.resize(open_ids, 2 * n_open)
                    open_h = np.resize(open_h, 2 * n_open)
                open_ids[n_open], open_h[n_open] = i, d
                n_open += 1

    assert status is not None
    return Trace(
        status=status,
        path=path,
        motion=motion,
        visited=list(visited),
        expansions=expansions,
        S_lb=sum(distance(a, b, per) for a, b in itertools.pairwise(targets)),
        hit_nodes=hits,
        leave_nodes=leaves,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class HdiOptions(Options):
    """HD-I's options.

    Attributes:
      alpha: Weight of the robot's moving cost in q, 0 < alpha < 1. None: the
        paper's choice for the problem's dimension (:func:`default_alpha`).
      lookahead: Steps toward the goal that must be free to leave (>= 0).
    """

    alpha: float | None = option(None, help="weight of moving cost (0 < alpha < 1)", type=float)
    lookahead: int = option(1, help="free steps needed to leave", type=int)

    def __post_init__(self) -> None:
        super().__post_init__()  # alpha: a number or None; lookahead: an integer >= 0
        if self.alpha is not None and not 0.0 < self.alpha < 1.0:
            raise InvalidOption(f"alpha must lie in (0, 1), got {self.alpha}")

    def resolve(self, problem: Problem) -> HdiOptions:
        if self.alpha is not None:
            return self
        return dataclasses.replace(self, alpha=default_alpha(problem.ndim))


def plan_hdi(problem: Problem, sensor: Sensor, **options: Any) -> PlanResult:
    """HD-I (:func:`search_hdi`) with :class:`HdiOptions`."""
    return HDI.run(problem, sensor, **options)


HDI = PlannerSpec(
    name="hdi",
    search=search_hdi,
    kernel=kernel_hdi,
    summary="HD-I: straight moves and best-first boundary search (sensor-based, any m)",
    label="HD-I",
    sensor_based=True,
    options=HdiOptions,
)


def _flat_ok(sensor: Sensor, periods: tuple[int, ...]) -> bool:
    """Whether :func:`_search_flat` applies: a lazy sensor on int64 ids, no circular axis."""
    return sensor.can_go_flat and not periods


def _search_flat(
    sensor: Sensor,
    hit: Cell,
    goal: Cell,
    c: float,
    cc: bool,
    alpha: float,
    lookahead: int,
    budget: Budget,
    expansions: int,
    walk: Callable[[list[Cell]], None],
    path: list[Cell],
    targets: list[Cell],
    visited: dict[Cell, None],
    leaves: list[Cell],
) -> tuple[Status | None, Cell, float, int]:
    """Steps 3-6 from the hit node, the cells as flat ids (lazy sensor, no circular axis).

    The same search as the plain loop of :func:`plan_hdi` (the tests compare the two):
    each expansion's neighbourhood is sensed in one batch and its candidates found
    by :func:`hdplan.kernels.hdi.candidates`; only the goal, a candidate
    that lowers c (the look-ahead), and the robot's moves come back to tuples.
    Extends path, targets, visited and leaves (and the motion, through walk).

    Returns:
      (status or None when the robot left, the robot's cell, c, expansions).
    """
    store = sensor.flat_store()
    K = _hdi_kernel
    shape = tuple(sensor.shape)
    ws = K.Workspace(
        shape, sensor.flat_id(goal), goal, c,
        alpha=alpha, seeds=_SEEDS, tie=_TIE, tol=LENGTH_TOL, corner_cutting=cc,
    )  # fmt: skip
    st, k_all = ws.st, ws.k
    tree = SearchTree(hit)
    nodes = CellStore()  # node i's cell id is nodes.keys[i]
    nodes.reserve(np.array([sensor.flat_id(hit)], dtype=np.int64))
    open_ids = np.zeros(1024, dtype=np.int32)
    open_h = np.zeros(1024, dtype=np.float64)
    open_ids[0], open_h[0], st[K.OPEN], st[K.MIN_H] = 0, distance(hit, goal), 1, 0
    motion = np.zeros(4096, dtype=np.int64)  # node ids the robot walks, in order
    target_ids = np.zeros(1024, dtype=np.int64)  # the expanded nodes, in order

    def cells_of(ids: np.ndarray) -> list[Cell]:
        return list(map(tuple, sensor.cells_of(nodes.keys[ids]).tolist()))

    def flush() -> None:
        """The robot's walk and targets so far, as cells (in order: the plain loop's)."""
        walk(cells_of(motion[: st[K.MOTION]]))
        new = cells_of(target_ids[: st[K.TARGETS]])
        targets.extend(new)
        visited.update(dict.fromkeys(new))
        st[K.MOTION] = st[K.TARGETS] = 0

    def route_to(node: int) -> list[Cell]:
        return cells_of(np.asarray(tree.path_to_root(node)[-2::-1], dtype=np.int64))

    def arrays() -> tuple[np.ndarray, ...]:
        """advance()'s arguments (again after anything that may grow an array)."""
        return (
            ws.wi, ws.wc, ws.wb, ws.fl, ws.tab, ws.shape,
            store.slots, store.keys, store.states, store.count,
            nodes.slots, nodes.keys, nodes.count,
            tree.parent, tree.depth, tree.cost, tree.jump, tree.on_path,
            open_ids, open_h, motion, target_ids,
            checker.ints, checker.floats, checker.qpos, checker.occ,
        )  # fmt: skip

    # The world's check for the kernel to call itself: it then expands on until the
    # budget must be asked (st[LIMIT], st[CLOCK_EVERY]: Budget.exceeded's rule).
    checker = sensor.compiled_checker() or NO_CHECKER
    st[K.LIMIT] = -1 if budget.max_expansions is None else budget.max_expansions
    st[K.CLOCK_EVERY] = 0 if budget.deadline is None else Budget.EXPANSIONS_PER_CHECK
    args = arrays()
    advance, answers, records, cells = K.advance, ws.answers, ws.records, ws.cells
    limited = budget.max_expansions is not None or budget.deadline is not None
    limit: Status | None = None
    status: Status | None = None
    try:
        while True:
            if limited:
                st[K.STOP] = (limit := budget.exceeded(expansions)) is not None
                st[K.EXPANSIONS] = expansions
            advance(*args)
            expansions += int(st[K.EXPANDED])  # those the kernel went on past
            st[K.EXPANDED] = 0
            code = st[K.CODE]
            if code == K.SENSE:
                expansions += 1
                r = st[K.RESERVED]
                if r:
                    answers[:r] = sensor.answers_for(records[:r], cells[:r])
                    st[K.FILL] = r
                continue
            if code == K.ROOM:
                store.reserve_room(k_all)
                nodes.reserve_room(k_all)
                depth = int(st[K.MAX_DEPTH]) + 1
                tree.reserve(len(nodes) + k_all)  # jump pointers, no lifting rows
                n_open = int(st[K.OPEN])
                if n_open + k_all > len(open_ids):
                    open_ids = grown(open_ids, 2 * (n_open + k_all))
                    open_h = grown(open_h, 2 * (n_open + k_all))
                if st[K.MOTION] + 2 * depth + 2 > len(motion) or st[K.TARGETS] + 1 > len(
                    target_ids
                ):
                    flush()
                    if 2 * depth + 2 > len(motion):
                        motion = np.zeros(4 * depth + 4, dtype=np.int64)
                args = arrays()
                continue
            tree.anchor = int(st[K.ANCHOR])
            flush()
            c = float(ws.fl[0])
            if code == K.EMPTY:
                closest = int(st[K.CLOSEST])
                if closest < 0:
                    return Status.NO_PATH, hit, c, expansions
                # Every node closer than the hit had its way to the goal blocked:
                # leave from the closest one all the same (see plan_hdi).
                walk(cells_of(np.asarray(tree.move_anchor(closest)[1:], dtype=np.int64)))
                cur = _cell(int(nodes.keys[closest]), shape)
                targets.append(cur)
                path += route_to(closest)
                leaves.append(cur)
                return None, cur, c, expansions
            if code == K.STOPPED:
                assert limit is not None
                return limit, hit, c, expansions
            node = int(st[K.NODE])
            n = tuple(ws.nb_cells[int(st[K.J])].tolist())
            if code == K.GOAL:
                status = Status.SUCCESS
            else:  # LOWERED
                c = ws.fl[0] = float(ws.fl[1])
                if not lookahead_free(sensor, n, goal, lookahead, cc):
                    st[K.MARK] = st[K.J]  # keep it as a node (the closest so far) and go on
                    args = arrays()  # the look-ahead may have grown the store
                    continue
            walk([n])
            targets.append(n)
            path += [*route_to(node), n]
            if status is None:
                leaves.append(n)
            return status, n, c, expansions
    finally:  # the cells the kernel checked itself are in the store: count them
        sensor.count_compiled(int(st[K.CHECKED]))


def _cell(key: int, shape: tuple[int, ...]) -> Cell:
    """The cell of a flat id (C order)."""
    out = [0] * len(shape)
    for a in range(len(shape) - 1, -1, -1):
        key, out[a] = divmod(key, shape[a])
    return tuple(out)


def default_alpha(ndim: int) -> float:
    """The paper's alpha: 0.03 for its 2-D map, 0.5 for its 3-D C-space."""
    return 0.03 if ndim == 2 else 0.5


def _select(tree: SearchTree, ids: np.ndarray, h: np.ndarray, alpha: float) -> int:
    """Index into ids of the OPEN node with the lowest q = alpha * m + h.

    The compiled loop of :mod:`hdplan.kernels.select` on the tree's lifting table (the
    flat search's kernel calls it on the jump pointers): the rule of docs/design.md,
    8, scoring only the nodes that can win. Its reference, the rule in NumPy, is in
    the tests (``tests/reference_hdi.py``), which compare the two.
    """
    if len(ids) == 1:
        return 0
    up = tree.up  # the lifting table (jump pointers are the flat search's)
    low_h = int(np.argmin(h))  # the first of the lowest: a seed that bounds q tightly
    k = _select_kernel.select(
        ids, h, alpha, tree.anchor, tree.on_path, up, tree.cost, _SEEDS, _TIE,
        low_h, up[0], up[0], False,
    )  # fmt: skip
    return int(k)


# Scores closer than this are a tie (sums of 1, sqrt 2, sqrt 3 times alpha).
_TIE = 1e-9
# Recently opened nodes scored first to bound the lowest q.
_SEEDS = 64


@functools.cache
def _touch_table(m: int) -> np.ndarray:
    """(3^m - 1, 3^m - 1) bool: which pairs of neighbour offsets are neighbours."""
    offs = neighbour_offsets_array(m).astype(np.int8)
    # Axis by axis: an (n, n, m) int64 difference would take 3^2m * m * 8 bytes
    # (270 MB at m = 7, 2.8 GB at m = 8). Distinct offsets: |diff| <= 1 on every
    # axis means a Chebyshev distance of exactly 1.
    table = ~np.eye(len(offs), dtype=bool)
    for k in range(m):
        table &= np.abs(offs[:, None, k] - offs[None, :, k]) <= 1
    return table
