"""Circular axes (continuous joints): neighbours across the seam, the metric on the
circle, the short way round, and every planner planning across it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hdplan
from hdplan.errors import InvalidProblem
from hdplan.grid import difference, distance, distances, make_periods, neighbours, segment_step
from torus_reference import torus_connected, torus_length

TOL = 1e-6


def test_neighbours_cross_the_seam_and_stay_in_the_grid():
    per = make_periods((8, 5), (True, False))
    nbrs = neighbours((0, 0), per)
    assert (7, 1) in nbrs and (7, 0) in nbrs and (1, 0) in nbrs
    assert all(0 <= c[0] < 8 for c in nbrs)
    assert (0, -1) in nbrs  # the line axis still reaches outside (Obs)


def test_distance_is_the_short_way_round():
    per = make_periods((10, 10), (True, False))
    assert distance((9, 0), (1, 0), per) == pytest.approx(2.0)
    assert distance((9, 0), (1, 2), per) == pytest.approx(2 * np.sqrt(2))
    assert distance((0, 9), (0, 1), per) == pytest.approx(8.0)  # axis 1 is a line
    cells = np.array([[9, 0], [5, 5], [1, 9]])
    assert distances(cells, (1, 0), per) == pytest.approx(
        [distance(tuple(c), (1, 0), per) for c in cells]
    )


def test_segment_step_goes_the_short_way_and_lowers_the_distance_by_its_cost():
    per = make_periods((16, 16, 16), (True, True, False))
    rng = np.random.default_rng(5)
    for _ in range(300):
        p = tuple(int(x) for x in rng.integers(0, 16, 3))
        g = tuple(int(x) for x in rng.integers(0, 16, 3))
        if p == g:
            continue
        s = segment_step(p, g, per)
        assert all(0 <= x < 16 for x in s)
        cost = np.sqrt(sum(1 for a, b in zip(p, s, strict=True) if a != b))
        assert distance(p, g, per) - distance(s, g, per) == pytest.approx(cost)
    assert segment_step((15, 0, 0), (1, 0, 0), per) == (0, 0, 0)
    assert difference((15, 0, 0), (1, 0, 0), per) == (2, 0, 0)


def test_circular_axis_needs_three_cells():
    with pytest.raises(InvalidProblem, match="at least 3 cells"):
        make_periods((2, 5), (True, False))


def _torus_problem(rng, shape, density):
    occ = rng.random(shape) < density
    free = np.argwhere(~occ)
    i, j = rng.choice(len(free), 2, replace=False)
    return occ, tuple(int(x) for x in free[i]), tuple(int(x) for x in free[j])


@pytest.mark.parametrize("corner_cutting", [True, False])
@pytest.mark.parametrize("shape", [(24, 24), (9, 9, 9)])
def test_astar_length_equals_dijkstra_on_the_torus(shape, corner_cutting):
    """A* on a torus map returns the true shortest length (reference Dijkstra)."""
    rng = np.random.default_rng(11)
    periodic = (True,) * len(shape)
    for _ in range(8):
        occ, s, g = _torus_problem(rng, shape, 0.3)
        ref = torus_length(occ, periodic, s, g, corner_cutting)
        r = hdplan.plan(occ, s, g, planner="astar", corner_cutting=corner_cutting,
                        periodic=periodic)  # fmt: skip
        if np.isinf(ref):
            assert r.status is hdplan.Status.NO_PATH
        else:
            assert r.success and r.P == pytest.approx(ref, abs=TOL)


@pytest.mark.parametrize(
    ("planner", "shape", "periodic"),
    [
        ("hdi", (20, 20), (True, True)),
        ("hdi", (20, 20), (True, False)),
        ("class1", (20, 20), (True, True)),
        ("class1", (20, 20), (False, True)),
        ("hdi", (8, 8, 8), (True, False, True)),
        ("bf", (20, 20), (True, True)),
        ("dstar_lite", (20, 20), (True, True)),
        ("dstar_lite", (8, 8, 8), (True, False, True)),
    ],
)
def test_planners_succeed_exactly_when_connected_on_the_torus(planner, shape, periodic):
    """Success iff start and goal share a component of the explicit periodic graph."""
    rng = np.random.default_rng(23)
    outcomes = set()
    # Below and above percolation, so that both outcomes occur.
    densities = (0.35, 0.62) if len(shape) == 2 else (0.6, 0.9)
    for k in range(30):
        occ, s, g = _torus_problem(rng, shape, densities[k % 2])
        ok = torus_connected(occ, periodic, s, g, True)
        r = hdplan.plan(occ, s, g, planner=planner, periodic=periodic)
        assert r.success == ok, (s, g)
        outcomes.add(ok)
        if r.success:  # every move is a move between neighbours on the torus
            for a, b in zip(r.motion, r.motion[1:], strict=False):
                d = difference(a, b, make_periods(shape, periodic))
                assert max(abs(x) for x in d) == 1 and not occ[b]
    assert outcomes == {True, False}


@pytest.mark.parametrize("planner", ["bf", "astar", "class1", "hdi", "dstar_lite"])
def test_a_way_only_across_the_seam_is_found_there(planner):
    """A wall splits the map except through the seam: only a circular axis connects."""
    occ = np.zeros((12, 30), dtype=bool)
    occ[:, 15] = True  # a full wall; the way round is across columns 29 -> 0
    s, g = (6, 10), (6, 20)
    line = hdplan.plan(occ, s, g, planner=planner)
    assert line.status is hdplan.Status.NO_PATH
    r = hdplan.plan(occ, s, g, planner=planner, periodic=(False, True))
    assert r.success
    cols = [c[1] for c in r.path]
    assert any({a, b} == {0, 29} for a, b in itertools.pairwise(cols))
    if planner == "astar":
        assert r.P == pytest.approx(20.0)  # 10 -> 0, across, 29 -> 20


def test_sensor_wraps_cells_past_the_seam():
    """A cell one step past the seam is the cell on the other side (one check, cached)."""
    occ = np.zeros((6, 6), dtype=bool)
    occ[5, 2] = True
    sensor = hdplan.Sensor(hdplan.ArrayWorld(occ), periodic=(True, False))
    assert sensor.is_obs((-1, 2)) and sensor.known((5, 2)) is True
    assert sensor.checks == 1
    assert sensor.is_obs((0, -1))  # axis 1 is a line: outside is Obs, no check
    assert sensor.checks == 1
