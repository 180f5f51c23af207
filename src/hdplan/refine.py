"""The learned path: the shortest path through what the robot itself sensed as Free.

A sensor-based planner (HD-I, Class1) selects its path while it explores: straight
runs and, around each obstacle, the tree route from the hit node to the leave
node. When it reaches the goal it has sensed far more Free cells than that path
uses, and the shortest path through those cells is often much shorter. This
module finds it with A* restricted to the cells the robot's sensor classified as
Free: no new collision check, no knowledge of the map beyond the robot's own.

The selected path's cells are all known Free (the robot stood on them), so the
learned path is never longer than it: P_refined <= P.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools

from hdplan.grid import LENGTH_TOL, Cell, box_cells, distance, neighbour_steps, path_length
from hdplan.planners.base import Problem, trace_back
from hdplan.result import PlanResult
from hdplan.sensing import Sensor


def refine_path(problem: Problem, sensor: Sensor) -> tuple[Cell, ...]:
    """The shortest path from start to goal through cells the sensor knows are Free.

    A* on the problem's grid (its movement rule and circular axes), where a cell
    may be entered only if ``sensor.known(cell) is False`` (sensed, and Free);
    without corner cutting the cells of a move's box must be known Free too.
    Nothing is sensed: ``sensor.checks`` is unchanged.

    Returns:
      The path, start to goal; empty when the known Free cells do not connect them.
    """
    start, goal, per = problem.start, problem.goal, problem.periods
    cc = problem.corner_cutting
    if sensor.known(start) is not False or sensor.known(goal) is not False:
        return ()

    def free(c: Cell) -> bool:
        return sensor.known(c) is False

    counter = itertools.count()
    g: dict[Cell, float] = {start: 0.0}
    parents: dict[Cell, Cell | None] = {start: None}
    closed: set[Cell] = set()
    h0 = distance(start, goal, per)
    heap: list[tuple[float, float, int, Cell]] = [(h0, h0, next(counter), start)]
    while heap:
        f, h, _, p = heapq.heappop(heap)
        if p in closed or f > g[p] + h + LENGTH_TOL:
            continue
        if p == goal:
            return trace_back(parents, goal)
        closed.add(p)
        gp = g[p]
        for n, step in neighbour_steps(p, per):
            if n in closed or not free(n):
                continue
            if not cc and not all(free(b) for b in box_cells(p, n)):
                continue
            gn = gp + step
            old = g.get(n)
            if old is not None and old <= gn + LENGTH_TOL * 1e-3:
                continue
            g[n] = gn
            parents[n] = p
            hn = distance(n, goal, per)
            heapq.heappush(heap, (gn + hn, hn, next(counter), n))
    return ()


def with_refined_path(result: PlanResult, problem: Problem, sensor: Sensor) -> PlanResult:
    """The result with ``refined_path`` and ``P_refined`` set (unchanged unless successful)."""
    if not result.success:
        return result
    path = refine_path(problem, sensor)
    if not path:  # cannot happen after a success: the selected path is known Free
        return result
    return dataclasses.replace(result, refined_path=path, P_refined=path_length(path))
