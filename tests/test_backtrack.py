"""Where a sensor-based robot's S goes (hdplan.planners.backtrack): new ground and walks back,
checked by hand on a small motion and against counts a real HD-I motion must obey."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

import hdplan
from conftest import MODELS
from hdplan import maps
from hdplan.grid import distance
from hdplan.planners.backtrack import STEP_BACK, backtracking
from hdplan.sweeps import ProblemSource, SweepProblem, build_tasks, option_grid, run_task
from hdplan.sweeps.summary import summarize

PAPER_MAP = MODELS / "maps" / "paper512.png"


def test_a_hand_made_motion_splits_into_new_ground_and_one_walk_back() -> None:
    # out along row 0, back two cells over known ground, then down onto a new cell
    motion = [(0, 0), (0, 1), (0, 2), (0, 1), (0, 0), (1, 0), (2, 1)]
    goal = (5, 0)
    b = backtracking(motion, goal)
    assert b.S_new == pytest.approx(2 + 1 + math.sqrt(2))
    assert b.S_back == pytest.approx(2.0)
    assert b.S == pytest.approx(b.S_new + b.S_back)
    assert b.walks.tolist() == pytest.approx([2.0])
    # the walk began at (0, 2), h = 3 + 2 sqrt 2, and ended stepping onto (1, 0), h = 4
    assert b.gains.tolist() == pytest.approx([3 + 2 * math.sqrt(2) - 4])
    row = b.row()
    assert (row["steps_back"], row["switches"]) == (1, 0)  # 2 cells <= STEP_BACK
    assert row["switch_walk_median"] is None


def test_a_motion_that_never_turns_back_has_no_walk() -> None:
    b = backtracking([(0, 0), (1, 1), (2, 2)], (9, 9))
    assert (b.S_back, b.back_share, len(b.walks)) == (0.0, 0.0, 0)
    assert b.S == pytest.approx(2 * math.sqrt(2))


@pytest.mark.parametrize("alpha", [0.03, 0.5])
def test_hdi_on_the_paper_map_walks_back_only_over_cells_it_stood_on(alpha: float) -> None:
    occ = maps.load(PAPER_MAP)
    r = hdplan.plan(occ, (472, 40), (40, 472), planner="hdi", alpha=alpha)
    b = backtracking(r.motion, r.goal)
    # S is the motion's length, cut into two parts
    assert b.S == pytest.approx(r.S_route, rel=1e-12)
    # each distinct cell but the start is entered by exactly one step onto new ground
    new_steps = [
        distance(a, c)
        for i, (a, c) in enumerate(itertools.pairwise(r.motion))
        if c not in r.motion[: i + 1]
    ]
    assert len(new_steps) == len(set(r.motion)) - 1
    assert b.S_new == pytest.approx(sum(new_steps), rel=1e-12)
    assert float(b.walks.sum()) == pytest.approx(b.S_back, rel=1e-12)
    assert np.all(b.walks > 0)


def test_at_the_papers_alpha_front_switches_carry_most_of_hdis_s_on_the_paper_map() -> None:
    """The worked example of docs/results.md: at alpha = 0.03 on paper512, walks back longer
    than STEP_BACK make up most of S; at alpha = 0.5 they make up far less."""
    occ = maps.load(PAPER_MAP)
    share = {}
    for alpha in (0.03, 0.5):
        r = hdplan.plan(occ, (472, 40), (40, 472), planner="hdi", alpha=alpha)
        b = backtracking(r.motion, r.goal)
        share[alpha] = float(b.walks[b.walks > STEP_BACK].sum()) / b.S
    assert share[0.03] > 0.5
    assert share[0.5] < share[0.03] / 2


def test_sweep_rows_of_sensor_based_planners_carry_the_walks_back(tmp_path: Path) -> None:
    corners = SweepProblem("corners", (472, 40), (40, 472), {"rule": "corners"})
    tasks = build_tasks(
        [PAPER_MAP], ProblemSource(problems=(corners,)), option_grid(["bf", "hdi"], {})
    )
    rows = {t.planner: run_task(t) for t in tasks}
    assert "S_back" not in rows["bf"]
    hdi = rows["hdi"]
    assert hdi["S_back"] + 0.0 <= hdi["S"]
    assert hdi["switches"] >= 1 and hdi["S_switch"] <= hdi["S_back"]
    text = summarize(list(rows.values())).markdown()
    assert "S_switch/S" in text and "| paper | HD-I |" in text
