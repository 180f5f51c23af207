"""The problem a planner solves, what its search did, and its limits: the values the
planners (:mod:`hdplan.planners`) and their compiled loops (:mod:`hdplan.kernels`)
share, in a module that imports neither (they import it)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from hdplan.grid import Cell, Periods, make_periods
from hdplan.result import Status


@dataclasses.dataclass(frozen=True)
class Problem:
    """A planning problem on a digital map.

    Attributes:
      shape: Cells per axis.
      start, goal: In-grid cells.
      corner_cutting: Movement rule (see :meth:`hdplan.Sensor.can_move`).
      max_expansions: Stop with ``Status.EXPANSION_LIMIT`` after this many
        expansions (None: no limit).
      time_limit: Stop with ``Status.TIME_LIMIT`` after this many seconds [s]
        (None: no limit).
      periodic: One bool per axis, True where the axis is circular (a continuous
        joint: its last cell neighbours its first); () for none. Planners read
        :attr:`periods` and pass it to the functions of :mod:`hdplan.grid`.
    """

    shape: tuple[int, ...]
    start: Cell
    goal: Cell
    corner_cutting: bool = True
    max_expansions: int | None = None
    time_limit: float | None = None
    periodic: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        make_periods(self.shape, self.periodic)  # validates length and sizes

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def periods(self) -> Periods:
        """The ``periods`` argument of :mod:`hdplan.grid`: () when no axis is circular."""
        return make_periods(self.shape, self.periodic)


@dataclasses.dataclass(frozen=True)
class Trace:
    """What a search did, before :meth:`PlannerSpec.run` makes it a :class:`PlanResult`.

    Attributes:
      status: How it ended.
      path: The path found, start..goal (kept only on success).
      motion: The cells the robot stood on, in order (a model-based search: its path).
      visited: N's cells, in the order of their first visit.
      expansions: Node expansions (tracing steps for Class1).
      S_lb, S_route: The two lengths of the search (docs/design.md, 4); None: the
        length of the motion.
      hit_nodes, leave_nodes: Where the robot met and left obstacles.
      P: The length of the path when the search measured it (the compiled
        searches); None: :meth:`PlannerSpec.result` measures it.
    """

    status: Status
    path: Sequence[Cell]
    motion: Sequence[Cell]
    visited: Sequence[Cell]
    expansions: int
    S_lb: float | None = None
    S_route: float | None = None
    hit_nodes: Sequence[Cell] = ()
    leave_nodes: Sequence[Cell] = ()
    P: float | None = None


class Budget:
    """Expansion and time limits of a problem, checked cheaply inside search loops.

    :meth:`exceeded` guards the expansions of a search; :meth:`out_of_time` any
    other loop (straight moves, boundary tracing). Both read the clock only every
    few calls, so a run without a time limit, or far from it, costs nothing extra
    and returns exactly what it would without the checks.

    Args:
      wrap_up: The time a planner needs after its loop (metrics, the result) as a
        share of the loop's time; the loop stops at ``time_limit / (1 + wrap_up)``
        so that the whole run ends near ``time_limit``.

    Attributes:
      stopped: The limit that stopped the run (set by :meth:`out_of_time`), or None.
    """

    # The clock is read every EXPANSIONS_PER_CHECK expansions and every
    # STEPS_PER_CHECK other steps (powers of two).
    EXPANSIONS_PER_CHECK = 8
    STEPS_PER_CHECK = 64

    def __init__(self, problem: Problem, *, wrap_up: float = 0.05) -> None:
        self.max_expansions = problem.max_expansions
        # The search stops early enough to leave time for assembling the result:
        # ``wrap_up`` is that time as a share of the search's (measured for each
        # planner with scripts/bench_limits.py).
        self.deadline = (
            None
            if problem.time_limit is None
            else time.perf_counter() + problem.time_limit / (1.0 + wrap_up)
        )
        self.stopped: Status | None = None
        self._steps = 0

    def exceeded(self, expansions: int) -> Status | None:
        """The limit reached before the next expansion, or None."""
        if self.max_expansions is not None and expansions >= self.max_expansions:
            return Status.EXPANSION_LIMIT
        if self.deadline is not None and (expansions & (self.EXPANSIONS_PER_CHECK - 1)) == 0:
            if time.perf_counter() > self.deadline:
                return Status.TIME_LIMIT
        return None

    def out_of_time(self) -> bool:
        """Whether the time limit has passed (then :attr:`stopped` says so)."""
        if self.deadline is None:
            return False
        self._steps += 1
        if self._steps & (self.STEPS_PER_CHECK - 1):
            return False
        if time.perf_counter() > self.deadline:
            self.stopped = Status.TIME_LIMIT
            return True
        return False


def cells_of(flat: np.ndarray, shape: tuple[int, ...]) -> list[Cell]:
    """Flat C-order cell ids as cells."""
    if len(flat) == 0:
        return []
    return list(zip(*(axis.tolist() for axis in np.unravel_index(flat, shape)), strict=True))
