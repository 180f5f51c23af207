"""D* Lite (Koenig & Likhachev, AAAI 2002, the optimised version of their Fig. 4) on
HD-I's sensing model, in any dimension m >= 2.

The robot assumes every unknown cell Free, plans a shortest path from the goal back
to itself, steps one cell along it, senses what HD-I's robot senses, and when a
cell it believed Free turns out Obs, updates the vertices whose edges changed and
replans incrementally (the key modifier k_m keeps the old queue entries valid as
the robot moves). It stops at the goal, or with "no path" when the start's g
becomes infinite: no path through the believed map, and so none in the true map.

Sensing, at every cell the robot stands on (the start included): its 3^m - 1
neighbours (the skin of docs/design.md, 2), and, with ``lookahead`` k >= 1, the next
k cells of the digital segment toward the goal, stopping at the first blocked one,
exactly as HD-I's look-ahead test senses them (:func:`lookahead_free`). Without
corner cutting the box cells of every move to a neighbour are neighbours
themselves, so every move the robot makes is one it has sensed.

Inside, a cell is a flat integer id on the grid padded by one cell on every side,
so a neighbour is ``id + delta[k]`` from a precomputed offset table and the cells
outside the grid (Obs) need no bounds test. On circular axes (continuous joints) a
cell on the seam takes a move table of its own, whose deltas step across the seam
to the cell on the other side (:mod:`hdplan.planners.dstar_loop`), and the heuristic takes each
circular axis's difference the short way round; nothing else changes. The queue is
a binary heap with lazy deletion: a vertex's live entry is the one object stored for
it in ``entry``, every other heap item for it is stale and skipped.

The run itself, on dicts, is :class:`hdplan.planners.dstar_loop.DStarLiteRun` (the
Python loop). Where it applies (:func:`compiled_applies`: no circular axis, no
``on_step`` hook, a padded grid that fits dense arrays) the run keeps g, rhs, the
live keys and the belief in arrays and runs the search, the edge updates and the
robot's next cell compiled (:class:`hdplan.planners.dstar_arrays.CompiledRun`,
:mod:`hdplan.kernels.dstar`), with the same results field by field; the dicts are
the reference (``hdplan.plan(..., compiled=False)``) and the fallback.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from hdplan.errors import InvalidOption
from hdplan.grid import Cell
from hdplan.kernels import dstar as K
from hdplan.planners.base import Options, PlannerSpec, Problem, Trace, option
from hdplan.planners.compiled import kernel_knows
from hdplan.planners.dstar_arrays import CompiledRun
from hdplan.planners.dstar_loop import DStarLiteRun, StepHook
from hdplan.result import PlanResult
from hdplan.sensing import Sensor


@dataclasses.dataclass(frozen=True, kw_only=True)
class DStarLiteOptions(Options):
    """D* Lite's options.

    Attributes:
      lookahead: Cells of the digital segment toward the goal sensed from every cell
        the robot stands on, besides its neighbours (>= 0).
      on_step: Optional ``f(cell, plan_cost)``, called after every (re)plan with the
        robot's cell and the cost of its current plan (for tests and progress; it
        is not recorded in the result).
    """

    lookahead: int = option(1, help="cells sensed toward the goal", type=int)
    on_step: StepHook | None = option(None, help="called after every (re)plan", hook=True)

    def __post_init__(self) -> None:
        super().__post_init__()  # lookahead: an integer >= 0
        if self.on_step is not None and not callable(self.on_step):
            raise InvalidOption(f"on_step must be callable or None, got {self.on_step!r}")


def plan_dstar_lite(problem: Problem, sensor: Sensor, **options: Any) -> PlanResult:
    """D* Lite (:func:`search_dstar_lite`) with :class:`DStarLiteOptions`."""
    return DSTAR_LITE.run(problem, sensor, **options)


def search_dstar_lite(problem: Problem, sensor: Sensor, options: DStarLiteOptions) -> Trace:
    """D* Lite with the free-space assumption in an m-dimensional unknown map.

    Metrics (docs/design.md, 10): N counts the distinct cells the robot stood on
    or the search expanded; ``expansions`` the vertex expansions (over- and
    under-consistent, every repeat counted); S the robot's motion; P its motion with
    loops removed (a cell met again cuts the walk back to its first visit); hits
    the cells where a newly sensed Obs cell lay on the plan being followed (on one
    of its cells or, without corner cutting, in the box of one of its moves).
    Ties between successors of equal cost go to the first in
    :func:`hdplan.grid.neighbour_offsets` order; queue ties to the lower cell id.
    This is the Python loop (:class:`~hdplan.planners.dstar_loop.DStarLiteRun`, on
    dicts); :func:`kernel_dstar_lite` is its compiled twin.
    """
    return _trace(
        DStarLiteRun(problem, sensor, lookahead=options.lookahead, on_step=options.on_step)
    )


def kernel_dstar_lite(problem: Problem, sensor: Sensor, options: DStarLiteOptions) -> Trace | None:
    """:func:`search_dstar_lite` on dense arrays with the search compiled
    (:class:`~hdplan.planners.dstar_arrays.CompiledRun`): the same trace; None where
    it does not apply (:func:`compiled_applies`)."""
    if not compiled_applies(problem, sensor, options):
        return None
    return _trace(CompiledRun(problem, sensor, lookahead=options.lookahead, on_step=None))


def _trace(run: DStarLiteRun) -> Trace:
    """Drive the run to its end; its trace."""
    status = run.drive()
    motion = [run.cell(i) for i in run.motion]
    return Trace(
        status=status,
        path=remove_loops(motion),
        motion=motion,
        visited=run.visited_cells(),
        expansions=run.expansions,
        hit_nodes=[run.cell(i) for i in run.hits],
    )


DSTAR_LITE = PlannerSpec(
    name="dstar_lite",
    search=search_dstar_lite,
    kernel=kernel_dstar_lite,
    summary="D* Lite: replans shortest paths as it senses, unknown cells Free "
    "(sensor-based, any m)",
    label="D* Lite",
    sensor_based=True,
    options=DStarLiteOptions,
)


def remove_loops(motion: Sequence[Cell]) -> list[Cell]:
    """The walk with its loops removed: when a cell comes again, cut back to its first visit.

    Consecutive cells of the result are consecutive cells of the walk, so neighbours.
    """
    out: list[Cell] = []
    at: dict[Cell, int] = {}
    for c in motion:
        i = at.get(c)
        if i is None:
            at[c] = len(out)
            out.append(c)
            continue
        for d in out[i + 1 :]:
            del at[d]
        del out[i + 1 :]
    return out


def compiled_applies(problem: Problem, sensor: Sensor, options: DStarLiteOptions) -> bool:
    """Whether the run takes the compiled search (:mod:`hdplan.kernels.dstar`).

    It needs no circular axis (its moves do not cross seams), no ``on_step`` hook
    (which may look at or change the sensor between steps), a padded grid of at most
    :data:`~hdplan.kernels.dstar.MAX_CELLS` cells, and knows the Problem
    fields of the A*/BF kernels (:mod:`hdplan.planners.compiled`); anything else runs
    on the Python dicts, which always apply.
    """
    return (
        options.on_step is None
        and not problem.periods
        and not sensor.periods
        and math.prod(n + 2 for n in problem.shape) <= K.MAX_CELLS
        and kernel_knows(problem)
    )
