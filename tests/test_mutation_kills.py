"""Tests written to kill surviving mutants of the mutation run (tests/mutation/REPORT.md).

Each test pins a behaviour that a surviving mutant changed and that no other fast test
checked; each cites the mutant(s) it kills.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdplan.mujoco.native import ARRAY, ENABLED, QADR, CompiledChecker
from hdplan.world import ArrayWorld


def test_array_world_occupancy_is_a_read_only_view() -> None:
    """Kills ``world.ArrayWorld.occupancy__mutmut_3`` (the view left writeable)."""
    occ = np.zeros((4, 5), dtype=bool)
    occ[1, 2] = True
    view = ArrayWorld(occ).occupancy()
    assert np.array_equal(view, occ) and not view.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        view[0, 0] = True
    assert not occ[0, 0]


def test_array_world_builds_its_compiled_checker_once_from_its_cells() -> None:
    """Kills ``world.ArrayWorld.compiled_checker__mutmut_1`` and ``_2`` (no checker,
    or a fresh one each call): one checker, kept, that looks up exactly these cells
    in C order (a Fortran-ordered map is copied once)."""
    rng = np.random.default_rng(5)
    occ = np.asfortranarray(rng.random((3, 4, 5)) < 0.3)
    world = ArrayWorld(occ)
    checker = world.compiled_checker()
    assert isinstance(checker, CompiledChecker) and world.compiled_checker() is checker
    assert checker.ints[ENABLED] == ARRAY
    assert list(checker.ints[QADR:]) == [20, 5, 1]  # C-order strides of (3, 4, 5)
    assert np.array_equal(checker.occ.reshape(occ.shape), occ.astype(np.uint8))


def test_metric_lengths_are_shortest_paths_on_the_empty_grid() -> None:
    """Kills ``grid.x_metric_lengths__mutmut_7``, ``_20``, ``_34`` and ``_40`` (the
    offsets dropped, the shift along the wrong axis, the weights sqrt(k) started at 0 or
    one too many): for whole offsets, the lengths are those of Dijkstra's shortest paths
    from the origin on an empty 5 x 5 x 5 grid with 26 neighbours (a move changing k
    coordinates by one costs sqrt(k)); for real offsets, the hand-worked rule, whatever
    the signs and the order of the axes."""
    import math

    from hdplan.grid import metric_lengths
    from reference import shortest_lengths

    n = 5
    best = shortest_lengths(np.zeros((n, n, n), dtype=bool), (0, 0, 0), corner_cutting=True)
    cells = np.argwhere(np.ones((n, n, n), dtype=bool))
    got = metric_lengths(cells)
    assert got.dtype == np.float64 and got.shape == (n**3,)
    assert np.allclose(got, best[tuple(cells.T)], rtol=0, atol=1e-9)
    # real offsets: (2.5, -0.5, 0) in any order and sign: 2 * 1 + 0.5 * sqrt(2)
    want = 2.0 + 0.5 * math.sqrt(2.0)
    rows = [(2.5, -0.5, 0.0), (0.0, 0.5, -2.5), (-0.5, 0.0, 2.5)]
    assert np.allclose(metric_lengths(rows), want, rtol=0, atol=1e-12)
    assert metric_lengths([[1.5]]).tolist() == [1.5]  # one axis: |d|


def test_astar_goes_the_short_way_round_a_circular_axis() -> None:
    """Kills ``astar.x_search_astar__mutmut_91`` (h without the circular axes): a ring
    corridor of 8 cells (column 1, axis 0 circular), from row 1 to row 6. The shortest
    way is across the seam, 1 -> 0 -> 7 -> 6 (3 steps, not 5 the other way); with h
    taken on the unwrapped line, (2, 1) looks nearer and A* goes the long way. (No
    kernel applies to circular axes: this is the Python loop.)"""
    import hdplan

    occ = np.ones((8, 3), dtype=bool)
    occ[:, 1] = False
    r = hdplan.plan(occ, (1, 1), (6, 1), planner="astar", periodic=(True, False))
    assert r.status is hdplan.Status.SUCCESS
    assert r.path == ((1, 1), (0, 1), (7, 1), (6, 1))
    assert r.P == pytest.approx(3.0, abs=1e-12)


def test_the_planners_module_functions_plan_as_the_registry_does() -> None:
    """Kills ``bf.x_plan_bf__mutmut_4`` and ``class1.x_plan_class1__mutmut_1`` (the
    sensor or the problem not passed on): ``plan_bf`` and ``plan_class1`` give what
    :func:`hdplan.plan` gives for the same problem, field for field but the clocks and
    the checks (``hdplan.plan`` may check the start and goal cells first: at most 2 more)."""
    import hdplan
    from hdplan.planners.base import Problem
    from hdplan.planners.bf import plan_bf
    from hdplan.planners.class1 import plan_class1
    from hdplan.sensing import Sensor

    occ = np.zeros((12, 12), dtype=bool)
    occ[2:10, 6] = True  # a wall between start and goal
    start, goal = (6, 1), (6, 10)

    def fields(r: hdplan.PlanResult) -> dict[str, object]:
        d = r.outcome()
        del d["checks"]
        return d

    for fn, name in ((plan_bf, "bf"), (plan_class1, "class1")):
        got = fn(Problem(shape=occ.shape, start=start, goal=goal), Sensor(ArrayWorld(occ)))
        want = hdplan.plan(occ, start, goal, planner=name)
        assert got.success and fields(got) == fields(want), name
        assert got.checks <= want.checks <= got.checks + 2, name
