"""A planner added from outside the package: this file and one registry call.

The toy planner below walks the digital segment toward the goal and stops at the
first blocked cell. Registered with :func:`hdplan.planners.register`, it is planned
with through ``hdplan.plan``, the comparison tables, the sweep's option grid and
the CLI, none of which names it; its options class alone gives its option, the
option's default, its check and its CLI flag.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import hdplan
from hdplan import cli
from hdplan.errors import InvalidOption
from hdplan.grid import segment_step
from hdplan.planners import (
    PLANNERS,
    Options,
    PlannerSpec,
    Problem,
    Trace,
    option,
    register,
    unregister,
)
from hdplan.planners.base import int_option
from hdplan.result import Status
from hdplan.sensing import Sensor
from hdplan.sweeps import compare as tables
from hdplan.sweeps import option_grid
from hdplan.world import ArrayWorld


@dataclasses.dataclass(frozen=True, kw_only=True)
class ToyOptions(Options):
    max_steps: int = option(1000, help="steps before it gives up", type=int)

    def __post_init__(self) -> None:
        self._set("max_steps", int_option("max_steps", self.max_steps, minimum=1))


def search_toy(problem: Problem, sensor: Sensor, options: ToyOptions) -> Trace:
    """Straight toward the goal; no path at the first blocked step."""
    motion = [problem.start]
    status = Status.EXPANSION_LIMIT
    for _ in range(options.max_steps + 1):
        here = motion[-1]
        if here == problem.goal:
            status = Status.SUCCESS
            break
        step = segment_step(here, problem.goal)
        if not sensor.can_move(here, step, problem.corner_cutting):
            status = Status.NO_PATH
            break
        motion.append(step)
    # S_lb: a made-up length, to tell the two lengths apart below.
    return Trace(
        status=status,
        path=motion,
        motion=motion,
        visited=list(dict.fromkeys(motion)),
        expansions=len(motion) - 1,
        S_lb=1.5,
    )


TOY = PlannerSpec(
    name="toy",
    search=search_toy,
    summary="straight to the goal or nothing (a test's planner)",
    label="Toy",
    sensor_based=True,
    options=ToyOptions,
)

# From (0, 0) to (3, 7) the digital segment makes 7 moves; the row changes by 3 in
# all, at most 1 a move: 3 diagonal moves and 4 straight ones.
START, GOAL = (0, 0), (3, 7)
SEGMENT_LENGTH = 3 * math.sqrt(2) + 4


@pytest.fixture
def toy() -> Iterator[PlannerSpec]:
    register(TOY)
    try:
        yield TOY
    finally:
        unregister(TOY.name)
    assert TOY.name not in PLANNERS


def test_a_registered_planner_plans_through_hdplan_plan(toy: PlannerSpec) -> None:
    r = hdplan.plan(np.zeros((10, 10), dtype=bool), START, GOAL, planner="toy")
    assert r.status is Status.SUCCESS and r.planner == "toy"
    assert r.options == {"max_steps": 1000}  # the default, from the options class
    assert len(r.motion) == 8 and r.motion[0] == START and r.motion[-1] == GOAL
    assert r.N == 8 and r.expansions == 7
    # Sensor-based: S is S_route, the motion's length (the trace left it out).
    assert r.S == r.S_route == pytest.approx(SEGMENT_LENGTH, abs=1e-12)
    assert r.S_lb == 1.5 and r.P == r.S
    # The same search registered as model-based: S is its S_lb.
    model = dataclasses.replace(toy, name="toy_model", sensor_based=False)
    register(model)
    try:
        m = hdplan.plan(np.zeros((10, 10), dtype=bool), START, GOAL, planner="toy_model")
    finally:
        unregister(model.name)
    assert m.S == m.S_lb == 1.5 and m.S_route == r.S_route

    wall = np.zeros((10, 10), dtype=bool)
    wall[:, 4] = True
    blocked = hdplan.plan(wall, START, GOAL, planner="toy")
    assert blocked.status is Status.NO_PATH and blocked.path == ()
    assert blocked.motion[-1][1] == 3  # stopped before the wall
    short = hdplan.plan(np.zeros((10, 10), dtype=bool), START, GOAL, planner="toy", max_steps=3)
    assert short.status is Status.EXPANSION_LIMIT and len(short.motion) == 5


def test_a_registered_planners_options_are_checked_by_its_class(toy: PlannerSpec) -> None:
    occ = np.zeros((10, 10), dtype=bool)
    with pytest.raises(InvalidOption, match=r"^max_steps must be an integer >= 1, got 0$"):
        hdplan.plan(occ, START, GOAL, planner="toy", max_steps=0)
    with pytest.raises(InvalidOption, match=r"take option\(s\) alpha; its options are: max_steps"):
        hdplan.plan(occ, START, GOAL, planner="toy", alpha=0.5)
    with pytest.raises(InvalidOption, match="registered already"):
        register(toy)
    with pytest.raises(InvalidOption, match="stays registered"):
        unregister("hdi")


def test_a_registered_planner_joins_the_tables_and_the_sweep_grid(toy: PlannerSpec) -> None:
    assert [e.label for e in tables.default_entries(2)][-1] == "Toy"
    entries = tables.entries_from_names(["astar", "toy"], 2)
    rows = tables.compare(
        ArrayWorld(np.zeros((10, 10), dtype=bool)), START, GOAL, entries, options={"max_steps": 50}
    )
    (_, astar), (toy_entry, toy_result) = rows
    assert toy_entry.label == "Toy" and toy_result.options == {"max_steps": 50}
    assert astar.options == {}  # an option goes only to the planners that take it
    assert toy_result.P == pytest.approx(astar.P, abs=1e-9)  # a straight segment is shortest
    assert option_grid(["toy", "bf"], {"max_steps": [5, 9]}) == [
        ("toy", {"max_steps": 5}),
        ("toy", {"max_steps": 9}),
        ("bf", {}),
    ]


def test_a_registered_planners_option_is_a_cli_flag(
    toy: PlannerSpec, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = tmp_path / "open.map"
    m.write_text("type octile\nheight 10\nwidth 10\nmap\n" + "..........\n" * 10)
    where = [str(m), "--start", "0,0", "--goal", "3,7"]
    assert cli.main(["compare", *where, "--planners", "toy", "--max-steps", "50"]) == 0
    out = capsys.readouterr().out
    assert "Toy" in out and "success" in out
    assert cli.main(["compare", *where, "--planners", "toy", "--max-steps", "0"]) == 2
    assert "--max-steps must be an integer >= 1, got 0" in capsys.readouterr().err
    assert cli.main(["compare", *where, "--planners", "bf", "--max-steps", "5"]) == 2
    assert "--max-steps is an option of toy, not of bf" in capsys.readouterr().err


def test_a_spec_refuses_options_not_made_with_option() -> None:
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Plain(Options):
        k: int = 1

    with pytest.raises(TypeError, match=r"make its option field\(s\) k with"):
        dataclasses.replace(TOY, options=Plain)
