"""``hdplan.plan``: one call from a world and two cells to a :class:`PlanResult`."""

from __future__ import annotations

import dataclasses
import math
import numbers
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, InvalidProblem, TimeLimitReached, UnknownName
from hdplan.grid import check_grid_size, validate_cell
from hdplan.kernels.cache import startup_clock
from hdplan.planners import PLANNERS, Problem, Trace
from hdplan.planners.refine import with_refined_path
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld, World


def plan(
    world: World | npt.ArrayLike,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    planner: str = "hdi",
    corner_cutting: bool = True,
    eager: bool = False,
    max_expansions: int | None = None,
    time_limit: float | None = None,
    check_endpoints: bool = True,
    periodic: Sequence[bool] | None = None,
    refine: bool = False,
    refine_progress: Callable[[str], None] | None = None,
    compiled: bool = True,
    **options: Any,
) -> PlanResult:
    """Plan from start to goal in a world the planner learns only by sensing.

    The result's ``wall_time`` is the planning alone: the time this call spent
    compiling hdplan's kernels or loading them from numba's disk cache (the first
    call of a process) is its ``startup_time``, and the learned path's search
    (``refine``) is its ``refine_time``.

    Args:
      world: A :class:`hdplan.World`, or a boolean occupancy array (True = Obs),
        or anything ``np.asarray`` makes one of.
      start, goal: Cells, one index per axis (2-D arrays: (row, column)).
      planner: A key of :data:`hdplan.PLANNERS`: "bf", "astar", "class1", "hdi",
        "dstar_lite".
      corner_cutting: True: a move needs only its target Free (the paper's digital
        map). False: every cell of the move's box must be Free (Moving AI's rule).
      eager: Classify the whole grid before planning (model-based planners on a
        known map); every cell then counts as a collision check.
      max_expansions: Stop with ``Status.EXPANSION_LIMIT`` after this many
        expansions, an integer >= 1 (None: no limit).
      time_limit: Stop with ``Status.TIME_LIMIT`` after this many seconds [s], a
        finite number > 0 (None: no limit). It bounds every phase: eager
        classification, straight moves, boundary search and tracing; the run
        stops within about 10 % or 0.1 s of it (``scripts/bench_limits.py``), and
        ``wall_time`` includes eager classification.
      check_endpoints: Raise :class:`hdplan.errors.InvalidProblem` when start or
        goal is Obs (True), or return ``INVALID_START``/``INVALID_GOAL`` (False).
      periodic: One bool per axis, True where the axis is circular (a continuous
        joint: cells wrap around, distances go the short way round). Default: the
        world's ``periodic`` attribute if it has one (a scene's continuous
        joints), else no circular axis.
      refine: After a successful run, also find the learned path: the shortest
        path through the cells the robot sensed as Free, with no new check
        (:func:`hdplan.planners.refine.refine_path`); it is the result's ``refined_path``
        and ``P_refined``. Under a ``time_limit`` it is searched for only until
        the limit; when that runs out first, both stay empty (``P_refined`` None).
      refine_progress: Called with one line every few seconds while a long
        learned-path search runs (None: silent).
      compiled: True: each planner runs its compiled path (numba) where one applies
        to the problem (:attr:`hdplan.PlannerSpec.kernel`; A* and BF, HD-I's
        boundary search, D* Lite, the learned path), and its Python loop elsewhere
        (circular axes, hooks, grids too large for flat ids). False: always the
        Python loop, the reference of the compiled path. Both give the same result,
        bit for bit (status, path, motion, N, S, P, checks, the cells sensed in
        order); only ``wall_time`` differs. Class1 has no compiled path; HD-I's
        Python loop keeps the compiled choice of the best OPEN node
        (:mod:`hdplan.kernels.select`), whose NumPy reference is in the tests.
      **options: The planner's options, the fields of its options class
        (``PLANNERS[planner].options``): ``alpha``, ``lookahead`` (hdi);
        ``direction``, ``lookahead`` (class1); ``lookahead`` (dstar_lite).

    Returns:
      The :class:`PlanResult`; "no path" is its status, not an exception.

    Raises:
      InvalidOption: A limit or flag of the wrong type or out of range (NaN, a
        negative or zero limit, ``max_expansions=2.5``, ``corner_cutting="no"``,
        ``compiled=1``).
    """
    with startup_clock() as clock:
        result, refining = _plan(
            world, start, goal, planner=planner, corner_cutting=corner_cutting, eager=eager,
            max_expansions=max_expansions, time_limit=time_limit,
            check_endpoints=check_endpoints, periodic=periodic, compiled=compiled,
            options=options,
        )  # fmt: skip
        planning_startup = clock.seconds
        result = dataclasses.replace(
            result,
            wall_time=max(0.0, result.wall_time - planning_startup),
            startup_time=planning_startup,
        )
        if not (refine and result.success and refining is not None):
            return result
        problem, sensor, deadline = refining
        t1 = time.perf_counter()
        refined = with_refined_path(
            result, problem, sensor, deadline=deadline, progress=refine_progress,
            compiled=compiled,
        )  # fmt: skip
        spent = time.perf_counter() - t1 - (clock.seconds - planning_startup)
        return dataclasses.replace(refined, refine_time=max(0.0, spent), startup_time=clock.seconds)


_Refining = tuple[Problem, Sensor, float | None]


def _plan(
    world: World | npt.ArrayLike,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    planner: str,
    corner_cutting: bool,
    eager: bool,
    max_expansions: int | None,
    time_limit: float | None,
    check_endpoints: bool,
    periodic: Sequence[bool] | None,
    compiled: bool,
    options: dict[str, Any],
) -> tuple[PlanResult, _Refining | None]:
    """:func:`plan` without the learned path: the result, and what the learned path's
    search needs (the problem, the sensor, the deadline), or None when it has no
    path to refine."""
    t0 = time.perf_counter()
    _check_flags(corner_cutting=corner_cutting, eager=eager, check_endpoints=check_endpoints,
                 compiled=compiled)  # fmt: skip
    max_expansions = _check_max_expansions(max_expansions)
    time_limit = _check_time_limit(time_limit)
    if not isinstance(world, World):
        world = ArrayWorld(np.asarray(world))
    if planner not in PLANNERS:
        raise UnknownName("planner", planner, PLANNERS)
    spec = PLANNERS[planner]
    shape = tuple(int(n) for n in world.shape)
    if len(shape) < 2:
        raise InvalidProblem(f"the map must have at least 2 dimensions, got shape {shape}")
    check_grid_size(shape)
    s = validate_cell(start, shape, "start")
    g = validate_cell(goal, shape, "goal")
    circular = tuple(
        bool(p) for p in (getattr(world, "periodic", ()) if periodic is None else periodic)
    )
    problem = Problem(
        shape=shape,
        start=s,
        goal=g,
        corner_cutting=bool(corner_cutting),
        max_expansions=max_expansions,
        time_limit=time_limit,
        periodic=circular if any(circular) else (),
    )
    deadline = None if time_limit is None else t0 + time_limit
    try:
        sensor = Sensor(world, eager=bool(eager), deadline=deadline, periodic=problem.periodic)
    except TimeLimitReached:  # eager classification did not finish in time
        return _invalid(
            spec.name,
            problem,
            Sensor(world, periodic=problem.periodic),
            Status.TIME_LIMIT,
            started=t0,
        ), None
    endpoints = ((s, "start", Status.INVALID_START), (g, "goal", Status.INVALID_GOAL))
    for cell, what, status in endpoints:
        if sensor.is_obs(cell):
            if check_endpoints:
                raise InvalidProblem(f"the {what} cell {cell} is Obs; choose a Free cell")
            return _invalid(spec.name, problem, sensor, status), None
    # A planner for another dimension: name those of its kind that plan in this one.
    spec.check_dimension(problem, [n for n, o in PLANNERS.items() if o.applies_to(problem.ndim)
                                   and o.sensor_based == spec.sensor_based])  # fmt: skip
    if not eager:
        return spec.run(problem, sensor, compiled=compiled, **options), (problem, sensor, deadline)
    # Eager: the planner gets what is left of the time limit, and its wall time
    # includes the classification.
    before = time.perf_counter() - t0
    if deadline is not None:
        left = deadline - time.perf_counter()
        if left <= 0:
            return _invalid(spec.name, problem, sensor, Status.TIME_LIMIT, started=t0), None
        problem = dataclasses.replace(problem, time_limit=left)
    result = spec.run(problem, sensor, compiled=compiled, **options)
    result = dataclasses.replace(result, wall_time=result.wall_time + before)
    return result, (problem, sensor, deadline)


def _check_flags(**flags: Any) -> None:
    for name, value in flags.items():
        if not isinstance(value, bool | np.bool_):
            raise InvalidOption(f"{name} must be True or False, got {value!r}")


def _check_max_expansions(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise InvalidOption(f"max_expansions must be an integer >= 1 or None, got {value!r}")
    if not 1 <= int(value) <= MAX_EXPANSIONS:
        raise InvalidOption(
            f"max_expansions must be an integer >= 1 (at most 2^62) or None, got {value!r}"
        )
    return int(value)


# The largest expansion limit: the compiled searches count in 64-bit integers.
MAX_EXPANSIONS = 1 << 62


def _check_time_limit(value: Any) -> float | None:
    if value is None:
        return None
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
    if not ok or not math.isfinite(value) or value <= 0:
        raise InvalidOption(
            f"time_limit must be a finite number of seconds > 0 or None, got {value!r}"
        )
    return float(value)


def _invalid(
    planner: str,
    problem: Problem,
    sensor: Sensor,
    status: Status,
    *,
    started: float | None = None,
) -> PlanResult:
    trace = Trace(status=status, path=(), motion=(), visited=(), expansions=0)
    return PLANNERS[planner].result(
        problem,
        sensor,
        trace,
        started=time.perf_counter() if started is None else started,
        options={},
    )
