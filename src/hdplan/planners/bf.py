"""Greedy best-first search (paper 3.1, docs/design.md 5)."""

from __future__ import annotations

import heapq
import itertools
from typing import Any

from hdplan.grid import Cell, distance, neighbours
from hdplan.planners.base import (
    Budget,
    Options,
    PlannerSpec,
    Problem,
    Trace,
    straight_lower_bound,
    trace_back,
    tree_route_total,
)
from hdplan.planners.compiled import compiled_search
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor


def plan_bf(problem: Problem, sensor: Sensor, **options: Any) -> PlanResult:
    """Greedy best-first (:func:`search_bf`); it takes no option."""
    return BF.run(problem, sensor, **options)


def search_bf(problem: Problem, sensor: Sensor, options: Options) -> Trace:
    """Best-first on h = d(n, goal), goal test at generation; nodes are never re-opened.

    Cells are sensed when generated (lazily) unless the sensor is eager.
    Ties in h are broken by generation order.
    """
    start, goal = problem.start, problem.goal
    per = problem.periods  # () unless an axis is circular (hdplan.grid)
    budget = Budget(problem, wrap_up=0.2)  # S_route: the tree of every visit
    counter = itertools.count()
    parents: dict[Cell, Cell | None] = {start: None}
    open_heap: list[tuple[float, int, Cell]] = [(distance(start, goal, per), next(counter), start)]
    expanded: list[Cell] = []
    status = Status.NO_PATH
    path: tuple[Cell, ...] = ()

    if start == goal:
        status, path = Status.SUCCESS, (start,)
    while status is Status.NO_PATH and open_heap:
        limit = budget.exceeded(len(expanded))
        if limit is not None:
            status = limit
            break
        _, _, p = heapq.heappop(open_heap)
        expanded.append(p)
        nbrs = neighbours(p, per)
        sensor.sense(nbrs)
        for n in nbrs:
            if n in parents or not sensor.can_move(p, n, problem.corner_cutting):
                continue
            parents[n] = p
            if n == goal:
                status, path = Status.SUCCESS, trace_back(parents, goal)
                break
            heapq.heappush(open_heap, (distance(n, goal, per), next(counter), n))

    visits = expanded + ([goal] if status is Status.SUCCESS and expanded else [])
    return Trace(
        status=status,
        path=path,
        motion=path,
        visited=expanded,
        expansions=len(expanded),
        S_lb=straight_lower_bound(visits, per),
        S_route=tree_route_total(visits, parents),
    )


def kernel_bf(problem: Problem, sensor: Sensor, options: Options) -> Trace | None:
    """:func:`search_bf` compiled (:func:`hdplan.planners.compiled.compiled_search`),
    or None where no kernel applies."""
    return compiled_search("bf", problem, sensor)


BF = PlannerSpec(
    name="bf",
    search=search_bf,
    kernel=kernel_bf,
    summary="greedy best-first on the piecewise L2 distance to the goal (model-based)",
    label="BF",
    sensor_based=False,
)
