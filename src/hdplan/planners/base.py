"""What every planner shares: the problem, the planner signature, limits, and metrics."""

from __future__ import annotations

import dataclasses
import itertools
import math
import operator
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hdplan.grid import (
    Cell,
    Periods,
    distance,
    make_periods,
    move_cost,
    path_length,
)
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor

if TYPE_CHECKING:  # the kernels' module loads numba: only its result type is needed here
    from hdplan.planners._grid_kernels import GridSearch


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


class PlannerFn(Protocol):
    def __call__(self, problem: Problem, sensor: Sensor, **options: Any) -> PlanResult: ...


@dataclasses.dataclass(frozen=True)
class PlannerSpec:
    """A registered planner.

    Attributes:
      name: Registry key.
      run: The planner function.
      summary: One line for listings.
      sensor_based: True for planners that move a robot in an unknown map.
      max_dim: Highest dimension it plans in (None: any m >= 2).
      defaults: Its options and their default values.
    """

    name: str
    run: PlannerFn
    summary: str
    sensor_based: bool
    max_dim: int | None
    defaults: Mapping[str, Any]

    def applies_to(self, ndim: int) -> bool:
        return ndim >= 2 and (self.max_dim is None or ndim <= self.max_dim)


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


def known_grid(problem: Problem, sensor: Sensor) -> np.ndarray | None:
    """The occupancy grid a compiled known-grid search may run on, else None.

    The kernels (:mod:`hdplan.planners._grid_kernels`) need the whole grid known
    (an eager sensor), no time limit (they do not look at the clock) and no circular
    axis (their neighbours do not wrap); a Problem
    field they do not know (a movement rule added later) sends the search to the
    Python loop, which always applies.
    """
    occ = sensor.occupancy
    if occ is None or problem.time_limit is not None or any(problem.periodic):
        return None
    if {f.name for f in dataclasses.fields(problem)} != _KERNEL_FIELDS:
        return None
    return occ


_KERNEL_FIELDS = {
    "shape", "start", "goal", "corner_cutting", "max_expansions", "time_limit", "periodic"
}  # fmt: skip


def known_grid_result(
    planner: str,
    problem: Problem,
    sensor: Sensor,
    found: GridSearch,
    visited: np.ndarray,
    started: float,
) -> PlanResult:
    """The result of a compiled known-grid search (:mod:`hdplan.planners._grid_kernels`).

    Its path is also its motion; S is the paper's S_lb, as for the Python loops.
    visited: flat ids of the expanded nodes.
    """
    path = cells_of(found.path, problem.shape)
    return make_result(
        planner=planner,
        options={},
        problem=problem,
        sensor=sensor,
        status=found.status,
        path=path,
        motion=path,
        visited=cells_of(visited, problem.shape),
        S=found.S_lb,
        S_lb=found.S_lb,
        S_route=found.S_route,
        expansions=found.expansions,
        started=started,
    )


def cells_of(flat: np.ndarray, shape: tuple[int, ...]) -> list[Cell]:
    """Flat C-order cell ids as cells."""
    if len(flat) == 0:
        return []
    return list(zip(*(axis.tolist() for axis in np.unravel_index(flat, shape)), strict=True))


def straight_lower_bound(visits: Sequence[Cell], periods: Periods = ()) -> float:
    """S_lb: sum of d(v_i, v_i+1) over consecutive visits."""
    return math.fsum(distance(a, b, periods) for a, b in itertools.pairwise(visits))


def tree_route_total(visits: Sequence[Cell], parents: Mapping[Cell, Cell | None]) -> float:
    """S_route of a model-based search: consecutive visits travelled along the tree.

    Args:
      visits: Visited cells in order; the first is the root, and each later one's
        parent (as it was when the cell was visited) comes before it.
      parents: Each visit's parent at its visit (None for the root).
    """
    from hdplan.tree import SearchTree

    if len(visits) < 2:
        return 0.0
    index = {c: i for i, c in enumerate(visits)}
    parent_ids = [0] * len(visits)
    steps = [0.0] * len(visits)
    for i in range(1, len(visits)):
        c = visits[i]
        p = parents[c]
        assert p is not None, "only the root has no parent"
        parent_ids[i] = index[p]
        steps[i] = move_cost(p, c)
    tree = SearchTree.from_parents(list(visits), parent_ids, steps)
    ids = np.arange(len(visits), dtype=np.intp)
    return float(math.fsum(tree.route_lengths(ids[:-1], ids[1:]).tolist()))


def trace_back(parents: Mapping[Cell, Cell | None], end: Cell) -> tuple[Cell, ...]:
    """Follow pointers from end back to the root; return root..end."""
    out = [end]
    p = parents[end]
    while p is not None:
        out.append(p)
        p = parents[p]
    return tuple(reversed(out))


def make_result(
    *,
    planner: str,
    options: Mapping[str, Any],
    problem: Problem,
    sensor: Sensor,
    status: Status,
    path: Sequence[Cell],
    motion: Sequence[Cell],
    visited: Sequence[Cell],
    S: float,
    S_lb: float,
    S_route: float,
    expansions: int,
    started: float,
    hit_nodes: Sequence[Cell] = (),
    leave_nodes: Sequence[Cell] = (),
) -> PlanResult:
    """Assemble a :class:`PlanResult`; P is recomputed from the path."""
    path_t = tuple(path) if status is Status.SUCCESS else ()
    return PlanResult(
        planner=planner,
        options=dict(options),
        status=status,
        start=problem.start,
        goal=problem.goal,
        path=path_t,
        motion=tuple(motion),
        visited=tuple(visited),
        N=len(visited),
        S=S,
        S_lb=S_lb,
        S_route=S_route,
        P=path_length(path_t),
        checks=sensor.checks,
        hits=len(hit_nodes),
        hit_nodes=tuple(hit_nodes),
        leave_nodes=tuple(leave_nodes),
        expansions=expansions,
        wall_time=time.perf_counter() - started,
        sensing="eager" if sensor.eager else "lazy",
        corner_cutting=problem.corner_cutting,
        shape=problem.shape,
    )


def check_no_options(planner: str, options: Mapping[str, Any], allowed: Sequence[str]) -> None:
    """Raise InvalidOption for an option the planner does not take."""
    from hdplan.errors import InvalidOption

    unknown = sorted(set(options) - set(allowed))
    if unknown:
        allowed_s = ", ".join(sorted(allowed)) or "(none)"
        raise InvalidOption(
            f"planner {planner!r} does not take option(s) {', '.join(unknown)}; "
            f"its options are: {allowed_s}"
        )


def int_option(name: str, value: Any, *, minimum: int = 0) -> int:
    """An integer option (numpy integers too), or InvalidOption."""
    from hdplan.errors import InvalidOption

    try:
        n = operator.index(value)
    except TypeError:
        n = None
    if n is None or isinstance(value, bool) or n < minimum:
        raise InvalidOption(f"{name} must be an integer >= {minimum}, got {value!r}")
    return n


def real_option(name: str, value: Any) -> float:
    """A real-number option (numpy floats too, not bools or strings), or InvalidOption."""
    import numbers

    from hdplan.errors import InvalidOption

    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidOption(f"{name} must be a number, got {value!r}")
    return float(value)
