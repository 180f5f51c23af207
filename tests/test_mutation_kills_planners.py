"""Tests written to kill surviving mutants of the planners' Python loops (BF, HD-I,
Class1, the shared metrics of ``planners/base.py`` and ``planners/backtrack.py``).

The planners' Python loops run only with ``compiled=False`` (or where no kernel
applies: circular axes): the default path is the numba kernels, an independent
implementation of the same searches, which several tests use as the reference.
Each test cites the mutant(s) it kills (mutmut names, tests/mutation/README.md).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

import hdplan
from hdplan.errors import InvalidOption
from hdplan.planners.backtrack import STEP_BACK, backtracking
from hdplan.planners.base import Options, option
from reference import connected, first_illegal_move, length, pick_free, random_map
from torus_reference import torus_connected

TOL = 1e-9


def _grid(rows: str) -> np.ndarray:
    """An occupancy grid from text rows: '#' Obs, '.' Free."""
    return np.array([[ch == "#" for ch in row] for row in rows.split()], dtype=bool)


def _same_run(a: hdplan.PlanResult, b: hdplan.PlanResult) -> None:
    """The two runs are the same search, field for field but the clocks."""
    assert a.outcome() == b.outcome()


# -- BF ------------------------------------------------------------------------------


def test_bf_python_loop_on_a_dead_end_by_hand() -> None:
    """Kills ``bf.x_search_bf__mutmut_28`` (stops at once: no limit read as a limit),
    ``_46``, ``_47`` (``can_move`` called without one of its cells), ``_53`` (no
    parents to trace the path back), ``_88`` (S_route left to the result, which then
    measures the path), ``base.x_straight_lower_bound__mutmut_3`` (d(a, None)) and
    ``base.x_tree_route_total__mutmut_31`` (the tree built without step costs).

    Worked by hand (h = d(n, goal), ties to the earlier generated): from (2, 1) the
    search expands (2, 2) (h = 4) and (2, 3) (h = 3), the bottom of the cup, a dead
    end; then (1, 1) (h = 4 + sqrt 2, generated before (3, 1)), and over the cup's top
    (0, 2), (0, 3), (0, 4), (1, 5), which generates the goal (2, 6).
    """
    occ = _grid(
        """
        .......
        ..###..
        ....#..
        ..###..
        .......
        """
    )
    r = hdplan.plan(occ, (2, 1), (2, 6), planner="bf", compiled=False)
    assert r.status is hdplan.Status.SUCCESS
    assert r.path == ((2, 1), (1, 1), (0, 2), (0, 3), (0, 4), (1, 5), (2, 6))
    assert r.visited == ((2, 1), (2, 2), (2, 3), (1, 1), (0, 2), (0, 3), (0, 4), (1, 5))
    assert r.N == r.expansions == 8
    r2 = math.sqrt(2)
    assert r.P == pytest.approx(3 + 3 * r2, abs=TOL)
    # S_lb: straight distances between consecutive visits, the goal last:
    # 1 + 1 + (1 + sqrt 2) [(2, 3) to (1, 1)] + sqrt 2 + 1 + 1 + sqrt 2 + sqrt 2.
    assert r.S == pytest.approx(5 + 4 * r2, abs=TOL)
    assert r.S_lb == pytest.approx(5 + 4 * r2, abs=TOL)
    # S_route: the same along the tree, (2, 3) -> (2, 2) -> (2, 1) -> (1, 1) being 3.
    assert r.S_route == pytest.approx(7 + 3 * r2, abs=TOL)
    _same_run(r, hdplan.plan(occ, (2, 1), (2, 6), planner="bf"))


@pytest.mark.parametrize("corner_cutting", [True, False])
def test_bf_python_loop_equals_its_kernel_on_random_maps(corner_cutting: bool) -> None:
    """Kills ``bf.x_search_bf__mutmut_28``, ``_46``, ``_47``, ``_53``, ``_88`` and
    ``base.x_straight_lower_bound__mutmut_3``, ``base.x_tree_route_total__mutmut_31``:
    the Python loop against the compiled kernel (the same search, bit for bit),
    status against connectivity."""
    rng = np.random.default_rng(21)
    for _ in range(12):
        occ = random_map(rng, (14, 14), 0.3)
        s, g = pick_free(rng, occ)
        py = hdplan.plan(occ, s, g, planner="bf", corner_cutting=corner_cutting, compiled=False)
        _same_run(py, hdplan.plan(occ, s, g, planner="bf", corner_cutting=corner_cutting))
        assert py.success == connected(occ, s, g, corner_cutting)


def test_bf_with_a_time_limit_plans_as_without() -> None:
    """Kills ``bf.x_search_bf__mutmut_5`` (``wrap_up=None``: the deadline cannot be
    computed). A generous limit changes nothing on a small map."""
    occ = _grid(
        """
        ......
        .####.
        ......
        """
    )
    r = hdplan.plan(occ, (0, 0), (2, 5), planner="bf", compiled=False, time_limit=60.0)
    assert r.status is hdplan.Status.SUCCESS
    _same_run(r, hdplan.plan(occ, (0, 0), (2, 5), planner="bf", compiled=False))


def test_bf_goes_the_short_way_round_a_circular_axis() -> None:
    """Kills ``bf.x_search_bf__mutmut_2`` (the periods dropped) and ``_36`` (the
    neighbours not wrapped).

    A ring corridor of 8 cells (column 1, axis 0 circular): from row 1 to row 6 the
    short way is across the seam, 1 -> 0 -> 7 -> 6 (3 steps, not 5). By hand: the
    start generates (0, 1) (h = 2) and (2, 1) (h = 4); (0, 1) generates (7, 1)
    (h = 1), which generates the goal. (No kernel applies to circular axes: this is
    the Python loop.)
    """
    occ = np.ones((8, 3), dtype=bool)
    occ[:, 1] = False
    # The expansion limit only stops a mutant that walks off along the unwrapped line.
    r = hdplan.plan(occ, (1, 1), (6, 1), planner="bf", periodic=(True, False), max_expansions=50)
    assert r.status is hdplan.Status.SUCCESS
    assert r.path == ((1, 1), (0, 1), (7, 1), (6, 1))
    assert r.visited == ((1, 1), (0, 1), (7, 1))
    assert r.N == 3
    assert [r.P, r.S, r.S_route] == pytest.approx([3.0, 3.0, 3.0], abs=TOL)
    assert torus_connected(occ, (True, False), (1, 1), (6, 1), True)


# -- Options ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, kw_only=True)
class _ThreeWay(Options):
    """An options class with a field of three choices (a planner may register one)."""

    mode: str = option("a", help="one of three", type=str, choices=("a", "b", "c"))


def test_a_bad_choice_among_three_lists_them_comma_separated() -> None:
    """Kills ``base.xǁOptionsǁ__post_init____mutmut_37`` (the separator of all but the
    last choice mangled; with two choices there is no separator to see)."""
    assert _ThreeWay(mode="b").mode == "b"
    with pytest.raises(InvalidOption) as err:
        _ThreeWay(mode="d")
    assert str(err.value) == "mode must be 'a', 'b' or 'c', got 'd'"


# -- backtracking ----------------------------------------------------------------------


def test_backtracking_gain_of_a_last_walk_is_taken_round_the_circle() -> None:
    """Kills ``backtrack.x_backtracking__mutmut_64`` (the gain of a walk back still going
    when the motion ends measured without the circular axis).

    On an 8-cell circular axis, goal (6, 0): the robot steps (0, 0) -> (7, 0) (new
    ground) -> (0, 0) (back). The walk began at (7, 0) (h = 1) and ends on (0, 0)
    (h = 2 the short way round, not 6): gain 1 - 2 = -1.
    """
    b = backtracking([(0, 0), (7, 0), (0, 0)], (6, 0), periods=(8, 0))
    assert b.S == pytest.approx(2.0) and b.S_new == pytest.approx(1.0)
    assert b.walks.tolist() == pytest.approx([1.0])
    assert b.gains.tolist() == pytest.approx([-1.0])


def test_a_walk_back_of_exactly_step_back_is_a_step_back_in_the_row() -> None:
    """Kills ``backtrack.xǁBacktrackingǁrow__mutmut_2`` (``>=`` STEP_BACK in the row's
    medians while ``switches`` counts ``>``).

    Three steps out along a row, three back (a walk of exactly 3.0 = STEP_BACK), then
    new ground: one step back, no front switch, so no switch medians.
    """
    motion = [(0, 0), (0, 1), (0, 2), (0, 3), (0, 2), (0, 1), (0, 0), (1, 0)]
    b = backtracking(motion, (5, 0))
    assert b.walks.tolist() == pytest.approx([STEP_BACK])
    row = b.row()
    assert row["steps_back"] == 1 and row["switches"] == 0
    assert row["switch_walk_median"] is None and row["switch_gain_median"] is None
    assert row["S_back"] == pytest.approx(3.0) and row["S_switch"] == 0.0


# -- Class1 ----------------------------------------------------------------------------


def test_class1_walled_in_start_is_no_path_at_once() -> None:
    """Kills ``class1.x_search_class1__mutmut_121`` (walled in on all sides read as
    "go on": it straight-moves and hits again until the time limit).

    The start's 8 neighbours are all Obs: one hit, no step, no path.
    """
    occ = np.zeros((7, 7), dtype=bool)
    occ[2:5, 2:5] = True
    occ[3, 3] = False
    r = hdplan.plan(occ, (3, 3), (0, 0), planner="class1", compiled=False, time_limit=1.0)
    assert r.status is hdplan.Status.NO_PATH
    assert r.hit_nodes == ((3, 3),) and r.motion == ((3, 3),) and r.expansions == 0


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_class1_traces_a_wall_across_the_seam(direction: str) -> None:
    """Kills ``class1.xǁ_Tracerǁstep__mutmut_35`` (the scan index after a step taken as
    the plain difference of the cells, not the short way round).

    Axis 0 has 6 cells and is circular; column 3 is a wall in rows 1-5, so the only
    way past it is row 0. Tracing the wall down from the hit (2, 2) crosses the seam
    5 -> 0 (one of the two directions does), then passes the gap in row 0.
    """
    occ = np.zeros((6, 7), dtype=bool)
    occ[1:, 3] = True
    per = (True, False)
    r = hdplan.plan(occ, (2, 1), (2, 5), planner="class1", periodic=per, direction=direction)
    assert r.status is hdplan.Status.SUCCESS
    assert r.hit_nodes[0] == (2, 2)
    # Every step is a legal move on the torus (rows differ by at most 1 mod 6).
    for a, b in itertools.pairwise(r.motion):
        assert not occ[b]
        assert min(abs(a[0] - b[0]), 6 - abs(a[0] - b[0])) <= 1 and abs(a[1] - b[1]) <= 1
    assert (0, 3) in r.motion  # the gap
    assert torus_connected(occ, per, (2, 1), (2, 5), True)


# -- HD-I ------------------------------------------------------------------------------


@pytest.mark.parametrize("corner_cutting", [True, False])
def test_hdi_python_loop_equals_its_kernel_with_a_long_lookahead(corner_cutting: bool) -> None:
    """Kills ``hdi.x__search__mutmut_158`` (returns nothing after leaving from the
    closest node when OPEN empties), ``_283`` (that closest node forgotten: a false
    "no path") and ``_175`` (OPEN's count reset to 1 at each expansion).

    A long look-ahead blocks most leaves, so OPEN often empties after c fell (the
    robot then leaves from the closest node). The Python loop against the compiled
    kernel (the same search, bit for bit), status against connectivity. The time
    limit only stops a mutant that never ends; these runs take milliseconds.
    """
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(8, 14))
        occ = random_map(rng, (n, n), float(rng.uniform(0.15, 0.4)))
        s, g = pick_free(rng, occ)
        la = int(rng.integers(3, 8))
        kw = {"planner": "hdi", "corner_cutting": corner_cutting, "lookahead": la}
        py = hdplan.plan(occ, s, g, compiled=False, time_limit=20.0, **kw)
        _same_run(py, hdplan.plan(occ, s, g, **kw))
        assert py.success == connected(occ, s, g, corner_cutting)
        assert first_illegal_move(occ, py.motion, corner_cutting) is None


def test_hdi_kernel_grows_open_past_its_first_capacity() -> None:
    """Kills ``hdi.x__search_flat__mutmut_156`` (OPEN's ids grown to a fractional
    size). A 3-D random map whose goal is walled in: the boundary search floods the
    start's component, with more than 1024 - 26 nodes in OPEN at once. No path, as
    connectivity says."""
    rng = np.random.default_rng(0)
    occ = random_map(rng, (16, 16, 16), 0.25)
    s, g = (0, 0, 0), (15, 15, 15)
    occ[13:, 13:, 13:] = True
    occ[14:, 14:, 14:] = False
    occ[s] = False
    assert not connected(occ, s, g, True)
    r = hdplan.plan(occ, s, g, planner="hdi")
    assert r.status is hdplan.Status.NO_PATH
    assert r.N > 1024
    assert first_illegal_move(occ, r.motion, True) is None


# The Obs cells of a 5 x 5 x 5 map (found by a seeded random search) where, without
# corner cutting, HD-I's second boundary search meets the goal as a candidate.
_GOAL_CANDIDATE_OBS = (
    "010 011 014 021 022 024 031 034 042 113 120 123 131 134 141 200 202 212 214 220 "
    "222 223 231 234 244 302 304 313 333 340 341 344 400 403 404 410 413 424 431 444"
)


def test_hdi_meets_the_goal_as_a_candidate_in_3d() -> None:
    """Kills ``hdi.x__search__mutmut_233`` (returns nothing when a candidate of the
    expanded node is the goal, step 6a).

    Two hits, one leave: the run ends inside the second boundary search, at the goal
    (a diagonal neighbour of the last expanded node, (2, 4, 0)), not by a straight
    move. The Python loop against the compiled kernel, the path legal on the true map.
    """
    occ = np.zeros((5, 5, 5), dtype=bool)
    for cell in _GOAL_CANDIDATE_OBS.split():
        occ[tuple(int(ch) for ch in cell)] = True
    s, g = (4, 3, 3), (1, 3, 0)
    kw = {"planner": "hdi", "corner_cutting": False, "lookahead": 1}
    r = hdplan.plan(occ, s, g, compiled=False, **kw)
    assert r.status is hdplan.Status.SUCCESS
    assert r.hits == 2 and r.leave_nodes == ((4, 2, 2),)
    assert r.path[-2:] == ((2, 4, 0), (1, 3, 0))
    assert first_illegal_move(occ, r.motion, False) is None
    assert first_illegal_move(occ, r.path, False) is None
    assert r.P == pytest.approx(length(r.path), abs=TOL)
    _same_run(r, hdplan.plan(occ, s, g, **kw))
