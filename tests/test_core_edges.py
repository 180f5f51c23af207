"""Small behaviours of the planning core that the reference comparisons do not reach:
limits checked exactly at their boundary, option parsing, HD-I's default alpha and its
Fig. 7 adjacency table. (Several were found by mutation testing: tests/mutation/.)
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hdplan
import reference as ref
import reference_hdi as rh
from hdplan.errors import InvalidOption, InvalidProblem
from hdplan.planners import hdi
from hdplan.planners.base import Budget, Problem, check_no_options, int_option
from hdplan.result import Status
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld


def problem(**limits: float | int | None) -> Problem:
    return Problem(shape=(4, 4), start=(0, 0), goal=(3, 3), **limits)  # type: ignore[arg-type]


def test_budget_stops_at_exactly_max_expansions() -> None:
    b = Budget(problem(max_expansions=5))
    assert [b.exceeded(k) for k in range(7)] == [None] * 5 + [Status.EXPANSION_LIMIT] * 2
    assert Budget(problem(max_expansions=0)).exceeded(0) is Status.EXPANSION_LIMIT
    assert all(Budget(problem()).exceeded(k) is None for k in (0, 1, 63, 64, 10**6))


def test_budget_reads_the_clock_every_64_expansions_only() -> None:
    spent = Budget(problem(time_limit=-1.0))  # the deadline has passed
    assert spent.exceeded(0) is Status.TIME_LIMIT
    assert spent.exceeded(64) is Status.TIME_LIMIT and spent.exceeded(128) is Status.TIME_LIMIT
    assert spent.exceeded(1) is None and spent.exceeded(63) is None and spent.exceeded(65) is None
    fresh = Budget(problem(time_limit=3600.0))
    assert fresh.exceeded(0) is None and fresh.exceeded(64) is None
    both = Budget(problem(time_limit=-1.0, max_expansions=64))
    assert both.exceeded(64) is Status.EXPANSION_LIMIT  # the count is checked first


def test_int_option_accepts_integers_from_the_minimum_and_names_bad_values() -> None:
    assert int_option("lookahead", 0) == 0
    assert int_option("lookahead", np.int64(3)) == 3
    assert int_option("k", 2, minimum=2) == 2
    for bad in (-1, 1.5, "2", True, None):
        with pytest.raises(InvalidOption, match=r"^lookahead must be an integer >= 0, got "):
            int_option("lookahead", bad)
    with pytest.raises(InvalidOption, match=r"k must be an integer >= 2, got 1"):
        int_option("k", 1, minimum=2)


def test_unknown_options_are_listed_with_the_valid_ones() -> None:
    check_no_options("hdi", {"alpha": 0.1}, ("alpha", "lookahead"))
    with pytest.raises(InvalidOption) as e:
        check_no_options("hdi", {"beta": 1, "gamma": 2}, ("lookahead", "alpha"))
    assert str(e.value) == (
        "planner 'hdi' does not take option(s) beta, gamma; its options are: alpha, lookahead"
    )
    with pytest.raises(InvalidOption, match=r"its options are: \(none\)$"):
        check_no_options("bf", {"alpha": 1}, ())


def test_default_alpha_is_the_papers() -> None:
    assert hdi.default_alpha(2) == 0.03
    assert hdi.default_alpha(3) == 0.5 and hdi.default_alpha(6) == 0.5
    # plan() without alpha uses it, by the map's dimension.
    r2 = hdplan.plan(np.zeros((4, 4), dtype=bool), (0, 0), (3, 3), planner="hdi")
    r3 = hdplan.plan(np.zeros((4, 4, 4), dtype=bool), (0, 0, 0), (3, 3, 3), planner="hdi")
    assert r2.options["alpha"] == 0.03 and r3.options["alpha"] == 0.5
    assert r2.options["lookahead"] == r3.options["lookahead"] == 1  # the default look-ahead


@pytest.mark.parametrize("m", [2, 3, 4])
def test_touch_table_marks_pairs_of_offsets_that_are_neighbours(m: int) -> None:
    offs = [o for o in itertools.product((-1, 0, 1), repeat=m) if any(o)]
    want = np.array(
        [[a != b and all(abs(x - y) <= 1 for x, y in zip(a, b, strict=True)) for b in offs]
         for a in offs]
    )  # fmt: skip
    np.testing.assert_array_equal(hdi._touch_table(m), want)


def test_array_world_repr_names_its_shape_and_obstacle_count() -> None:
    occ = np.zeros((4, 5), dtype=bool)
    occ[1, 2] = occ[2, 1] = True
    assert repr(ArrayWorld(occ)) == "ArrayWorld(shape=(4, 5), obs=2)"


@pytest.mark.parametrize("planner", ["class1", "hdi"])
def test_sensor_based_planners_count_no_expansion_without_an_obstacle(planner: str) -> None:
    r = hdplan.plan(np.zeros((6, 9), dtype=bool), (1, 0), (4, 8), planner=planner)
    assert r.success and r.hits == 0 and r.expansions == 0
    assert r.N == len(r.motion) == 9  # eight diagonal-then-straight steps, no search


class OccupancyWorld:
    """A world that can classify its whole grid at once (as MujocoWorld's cache does)
    and records the cells it is asked about one by one."""

    def __init__(self, occupancy: np.ndarray) -> None:
        self._occ = occupancy
        self.asked = 0

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self._occ.shape)

    def occupancy(self) -> np.ndarray:
        return self._occ.copy()

    def is_obs_many(self, cells: np.ndarray) -> np.ndarray:
        self.asked += len(cells)
        return self._occ[tuple(np.asarray(cells).T)]


def test_eager_sensing_uses_the_worlds_whole_grid_classification() -> None:
    occ = np.zeros((5, 6), dtype=bool)
    occ[2, 1:5] = True
    world = OccupancyWorld(occ)
    sensor = Sensor(world, eager=True)
    assert world.asked == 0 and sensor.checks == occ.size
    assert all(sensor.known(c) == bool(occ[c]) for c in np.ndindex(occ.shape))
    assert world.asked == 0
    with pytest.raises(
        InvalidProblem, match=r"world.occupancy\(\) has shape \(6, 5\), expected \(5, 6\)"
    ):
        bad = OccupancyWorld(occ)
        bad.occupancy = lambda: np.zeros((6, 5), dtype=bool)  # type: ignore[method-assign]
        Sensor(bad, eager=True)


@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_class1_reports_its_hit_and_leave_nodes(direction: str) -> None:
    """Each hit node is followed by a leave node closer to the goal than the hit (or
    the run ends during that trace); hit distances fall strictly."""
    rng = np.random.default_rng(5)
    with_leaves = 0
    for _ in range(30):
        occ = ref.random_map(rng, (14, 15), 0.3)
        s, g = ref.pick_free(rng, occ)
        r = hdplan.plan(occ, s, g, planner="class1", direction=direction)
        hits, leaves = r.hit_nodes, r.leave_nodes
        assert r.hits == len(hits) and len(hits) - 1 <= len(leaves) <= len(hits)
        d = [rh.metric(c, g) for c in hits]
        assert all(b < a for a, b in itertools.pairwise(d))
        where = 0
        for h, le in zip(hits, leaves, strict=False):
            where = r.motion.index(h, where)
            where = r.motion.index(le, where)
            assert rh.metric(le, g) < d[hits.index(h)]
        with_leaves += bool(leaves)
    assert with_leaves >= 10


class ShortWorld(OccupancyWorld):
    """A faulty world that answers one cell fewer than it was asked about."""

    def is_obs_many(self, cells: np.ndarray) -> np.ndarray:
        return super().is_obs_many(cells)[:-1]


def test_a_world_that_drops_answers_is_an_error_not_a_silent_gap() -> None:
    sensor = Sensor(ShortWorld(np.zeros((4, 4), dtype=bool)))
    with pytest.raises(ValueError):
        sensor.sense([(0, 0), (1, 1), (2, 2)])
