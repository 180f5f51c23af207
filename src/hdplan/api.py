"""``hdplan.plan``: one call from a world and two cells to a :class:`PlanResult`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidProblem, UnknownName
from hdplan.grid import validate_cell
from hdplan.planners import PLANNERS, Problem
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
    **options: Any,
) -> PlanResult:
    """Plan from start to goal in a world the planner learns only by sensing.

    Args:
      world: A :class:`hdplan.World`, or a boolean occupancy array (True = Obs),
        or anything ``np.asarray`` makes one of.
      start, goal: Cells, one index per axis (2-D arrays: (row, column)).
      planner: A key of :data:`hdplan.PLANNERS`: "bf", "astar", "class1", "hdi".
      corner_cutting: True: a move needs only its target Free (the paper's digital
        map). False: every cell of the move's box must be Free (Moving AI's rule).
      eager: Classify the whole grid before planning (model-based planners on a
        known map); every cell then counts as a collision check.
      max_expansions: Stop with ``Status.EXPANSION_LIMIT`` after this many
        expansions (None: no limit).
      time_limit: Stop with ``Status.TIME_LIMIT`` after this many seconds [s].
      check_endpoints: Raise :class:`hdplan.errors.InvalidProblem` when start or
        goal is Obs (True), or return ``INVALID_START``/``INVALID_GOAL`` (False).
      periodic: One bool per axis, True where the axis is circular (a continuous
        joint: cells wrap around, distances go the short way round). Default: the
        world's ``periodic`` attribute if it has one (a scene's continuous
        joints), else no circular axis.
      refine: After a successful run, also find the learned path: the shortest
        path through the cells the robot sensed as Free, with no new check
        (:func:`hdplan.refine.refine_path`); it is the result's ``refined_path``
        and ``P_refined``.
      **options: Planner options: ``alpha``, ``lookahead`` (hdi); ``direction``,
        ``lookahead`` (class1).

    Returns:
      The :class:`PlanResult`; "no path" is its status, not an exception.
    """
    if not isinstance(world, World):
        world = ArrayWorld(np.asarray(world))
    if planner not in PLANNERS:
        raise UnknownName("planner", planner, PLANNERS)
    spec = PLANNERS[planner]
    shape = tuple(int(n) for n in world.shape)
    if len(shape) < 2:
        raise InvalidProblem(f"the map must have at least 2 dimensions, got shape {shape}")
    s = validate_cell(start, shape, "start")
    g = validate_cell(goal, shape, "goal")
    circular = tuple(
        bool(p) for p in (getattr(world, "periodic", ()) if periodic is None else periodic)
    )
    problem = Problem(
        shape=shape,
        start=s,
        goal=g,
        corner_cutting=corner_cutting,
        max_expansions=max_expansions,
        time_limit=time_limit,
        periodic=circular if any(circular) else (),
    )
    sensor = Sensor(world, eager=eager, periodic=problem.periodic)
    endpoints = ((s, "start", Status.INVALID_START), (g, "goal", Status.INVALID_GOAL))
    for cell, what, status in endpoints:
        if sensor.is_obs(cell):
            if check_endpoints:
                raise InvalidProblem(f"the {what} cell {cell} is Obs; choose a Free cell")
            return _invalid(spec.name, problem, sensor, status)
    result = spec.run(problem, sensor, **options)
    if refine and result.success:
        from hdplan.refine import with_refined_path

        result = with_refined_path(result, problem, sensor)
    return result


def _invalid(planner: str, problem: Problem, sensor: Sensor, status: Status) -> PlanResult:
    import time

    from hdplan.planners.base import make_result

    return make_result(
        planner=planner,
        options={},
        problem=problem,
        sensor=sensor,
        status=status,
        path=(),
        motion=(),
        visited=(),
        S=0.0,
        S_lb=0.0,
        S_route=0.0,
        expansions=0,
        started=time.perf_counter(),
    )
