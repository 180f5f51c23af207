"""D* Lite's run as the Python loop (:mod:`hdplan.planners.dstar_lite`): g, rhs, the
queue, k_m and the belief in dicts, on flat ids of the padded grid, any dimension,
circular axes too. It is the reference of the compiled run
(:class:`hdplan.planners.dstar_arrays.CompiledRun`, ``hdplan.plan(...,
compiled=True)``), which overrides its search, edge updates and bookkeeping; the
robot's loop (:meth:`DStarLiteRun.drive`) is shared.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
import time
from collections.abc import Callable, Sequence

from hdplan.grid import (
    Cell,
    Periods,
    box_cells,
    neighbour_offsets,
    neighbours,
    offset_costs,
    segment_cells,
)
from hdplan.planners.base import Budget, Problem
from hdplan.planners.straight import lookahead_free
from hdplan.result import Status
from hdplan.sensing import Sensor

INF = math.inf
#: Costs inside are integers, in units of 1 / SCALE cells: each move costs
#: round(sqrt(k) * SCALE), so two paths with the same moves cost exactly the same and
#: keys that tie mathematically tie exactly. (With floats, one cost summed in another
#: order differs in the last bit; a key tie then breaks the wrong way and the search
#: stops with an underconsistent cell on the plan.)
SCALE = 2**32

#: Called after every (re)plan with the robot's cell and its plan's cost [cells]
#: (``math.inf`` when no path is left), before the robot moves on.
StepHook = Callable[[Cell, float], None]


@functools.cache
def _tables(
    shape: tuple[int, ...], corner_cutting: bool
) -> tuple[
    tuple[int, ...],
    tuple[int, ...],
    tuple[int, ...],
    tuple[tuple[int, ...], ...],
    tuple[tuple[int, ...], ...],
]:
    """Strides of the padded grid and, per neighbour offset k (neighbour_offsets order):
    its flat delta, its cost (in 1/SCALE cells), the flat deltas of its box cells (no
    corner cutting), and the offsets k' whose box contains offset k (the moves a
    blocked k also blocks).
    """
    m = len(shape)
    strides = [1] * m
    for i in range(m - 2, -1, -1):
        strides[i] = strides[i + 1] * (shape[i + 1] + 2)
    offs = neighbour_offsets(m)

    def flat(o: Sequence[int]) -> int:
        return sum(x * s for x, s in zip(o, strides, strict=True))

    delta = tuple(flat(o) for o in offs)
    zero = (0,) * m
    boxes = tuple(
        () if corner_cutting else tuple(flat(b) for b in box_cells(zero, o)) for o in offs
    )
    index = {d: k for k, d in enumerate(delta)}
    through: list[list[int]] = [[] for _ in offs]
    for k2, box in enumerate(boxes):
        for d in box:
            through[index[d]].append(k2)
    return (
        tuple(strides),
        delta,
        tuple(round(float(x) * SCALE) for x in offset_costs(m)),
        boxes,
        tuple(tuple(t) for t in through),
    )


def _metric(m: int, periods: Periods = ()) -> Callable[[Cell, Cell], int]:
    """The piecewise L2 metric of :func:`hdplan.grid.distance` in 1/SCALE cells.

    The length of a shortest path on the empty grid, summed from the same integer
    move costs as the search's, so it stays consistent with them exactly. On a
    circular axis of n cells the difference d is taken the short way, min(d, n - d).
    """
    w = [0, *(round(math.sqrt(k) * SCALE) for k in range(1, m + 1))]
    w1, w2 = w[1], w[2]
    if periods:

        def hp(a: Cell, b: Cell) -> int:
            d = [abs(x - y) for x, y in zip(a, b, strict=True)]
            d = sorted((min(x, n - x) if n else x for x, n in zip(d, periods, strict=True)),
                       reverse=True)  # fmt: skip
            d.append(0)
            return sum(w[k + 1] * (d[k] - d[k + 1]) for k in range(m))

        return hp

    if m == 2:

        def h2(a: Cell, b: Cell) -> int:
            dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
            return w1 * (dx - dy) + w2 * dy if dx >= dy else w1 * (dy - dx) + w2 * dx

        return h2

    if m == 3:
        w3 = w[3]

        def h3(a: Cell, b: Cell) -> int:
            dx, dy, dz = abs(a[0] - b[0]), abs(a[1] - b[1]), abs(a[2] - b[2])
            hi, lo = max(dx, dy, dz), min(dx, dy, dz)
            mid = dx + dy + dz - hi - lo
            return w1 * (hi - mid) + w2 * (mid - lo) + w3 * lo

        return h3

    def hm(a: Cell, b: Cell) -> int:
        d = sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True)
        d.append(0)
        return sum(w[k + 1] * (d[k] - d[k + 1]) for k in range(m))

    return hm


class _Seams:
    """Move tables for the cells on the seam of a circular axis.

    A cell at index n - 1 of a circular axis of n cells steps by +1 on that axis to
    index 0, that is by ``(1 - n) * stride`` in flat ids, and a cell at index 0 by -1
    to n - 1, ``(n - 1) * stride``; box cells likewise. Cells are classed per
    circular axis as at 0, inside, or at n - 1 (n >= 3, so the three differ); each of
    the 3^c classes of c circular axes has its own table of
    (flat delta, cost, box deltas), in :func:`hdplan.grid.neighbour_offsets` order.
    """

    def __init__(
        self,
        periods: Periods,
        strides: Sequence[int],
        padded: Sequence[int],
        costs: Sequence[int],
        corner_cutting: bool,
    ) -> None:
        m = len(periods)
        self.axes = [(strides[j], padded[j], n) for j, n in enumerate(periods) if n]
        offs = neighbour_offsets(m)
        zero = (0,) * m
        self.tables = []
        for cls in itertools.product((0, 1, 2), repeat=len(self.axes)):
            low = {j for j, c in zip(_circular(periods), cls, strict=True) if c == 0}
            high = {j for j, c in zip(_circular(periods), cls, strict=True) if c == 2}

            def flat(o: Sequence[int], low: set[int] = low, high: set[int] = high) -> int:
                f = 0
                for j, x in enumerate(o):
                    if (x == 1 and j in high) or (x == -1 and j in low):
                        x -= x * periods[j]  # across the seam: to the other end
                    f += x * strides[j]
                return f

            self.tables.append(
                tuple(
                    (
                        flat(o),
                        wk,
                        () if corner_cutting else tuple(flat(b) for b in box_cells(zero, o)),
                    )
                    for o, wk in zip(offs, costs, strict=True)
                )
            )

    def moves(self, i: int) -> tuple[tuple[int, int, tuple[int, ...]], ...]:
        """The move table of the cell with flat id i."""
        k = 0
        for stride, padded, n in self.axes:
            x = (i // stride) % padded - 1
            k = 3 * k + (0 if x == 0 else 2 if x == n - 1 else 1)
        return self.tables[k]


def _circular(periods: Periods) -> list[int]:
    return [j for j, n in enumerate(periods) if n]


class _Belief(dict[int, bool]):
    """Cell id -> believed Obs, read from the sensor at a cell's first use (unknown = Free)."""

    def __init__(self, run: DStarLiteRun) -> None:
        super().__init__()
        self.run = run

    def __missing__(self, i: int) -> bool:
        v = self.run.sensor.known(self.run.cell(i)) is True  # outside the grid: True
        self[i] = v
        return v


class DStarLiteRun:
    """The state of one D* Lite run: g, rhs, the queue, k_m, the robot and its records."""

    def __init__(
        self, problem: Problem, sensor: Sensor, *, lookahead: int, on_step: StepHook | None
    ) -> None:
        self.problem = problem
        self.sensor = sensor
        self.lookahead = lookahead
        self.on_step = on_step
        self.cc = problem.corner_cutting
        shape = problem.shape
        self.padded = tuple(n + 2 for n in shape)
        self.strides, self.delta, self.w, self.boxes, self.through = _tables(
            shape, problem.corner_cutting
        )
        # (flat delta, cost, box deltas) per neighbour offset: the moves out of a cell
        # (out of a cell on the seam of a circular axis: self.seams).
        self.moves = tuple(zip(self.delta, self.w, self.boxes, strict=True))
        self.per = problem.periods
        self.seams = (
            _Seams(self.per, self.strides, self.padded, self.w, self.cc) if self.per else None
        )
        self.cells: dict[int, Cell] = {}
        self.blocked = _Belief(self)
        self.g: dict[int, float] = {}
        self.rhs: dict[int, float] = {}
        self.heap: list[tuple[float, float, int]] = []
        self.entry: dict[int, tuple[float, float, int]] = {}
        self.km = 0
        self.h = _metric(len(shape), self.per)
        self.budget = Budget(problem)
        self.deadline = (
            None if problem.time_limit is None else time.perf_counter() + problem.time_limit
        )
        self.start = self.id(problem.start)
        self.goal = self.id(problem.goal)
        self.start_cell = problem.start
        self.last_cell = problem.start  # s_last of Fig. 4
        self.motion: list[int] = [self.start]
        self.visited: dict[int, None] = {self.start: None}
        self.hits: list[int] = []
        self.expansions = 0
        self.limit: Status | None = None

    # -- cells -----------------------------------------------------------------------

    def id(self, c: Cell) -> int:
        return sum((x + 1) * s for x, s in zip(c, self.strides, strict=True))

    def cell(self, i: int) -> Cell:
        c = self.cells.get(i)
        if c is None:
            c = tuple((i // s) % n - 1 for s, n in zip(self.strides, self.padded, strict=True))
            self.cells[i] = c
        return c

    def moves_at(self, i: int) -> tuple[tuple[int, int, tuple[int, ...]], ...]:
        """(flat delta, cost, box deltas) of the moves out of cell i."""
        return self.moves if self.seams is None else self.seams.moves(i)

    # -- the robot -------------------------------------------------------------------

    def drive(self) -> Status:
        """Sense, plan, step, until the goal, no path, or a limit."""
        self.sense_at(self.start)
        self.seed()
        self.compute()
        while True:
            if self.limit is not None:
                return self.limit
            # The optimised loop may leave the start overconsistent: rhs(start) is
            # its cost (Fig. 4: no known path when rhs(s_start) is infinite).
            cost = self.start_cost()
            if self.on_step is not None:
                self.on_step(self.start_cell, cost / SCALE)
            if cost == INF:
                return Status.NO_PATH
            if self.start == self.goal:
                return Status.SUCCESS
            if self.deadline is not None and time.perf_counter() > self.deadline:
                return Status.TIME_LIMIT
            nxt = self.best_successor(self.start)
            self.start = nxt
            self.start_cell = self.cell(nxt)
            self.motion.append(nxt)
            self.visit(nxt)
            changed = self.sense_at(nxt)
            if changed:
                # Fig. 4: k_m grows by h(s_last, s_start); s_last = s_start.
                self.km += self.h(self.last_cell, self.start_cell)
                self.last_cell = self.start_cell
                if self.update_edges(changed):
                    self.hits.append(nxt)
                self.compute()

    def seed(self) -> None:
        """rhs(goal) = 0, the goal queued (Fig. 4, Initialize)."""
        self.rhs[self.goal] = 0
        self.push(self.goal)

    def start_cost(self) -> float:
        """rhs of the robot's cell: its plan's cost (INF: none)."""
        return self.rhs.get(self.start, INF)

    def visit(self, i: int) -> None:
        """Record cell i in N (first visits, in order)."""
        self.visited[i] = None

    def visited_cells(self) -> Sequence[Cell]:
        """The cells of N, in the order of their first visit."""
        return [self.cell(i) for i in self.visited]

    def sense_at(self, i: int) -> list[int]:
        """Sense around cell i; the cells believed Free until now that are Obs."""
        c = self.cell(i)
        sensor = self.sensor
        nbrs = neighbours(c, self.per)
        sensor.sense(nbrs)
        pairs = list(zip([i + d for d, _, _ in self.moves_at(i)], nbrs, strict=True))
        goal = self.problem.goal
        if self.lookahead and c != goal:
            lookahead_free(sensor, c, goal, self.lookahead, self.cc, self.per)
            seg = segment_cells(c, goal, self.lookahead, self.per)
            prev = c
            for s in seg:
                pairs.append((self.id(s), s))
                pairs += [(self.id(b), b) for b in box_cells(prev, s)] if not self.cc else []
                prev = s
        return self.learn(pairs)

    def learn(self, pairs: list[tuple[int, Cell]]) -> list[int]:
        """The cells of pairs (id, cell) believed Free until now that the sensor knows
        are Obs, now believed Obs (in order, each once)."""
        sensor, blocked = self.sensor, self.blocked
        changed = []
        for j, cj in pairs:
            if blocked.get(j) is False and sensor.known(cj) is True:
                blocked[j] = True
                changed.append(j)
        return changed

    def best_successor(self, s: int) -> int:
        """argmin over the successors s' of s of c(s, s') + g(s')."""
        best, _ = self.best_move(s)
        assert best >= 0, "a finite g has a successor of finite g"
        return best

    def best_move(self, s: int) -> tuple[int, float]:
        """(argmin, min) over the successors s' of s of c(s, s') + g(s'), s believed
        Free; (-1, inf) when none has a finite g. Ties go to the first in offset order."""
        g, blocked = self.g, self.blocked
        best, best_v = -1, INF
        for d, wk, box in self.moves_at(s):
            t = s + d
            gt = g.get(t, INF)
            if gt == INF or blocked[t] or (box and any(blocked[s + b] for b in box)):
                continue
            v = wk + gt
            if v < best_v:
                best, best_v = t, v
        return best, best_v

    def blocks_plan(self, xs: set[int]) -> bool:
        """Whether a cell of xs lies on the plan (or, without corner cutting, in the
        box of one of its moves), under the belief before xs turned Obs.

        The plan is the chain of best successors from the robot. Its cost-to-go g
        falls along it, and a cell of xs on it, or beside one of its moves, has g
        within one move of the chain's; so the walk stops once the chain's g is a
        move below the lowest g of xs.
        """
        g, goal, cc = self.g, self.goal, self.cc
        floor = min(g.get(x, INF) for x in xs) - max(self.w)
        s, v, n = self.start, self.rhs.get(self.start, INF), len(g)
        while s != goal and v >= floor and n > 0:
            t = self.best_successor(s)
            if t in xs:
                return True
            if not cc and any(s + b in xs for b in self.box_of(s, t)):
                return True
            s, v, n = t, g.get(t, INF), n - 1
        return False

    def box_of(self, s: int, t: int) -> tuple[int, ...]:
        """The box deltas of the move from s to its neighbour t."""
        return next(box for d, _, box in self.moves_at(s) if s + d == t)

    # -- the search ------------------------------------------------------------------

    def push(self, u: int) -> None:
        """Insert or update u with its current key (U.Insert / U.Update)."""
        gu = min(self.g.get(u, INF), self.rhs.get(u, INF))
        e = (gu + self.h(self.start_cell, self.cell(u)) + self.km, gu, u)
        self.entry[u] = e
        heapq.heappush(self.heap, e)

    def update_vertex(self, u: int) -> None:
        if self.g.get(u, INF) != self.rhs.get(u, INF):
            self.push(u)
        else:
            self.entry.pop(u, None)

    def min_rhs(self, s: int) -> float:
        """min over the successors s' of s of c(s, s') + g(s') (s believed Free)."""
        return self.best_move(s)[1]

    def update_edges(self, changed: list[int]) -> bool:
        """Fig. 4, lines 31-38, for the cells in ``changed`` that turned Obs; returns
        whether one of them blocked the plan (:meth:`blocks_plan`).

        The directed edges whose cost rose to infinity are those into and out of a
        changed cell x, and (without corner cutting) the moves whose box holds x;
        their sources are x and its neighbours. A source u's rhs is recomputed
        only where it came through a changed edge: rhs(u) = c_old(u, v) + g(v).
        """
        g, rhs, blocked, through = self.g, self.rhs, self.blocked, self.through
        goal = self.goal
        recompute: set[int] = set()
        # c_old: the cost before these cells turned Obs.
        for x in changed:
            blocked[x] = False
        hit = self.blocks_plan(set(changed))
        for x in changed:
            out_of_x = self.moves_at(x)
            last = len(out_of_x) - 1
            for k in range(len(out_of_x)):
                # Offsets come in opposite pairs, k and last - k: u steps to x by move k.
                u = x + out_of_x[last - k][0]
                if u in recompute or blocked[u]:
                    continue
                ru = rhs.get(u, INF)
                if ru == INF:
                    continue
                out_of_u = self.moves_at(u)
                for k2 in (k, *through[k]):
                    d2, w2, box2 = out_of_u[k2]
                    v = u + d2
                    if blocked[v] or any(blocked[u + b] for b in box2):
                        continue
                    if ru == w2 + g.get(v, INF):
                        recompute.add(u)
                        break
        for x in changed:
            blocked[x] = True
        for x in changed:
            if x != goal:
                rhs[x] = INF
            self.update_vertex(x)
        for u in recompute:
            if u != goal and not blocked[u]:
                rhs[u] = self.min_rhs(u)
            self.update_vertex(u)
        return hit

    def compute(self) -> None:
        """ComputeShortestPath (Fig. 4, lines 10-28), with lazy deletion from the heap."""
        g, rhs, heap, entry, blocked = self.g, self.rhs, self.heap, self.entry, self.blocked
        goal, visited, budget, moves = self.goal, self.visited, self.budget, self.moves
        seams = self.seams
        km, sc, h, cells, cell = self.km, self.start_cell, self.h, self.cells, self.cell
        heappop, heappush = heapq.heappop, heapq.heappush
        s = self.start
        hc: dict[int, int] = {}  # h(start, u) while the start stays
        while heap:
            top = heap[0]
            u = top[2]
            if entry.get(u) is not top:
                heappop(heap)  # stale
                continue
            gs, rs = g.get(s, INF), rhs.get(s, INF)
            ms = gs if gs < rs else rs
            # TopKey < CalculateKey(s_start) or rhs(s_start) > g(s_start); h(s, s) = 0.
            if not ((top[0], top[1]) < (ms + km, ms) or rs > gs):
                return
            gu, ru = g.get(u, INF), rhs.get(u, INF)
            mu = gu if gu < ru else ru
            hu = hc.get(u)
            if hu is None:
                hu = hc[u] = h(sc, cells.get(u) or cell(u))
            k1 = mu + hu + km
            if (top[0], top[1]) < (k1, mu):  # k_old < k_new: U.Update(u, k_new)
                e = (k1, mu, u)
                entry[u] = e
                heapq.heapreplace(heap, e)
                continue
            self.limit = budget.exceeded(self.expansions)
            if self.limit is not None:
                return
            self.expansions += 1
            visited[u] = None
            heappop(heap)
            del entry[u]
            out = moves if seams is None else seams.moves(u)
            if gu > ru:  # overconsistent: g(u) = rhs(u), relax the predecessors
                g[u] = ru
                for d, wk, box in out:
                    s2 = u + d
                    v = wk + ru
                    if v >= rhs.get(s2, INF) or s2 == goal or blocked[s2]:
                        continue
                    if box and any(blocked[u + b] for b in box):
                        continue
                    rhs[s2] = v
                    # UpdateVertex(s2), inlined: its rhs fell to v.
                    g2 = g.get(s2, INF)
                    if g2 != v:
                        m2 = g2 if g2 < v else v
                        h2 = hc.get(s2)
                        if h2 is None:
                            h2 = hc[s2] = h(sc, cells.get(s2) or cell(s2))
                        e = (m2 + h2 + km, m2, s2)
                        entry[s2] = e
                        heappush(heap, e)
                    else:
                        entry.pop(s2, None)
            else:  # underconsistent: g(u) = inf, repair what came through u
                g[u] = INF
                for d, wk, box in out:
                    s2 = u + d
                    if rhs.get(s2, INF) != wk + gu or s2 == goal or blocked[s2]:
                        continue
                    if box and any(blocked[u + b] for b in box):
                        continue
                    rhs[s2] = self.min_rhs(s2)
                    self.update_vertex(s2)
                self.update_vertex(u)
