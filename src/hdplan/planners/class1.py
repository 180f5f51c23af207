"""Class1 (paper 3.3, docs/design.md 7): go straight, trace the obstacle boundary by
chain coding, leave at a closer node whose direction to the goal is free. 2-D only.

Orientation: a 2-D map is indexed [row, column] with rows drawn downward, as in an
image. ``direction="cw"`` makes the robot circle each obstacle clockwise as the map
is drawn (keeping it on the robot's right-hand side), ``"ccw"`` counter-clockwise.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from hdplan.grid import (
    LENGTH_TOL,
    Cell,
    Periods,
    difference,
    distance,
    segment_step,
    wrap,
)
from hdplan.planners.base import Budget, Options, PlannerSpec, Problem, Trace, option
from hdplan.planners.straight import go_straight, lookahead_free, straight_end
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor

# The orientations of boundary tracing (see the module's docstring).
DIRECTIONS = ("cw", "ccw")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Class1Options(Options):
    """Class1's options.

    Attributes:
      direction: "cw" or "ccw", the fixed orientation of boundary tracing.
      lookahead: Steps toward the goal that must be free to leave (>= 0).

    :class:`Options` checks both (direction among :data:`DIRECTIONS`).
    """

    direction: str = option(
        "cw", help="tracing direction", type=str, choices=DIRECTIONS, compare=DIRECTIONS
    )
    lookahead: int = option(1, help="free steps needed to leave", type=int)


def plan_class1(problem: Problem, sensor: Sensor, **options: Any) -> PlanResult:
    """Class1 (:func:`search_class1`) with :class:`Class1Options`."""
    return CLASS1.run(problem, sensor, **options)


def search_class1(problem: Problem, sensor: Sensor, options: Class1Options) -> Trace:
    """Class1 in a 2-D unknown map.

    A full loop is detected when the tracing state (cell, scan start) repeats
    (Jacob's stopping criterion, which stays correct where the boundary passes
    through the hit node twice). After a full loop the robot reports no path if
    no traced node came closer to the goal than the hit node; otherwise it goes
    round once more to the closest node and leaves there, free direction or not
    (as Bug1 does). Without this, a closest node whose direction is blocked by a
    neighbouring obstacle ends the search with a false "no path" (docs/design.md, 7).
    """
    lookahead = options.lookahead
    tracer = _Tracer(sensor, options.direction, problem.corner_cutting, problem.periods)

    start, goal, cc = problem.start, problem.goal, problem.corner_cutting
    per = problem.periods  # () unless an axis is circular (hdplan.grid)
    budget = Budget(problem, wrap_up=0.2)  # the motion's metrics
    motion: list[Cell] = [start]
    hits: list[Cell] = []
    leaves: list[Cell] = []
    c = distance(start, goal, per)
    cur = start
    status: Status | None = None
    steps = 0

    while status is None:
        motion += go_straight(sensor, cur, goal, cc, budget, per)
        cur = motion[-1]
        status = straight_end(cur, goal, budget, hits)
        if status is not None:
            break
        c = min(c, distance(cur, goal, per))
        state = tracer.begin(cur, segment_step(cur, goal, per))
        seen: dict[tuple[Cell, int], int] = {}  # state -> index in motion
        closest: int | None = None  # index in motion of where c last fell
        looped = False
        while True:
            if state in seen and not looped:
                if closest is None:
                    status = Status.NO_PATH  # a full loop, nothing closer than the hit
                    break
                target = motion[closest]
                if target in motion[seen[state] :]:
                    looped = True  # go round again to the closest node, leave there
                else:  # it lay before the loop: walk back to it
                    motion += motion[closest:-1][::-1]
                    cur = target
                    leaves.append(cur)
                    break
            seen.setdefault(state, len(motion) - 1)
            status = budget.exceeded(steps)
            if status is not None:
                break
            nxt = tracer.step(state)
            if nxt is None:
                status = Status.NO_PATH  # walled in on all sides
                break
            state = nxt
            cur = state[0]
            steps += 1
            motion.append(cur)
            if cur == goal:
                status = Status.SUCCESS
                break
            if looped:
                assert closest is not None
                if cur == motion[closest]:
                    leaves.append(cur)
                    break
                continue
            d = distance(cur, goal, per)
            if d < c - LENGTH_TOL:
                c = d
                closest = len(motion) - 1
                if lookahead_free(sensor, cur, goal, lookahead, cc, per):
                    leaves.append(cur)
                    break

    assert status is not None
    return Trace(
        status=status,
        path=motion,
        motion=motion,
        visited=list(dict.fromkeys(motion)),
        expansions=steps,
        hit_nodes=hits,
        leave_nodes=leaves,
    )


CLASS1 = PlannerSpec(
    name="class1",
    search=search_class1,
    summary="Class1: straight moves and boundary tracing (sensor-based, 2-D only)",
    label="Class1",
    sensor_based=True,
    options=Class1Options,
    max_dim=2,
)


# The 8 neighbours in counter-clockwise order as drawn (rows grow downward):
# east, north-east, north, north-west, west, south-west, south, south-east.
_RING8_CCW: tuple[Cell, ...] = (
    (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)
)  # fmt: skip
_RING4_CCW: tuple[Cell, ...] = ((0, 1), (-1, 0), (0, -1), (1, 0))


class _Tracer:
    """Boundary tracing by chain coding; a state is (robot cell, ring index).

    With corner cutting the free space is 8-connected: Moore-neighbour tracing
    scans the 8 neighbours in rotational order from the last blocked one and moves
    to the first Free one (which is adjacent to that blocked one). Without corner
    cutting a diagonal move needs both orthogonal cells Free, so the free space is
    4-connected and Moore tracing would skip past walls; there the tracer follows
    the wall through the 4 orthogonal neighbours (turn toward the wall, straight,
    away, back), which is the same hand rule on the 4-connected grid.
    """

    def __init__(
        self, sensor: Sensor, direction: str, corner_cutting: bool, periods: Periods = ()
    ) -> None:
        self.sensor = sensor
        self.cc = corner_cutting
        self.periods = periods
        ring = _RING8_CCW if corner_cutting else _RING4_CCW
        # Scanning counter-clockwise around the robot from the obstacle keeps the
        # obstacle on its right: the robot circles it clockwise.
        self.ring = ring if direction == "cw" else tuple(reversed(ring))
        self.index = {o: i for i, o in enumerate(self.ring)}

    def begin(self, hit: Cell, blocked: Cell) -> tuple[Cell, int]:
        """The state at a hit node whose step toward the goal, to ``blocked``, failed."""
        off = difference(hit, blocked, self.periods)
        if self.cc:
            return hit, self.index[off]
        # A blocked diagonal step: start from one of its orthogonal parts that is Obs.
        parts = [(off[0], 0), (0, off[1])] if off[0] and off[1] else [off]
        wall = next((o for o in parts if self.sensor.is_obs(self._add(hit, o))), parts[0])
        return hit, (self.index[wall] + 1) % 4

    def step(self, state: tuple[Cell, int]) -> tuple[Cell, int] | None:
        """The next state, or None when no neighbour can be entered."""
        cur, k = state
        ring, n = self.ring, len(self.ring)
        if self.cc:
            for j in range(1, n + 1):
                cand = self._add(cur, ring[(k + j) % n])
                if self.sensor.can_move(cur, cand, True):
                    prev = self._add(cur, ring[(k + j - 1) % n])
                    if self.periods:
                        return cand, self.index[difference(cand, prev, self.periods)]
                    return cand, self.index[(prev[0] - cand[0], prev[1] - cand[1])]  # hot path
            return None
        for j in (-1, 0, 1, 2):
            heading = (k + j) % n
            cand = self._add(cur, ring[heading])
            if self.sensor.can_move(cur, cand, False):
                return cand, heading
        return None

    def _add(self, c: Cell, o: Cell) -> Cell:
        """The neighbour of c at offset o (wrapped on circular axes)."""
        n = (c[0] + o[0], c[1] + o[1])
        return wrap(n, self.periods) if self.periods else n
