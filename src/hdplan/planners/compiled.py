"""The compiled paths of A* and BF, and when a problem takes them.

Both planners run the same search either as a Python heap loop on tuples (their
``search``, which always applies: circular axes, any world, any Problem) or as a
compiled loop on flat cell ids, one for both planners in each case:
:mod:`hdplan.kernels.grid` when the whole grid is known, :mod:`hdplan.kernels.lazy`
when the sensor is lazy. The results are the same field for field
(``tests/test_speed_identity.py`` runs ``hdplan.plan(..., compiled=False)`` against
``compiled=True``); :func:`compiled_search` is the planners'
:attr:`~hdplan.planners.base.PlannerSpec.kernel`: the compiled loop where one
applies, else None (the planner's Python loop then runs).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from hdplan.kernels import grid as _grid_kernels
from hdplan.kernels import lazy as _lazy_kernels
from hdplan.planners.base import Problem, Trace, cells_of
from hdplan.result import FlatCells
from hdplan.sensing import Sensor

if TYPE_CHECKING:  # (kernels.grid imports the planners: a module imported first of all)
    from hdplan.kernels.grid import GridSearch


def compiled_search(planner: str, problem: Problem, sensor: Sensor) -> Trace | None:
    """A* (``"astar"``) or BF (``"bf"``) through a compiled loop, or None where none
    applies (the planner's Python loop then runs).

    BF with start == goal stays on the loop (it succeeds before any search).
    """
    if planner == "bf" and problem.start == problem.goal:
        return None
    occ = known_grid(problem, sensor)
    if occ is not None:  # the whole grid is known: one compiled call, the same search
        k = _grid_kernels.search(planner, occ, problem)
        # BF's last visit is the goal it generated; its visited cells are its expansions.
        visits = k.visits if planner == "astar" else k.visits[: k.expansions]
        return known_grid_trace(k, visits, problem.shape)
    if lazy_flat(problem, sensor):  # lazy, on flat ids: compiled, back to Python to sense
        return _lazy_kernels.search(planner, problem, sensor)
    return None


def known_grid(problem: Problem, sensor: Sensor) -> np.ndarray | None:
    """The occupancy grid a compiled known-grid search may run on, else None.

    The kernels (:mod:`hdplan.kernels.grid`) need the whole grid known
    (an eager sensor) and no circular axis (their neighbours do not wrap); under a
    time limit they stop where the Python loops read the clock. A Problem field they
    do not know (a movement rule added later) sends the search to the Python loop,
    which always applies.
    """
    occ = sensor.occupancy
    if occ is None or any(problem.periodic) or not kernel_knows(problem):
        return None
    return occ


def lazy_flat(problem: Problem, sensor: Sensor) -> bool:
    """Whether the compiled lazy A*/BF (:mod:`hdplan.kernels.lazy`) applies.

    It needs a lazy sensor whose cells have int64 ids (:attr:`hdplan.Sensor.can_go_flat`)
    and no circular axis (its neighbours do not wrap), and knows the Problem fields of
    :func:`known_grid`; anything else goes to the Python loop.
    """
    return (
        sensor.occupancy is None
        and sensor.can_go_flat
        and not any(problem.periodic)
        and not sensor.periods
        and kernel_knows(problem)
    )


def kernel_knows(problem: Problem) -> bool:
    """Whether every field of the problem is one the compiled searches know (A*, BF,
    D* Lite); a field added later (a new movement rule) sends them to Python."""
    return {f.name for f in dataclasses.fields(problem)} == _KERNEL_FIELDS


_KERNEL_FIELDS = {
    "shape", "start", "goal", "corner_cutting", "max_expansions", "time_limit", "periodic"
}  # fmt: skip


def known_grid_trace(found: GridSearch, visited: np.ndarray, shape: tuple[int, ...]) -> Trace:
    """The trace of a compiled known-grid search (:mod:`hdplan.kernels.grid`).

    Its path is also its motion. visited: flat ids of the expanded nodes.
    """
    path = cells_of(found.path, shape)
    return Trace(
        status=found.status,
        path=path,
        motion=path,
        visited=FlatCells(visited, shape) if len(visited) else (),
        expansions=found.expansions,
        S_lb=found.S_lb,
        S_route=found.S_route,
        P=found.P,
    )
