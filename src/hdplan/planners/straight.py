"""The straight phase shared by the sensor-based planners (Class1 and HD-I, step 2)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hdplan.grid import Cell, Periods, segment_step
from hdplan.result import Status
from hdplan.sensing import Sensor

if TYPE_CHECKING:
    from hdplan.planners.base import Budget


def go_straight(
    sensor: Sensor,
    cur: Cell,
    goal: Cell,
    corner_cutting: bool,
    budget: Budget | None = None,
    periods: Periods = (),
) -> list[Cell]:
    """Step along the digital segment toward the goal until blocked or at the goal.

    Args:
      budget: Stop early when its time limit passes (then ``budget.stopped`` is set).
      periods: The problem's circular axes (:mod:`hdplan.grid`); the segment goes
        the short way round them.

    Returns:
      The cells stepped onto, in order (empty when the first step is blocked). The
      robot ends on the last one, or on ``cur`` if the list is empty.
    """
    steps: list[Cell] = []
    while cur != goal:
        if budget is not None and budget.out_of_time():
            break
        nxt = segment_step(cur, goal, periods)
        if not sensor.can_move(cur, nxt, corner_cutting):
            break
        steps.append(nxt)
        cur = nxt
    return steps


def straight_end(cur: Cell, goal: Cell, budget: Budget, hits: list[Cell]) -> Status | None:
    """How a straight phase that stopped at ``cur`` ends the run, if it does.

    Returns:
      SUCCESS at the goal, the budget's stop when it ran out, else None: ``cur`` is a
      hit node, appended to ``hits`` (the boundary phase starts there).
    """
    if cur == goal:
        return Status.SUCCESS
    if budget.stopped is not None:
        return budget.stopped
    hits.append(cur)
    return None


def lookahead_free(
    sensor: Sensor,
    cell: Cell,
    goal: Cell,
    k: int,
    corner_cutting: bool,
    periods: Periods = (),
) -> bool:
    """Whether the next k steps of the digital segment from ``cell`` toward the goal are free.

    Stops early (True) when the segment reaches the goal.
    """
    cur = cell
    for _ in range(k):
        if cur == goal:
            return True
        nxt = segment_step(cur, goal, periods)
        if not sensor.can_move(cur, nxt, corner_cutting):
            return False
        cur = nxt
    return True
