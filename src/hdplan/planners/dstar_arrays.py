"""D* Lite's run on dense arrays with its search compiled (:mod:`hdplan.kernels.dstar`):
the compiled twin of :class:`hdplan.planners.dstar_loop.DStarLiteRun`, reached with
``hdplan.plan(..., compiled=True)`` where :func:`hdplan.planners.dstar_lite.compiled_applies`;
``compiled=False`` runs the Python loop, and the tests compare the two field by field.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hdplan.grid import Cell, neighbour_offsets
from hdplan.kernels import dstar as K
from hdplan.planners.base import Budget, Problem
from hdplan.planners.dstar_loop import INF, SCALE, DStarLiteRun, StepHook
from hdplan.result import FlatCells, Status
from hdplan.sensing import Sensor


class CompiledRun(DStarLiteRun):
    """The same run with g, rhs, the live keys and the belief in dense arrays over the
    padded grid, and the search, the edge updates and the robot's next cell compiled
    (:mod:`hdplan.kernels.dstar`); the robot's loop and sensing as above.

    ``bel`` is the flags array's buffer: the belief of a cell is its low two bits.
    """

    #: The heap's first room in rows (it doubles when short).
    HEAP_ROWS = 1024

    def __init__(
        self, problem: Problem, sensor: Sensor, *, lookahead: int, on_step: StepHook | None
    ) -> None:
        super().__init__(problem, sensor, lookahead=lookahead, on_step=on_step)
        m = problem.ndim
        size = math.prod(self.padded)
        # Zeroed memory (g = rhs = INF, no key, belief UNKNOWN, nothing visited) is
        # mapped only where written: a short run in a large grid touches little.
        self.vert = np.zeros((size, 4), dtype=np.int64)
        self.bel = bytearray(size)
        flags = np.frombuffer(self.bel, dtype=np.uint8)
        grid = flags.reshape(self.padded)
        for j in range(m):  # outside the grid: Obs
            grid[(slice(None),) * j + (0,)] = grid[(slice(None),) * j + (-1,)] = K.OBS
        occ = sensor.occupancy
        if occ is not None:
            inside = grid[tuple(slice(1, -1) for _ in range(m))]
            inside[occ] = K.OBS
        else:  # what the sensor knows already: read on first use
            for c in sensor.sensed:
                if sensor.known(c) is True:
                    self.bel[self.id(c)] = K.OBS
        self.flags = flags
        width = max(1, max(map(len, self.boxes)))
        self.table = np.zeros((len(self.delta), K.BOX + width), dtype=np.int64)
        for k, (d, wk, box) in enumerate(self.moves):
            self.table[k, : K.BOX + len(box)] = d, wk, len(box), *box
        self.through_table = np.zeros((len(self.delta), 1 + len(self.delta)), dtype=np.int64)
        for k, t in enumerate(self.through):
            self.through_table[k, : 1 + len(t)] = len(t), *t
        hw = [0, *(round(math.sqrt(k) * SCALE) for k in range(1, m + 1))]
        self.geo = np.asarray(
            [m, self.cc, max(self.w), *self.strides, *self.padded, *hw], dtype=np.int64
        )
        self.offs = np.asarray(neighbour_offsets(m), dtype=np.int64).reshape(-1, m)
        self.st = np.zeros(K.SC + 3 * m + 1, dtype=np.int64)
        st = self.st
        st[K.GOAL] = self.goal
        st[K.LIMIT] = -1 if problem.max_expansions is None else problem.max_expansions
        if self.budget.deadline is not None:
            st[K.CLOCK_EVERY] = Budget.EXPANSIONS_PER_CHECK
        self.rows = np.zeros((self.HEAP_ROWS, 4), dtype=np.int64)
        self.visits = np.zeros(size, dtype=np.int64)
        self.visits[0] = self.start
        st[K.N_VISITS] = 1
        self.bel[self.start] |= K.VISITED

    def _sync(self) -> None:
        """The robot's cell and k_m into the kernels' state."""
        st = self.st
        if self.km >= 2**61:
            raise OverflowError("D* Lite's k_m left the compiled search's integer range")
        st[K.START], st[K.KM] = self.start, self.km
        st[K.SC : K.SC + len(self.start_cell)] = self.start_cell

    def _room(self, more: int) -> None:
        """Room for ``more`` rows in the heap (``rows``; doubling)."""
        n = int(self.st[K.HEAP_N])
        if n + more > len(self.rows):
            rows = np.zeros((2 * (n + more), 4), dtype=np.int64)
            rows[:n] = self.rows[:n]
            self.rows = rows

    def seed(self) -> None:
        self._sync()
        self.vert[self.goal, K.RHS] = K.INF  # rhs(goal) = 0, stored as INF - 0
        self._room(1)
        n = int(self.st[K.HEAP_N])
        # g(goal) is INF and rhs(goal) 0: the key is (h + k_m, 0), as push().
        k1 = self.h(self.start_cell, self.cell(self.goal)) + self.km
        self.vert[self.goal, K.K1 :] = k1 + 1, 0
        self.rows[n] = k1, 0, self.goal, self.goal
        self.st[K.HEAP_N] = n + 1

    def start_cost(self) -> float:
        r = K.INF - int(self.vert[self.start, K.RHS])
        return INF if r == K.INF else r

    def visit(self, i: int) -> None:
        if not self.bel[i] & K.VISITED:
            self.bel[i] |= K.VISITED
            n = int(self.st[K.N_VISITS])
            self.visits[n] = i
            self.st[K.N_VISITS] = n + 1

    def visited_cells(self) -> Sequence[Cell]:
        # Padded ids to the grid's flat C-order ids, made tuples only when read.
        ids = self.visits[: int(self.st[K.N_VISITS])]
        coords = [(ids // s) % n - 1 for s, n in zip(self.strides, self.padded, strict=True)]
        return FlatCells(np.ravel_multi_index(coords, self.problem.shape), self.problem.shape)

    def learn(self, pairs: list[tuple[int, Cell]]) -> list[int]:
        # Python's belief reads the sensor for a cell not read yet; here the sensor's
        # Obs cells are written as OBS when it learns them (it learns only cells of
        # pairs), so that a first read in the kernels finds them.
        bel, known = self.bel, self.sensor.known
        changed = []
        for j, cj in pairs:
            b = bel[j] & K.BELIEF
            if b != K.OBS and known(cj) is True:
                bel[j] = (bel[j] & ~K.BELIEF) | K.OBS
                if b == K.FREE:
                    changed.append(j)
        return changed

    def best_successor(self, s: int) -> int:
        best, _, _ = K.best_move(self.vert, self.flags, self.table, s)
        assert best >= 0, "a finite g has a successor of finite g"
        return int(best)

    def update_edges(self, changed: list[int]) -> bool:
        self._sync()
        self._room(len(changed) * (len(self.delta) + 1))
        hit = K.update_edges(
            self.st, self.vert, self.flags, self.rows, self.table, self.offs, self.through_table,
            self.geo, np.asarray(changed, dtype=np.int64),
        )  # fmt: skip
        assert hit >= 0, "a finite g has a successor of finite g"
        return bool(hit)

    def compute(self) -> None:
        self._sync()
        st, budget = self.st, self.budget
        while True:
            code = K.compute(
                st, self.vert, self.flags, self.rows, self.visits, self.table, self.offs, self.geo
            )
            self.expansions = int(st[K.EXPANSIONS])
            if code == K.ROOM:
                self._room(len(self.delta) + 1)
            elif code == K.CLOCK:
                self.limit = budget.exceeded(self.expansions)
                if self.limit is not None:
                    return
            elif code == K.LIMIT:
                self.limit = Status.EXPANSION_LIMIT
                return
            else:
                return
