"""A* search (paper 3.2, docs/design.md 6)."""

from __future__ import annotations

import heapq
import itertools
from typing import Any

from hdplan.grid import LENGTH_TOL, Cell, distance, neighbour_steps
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


def plan_astar(problem: Problem, sensor: Sensor, **options: Any) -> PlanResult:
    """A* (:func:`search_astar`); it takes no option."""
    return ASTAR.run(problem, sensor, **options)


def search_astar(problem: Problem, sensor: Sensor, options: Options) -> Trace:
    """A* with f = g + h, h = d(n, goal); goal test when the goal is popped.

    A node reached more cheaply gets its pointer redirected, and a CLOSED node that
    improves goes back to OPEN (never happens with the consistent metric d, but the
    rule is kept). Ties in f prefer the lower h (deeper node), then generation order.
    Cells are sensed when generated (lazily) unless the sensor is eager.
    """
    start, goal = problem.start, problem.goal
    per = problem.periods  # () unless an axis is circular (hdplan.grid)
    budget = Budget(problem, wrap_up=0.2)  # S_route: the tree of every visit
    counter = itertools.count()
    g: dict[Cell, float] = {start: 0.0}
    parents: dict[Cell, Cell | None] = {start: None}
    closed: set[Cell] = set()
    h0 = distance(start, goal, per)
    open_heap: list[tuple[float, float, int, Cell]] = [(h0, h0, next(counter), start)]
    expanded: list[Cell] = []
    visit_parent: dict[Cell, Cell | None] = {}
    status = Status.NO_PATH
    path: tuple[Cell, ...] = ()
    expansions = 0

    while open_heap:
        limit = budget.exceeded(expansions)
        if limit is not None:
            status = limit
            break
        f, h, _, p = heapq.heappop(open_heap)
        if p in closed or f > g[p] + h + LENGTH_TOL:
            continue  # a stale heap entry
        closed.add(p)
        expansions += 1
        if p not in visit_parent:
            expanded.append(p)
            visit_parent[p] = parents[p]
        if p == goal:
            status, path = Status.SUCCESS, trace_back(parents, goal)
            break
        steps = neighbour_steps(p, per)
        sensor.sense(n for n, _ in steps)
        gp = g[p]
        for n, step in steps:
            if not sensor.can_move(p, n, problem.corner_cutting):
                continue
            gn = gp + step
            old = g.get(n)
            if old is not None and old <= gn + LENGTH_TOL * 1e-3:
                continue
            g[n] = gn
            parents[n] = p
            closed.discard(n)  # re-open an improved CLOSED node
            hn = distance(n, goal, per)
            heapq.heappush(open_heap, (gn + hn, hn, next(counter), n))

    return Trace(
        status=status,
        path=path,
        motion=path,
        visited=expanded,
        expansions=expansions,
        S_lb=straight_lower_bound(expanded, per),
        S_route=tree_route_total(expanded, visit_parent),
    )


def kernel_astar(problem: Problem, sensor: Sensor, options: Options) -> Trace | None:
    """:func:`search_astar` compiled (:func:`hdplan.planners.compiled.compiled_search`),
    or None where no kernel applies."""
    return compiled_search("astar", problem, sensor)


ASTAR = PlannerSpec(
    name="astar",
    search=search_astar,
    kernel=kernel_astar,
    summary="A*: shortest path on the 3^m - 1 grid (model-based)",
    label="A*",
    sensor_based=False,
)
