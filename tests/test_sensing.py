"""Lazy sensing (docs/design.md 2): caching, counting, the movement rules, and what
each planner is allowed to sense, checked through a world that records every query.
"""

from __future__ import annotations

import numpy as np
import pytest

import hdplan
import reference as ref
from hdplan.errors import InvalidProblem
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld


def _tiny() -> np.ndarray:
    occ = np.zeros((4, 5), dtype=bool)
    occ[1, 2] = True
    occ[2, 1] = True
    return occ


def test_any_object_with_shape_and_is_obs_many_is_a_world_plan_accepts() -> None:
    """plan() plans through a user world (not an ArrayWorld) by asking only it, and a
    bare array plans exactly as the ArrayWorld around it."""
    occ = _tiny()
    world = ref.RecordingWorld(occ)
    r = hdplan.plan(world, (0, 0), (3, 4), planner="hdi")
    assert r.success and r.checks == len(world.asked) > 0
    a = hdplan.plan(occ, (0, 0), (3, 4), planner="hdi").to_dict()
    b = hdplan.plan(ArrayWorld(occ), (0, 0), (3, 4), planner="hdi").to_dict()
    a.pop("wall_time")
    b.pop("wall_time")
    assert a == b
    formula = ref.FormulaWorld(8, 3, [((4, 4, 4), 2.0)])
    assert hdplan.plan(formula, (0, 0, 0), (7, 7, 7), planner="hdi").success
    assert formula.queries > 0


def test_a_cell_is_checked_once_and_cached() -> None:
    world = ref.RecordingWorld(_tiny())
    sensor = Sensor(world)
    assert sensor.known((1, 2)) is None
    assert sensor.is_obs((1, 2)) is True
    assert sensor.is_obs((1, 2)) is True
    assert sensor.is_free((0, 0)) is True
    assert sensor.is_free((0, 0)) is True
    assert world.asked == [(1, 2), (0, 0)]
    assert sensor.checks == 2
    assert sensor.known((1, 2)) is True and sensor.known((0, 0)) is False
    assert sensor.sensed == ((1, 2), (0, 0))


def test_out_of_grid_cells_are_obs_and_cost_no_check() -> None:
    world = ref.RecordingWorld(_tiny())
    sensor = Sensor(world)
    for c in [(-1, 0), (0, -1), (4, 0), (0, 5), (9, 9)]:
        assert sensor.is_obs(c) is True
        assert sensor.known(c) is True
    sensor.sense([(-1, -1), (4, 5)])
    assert world.asked == []
    assert sensor.checks == 0


def test_sense_batches_unknown_in_grid_cells_once() -> None:
    world = ref.RecordingWorld(_tiny())
    sensor = Sensor(world)
    sensor.is_obs((0, 0))
    sensor.sense([(0, 0), (1, 1), (1, 1), (1, 2), (-1, 0), (3, 4)])
    assert world.calls == 2  # one for is_obs, one batch
    assert world.asked == [(0, 0), (1, 1), (1, 2), (3, 4)]
    sensor.sense([(1, 1), (3, 4)])
    assert sensor.is_obs((1, 2)) and not sensor.is_obs((3, 4))
    assert world.calls == 2
    assert sensor.checks == 4


def test_can_move_under_both_rules_2d() -> None:
    sensor = Sensor(ArrayWorld(_tiny()))
    # (1, 1) -> (2, 2): the box corners (1, 2) and (2, 1) are both Obs.
    assert sensor.can_move((1, 1), (2, 2), corner_cutting=True)
    assert not sensor.can_move((1, 1), (2, 2), corner_cutting=False)
    # (0, 1) -> (1, 2): the target is Obs, under either rule.
    assert not sensor.can_move((0, 1), (1, 2), corner_cutting=True)
    assert not sensor.can_move((0, 1), (1, 2), corner_cutting=False)
    # (0, 0) -> (1, 1): corners (0, 1) and (1, 0) are Free.
    assert sensor.can_move((0, 0), (1, 1), corner_cutting=False)
    # Leaving the grid is never allowed.
    assert not sensor.can_move((0, 0), (-1, 0), corner_cutting=True)


def test_can_move_3d_corner_diagonal_needs_all_six_box_corners() -> None:
    a, b = (1, 1, 1), (2, 2, 2)
    for corner in ref.box_corners(a, b):
        occ = np.zeros((4, 4, 4), dtype=bool)
        occ[corner] = True
        sensor = Sensor(ArrayWorld(occ))
        assert sensor.can_move(a, b, corner_cutting=True)
        assert not sensor.can_move(a, b, corner_cutting=False), corner
    sensor = Sensor(ArrayWorld(np.zeros((4, 4, 4), dtype=bool)))
    assert sensor.can_move(a, b, corner_cutting=False)


def test_eager_classifies_every_cell_once() -> None:
    occ = ref.random_map(np.random.default_rng(3), (6, 7, 5), 0.3)
    world = ref.RecordingWorld(occ)
    sensor = Sensor(world, eager=True)
    assert sensor.checks == occ.size
    assert len(world.asked) == occ.size == len(set(world.asked))
    for c in [(0, 0, 0), (5, 6, 4), (2, 3, 1)]:
        assert sensor.is_obs(c) == bool(occ[c])
    assert len(world.asked) == occ.size  # answered from the dense copy


def test_eager_array_world_reads_the_array() -> None:
    occ = _tiny()
    sensor = Sensor(ArrayWorld(occ), eager=True)
    assert sensor.checks == occ.size
    assert all(sensor.known(c) == bool(occ[c]) for c in np.ndindex(occ.shape))


def test_array_world_rejects_bad_arrays() -> None:
    with pytest.raises(InvalidProblem, match="must be a boolean array"):
        ArrayWorld(np.zeros((3, 3), dtype=np.uint8))
    with pytest.raises(InvalidProblem, match="at least 2 dimensions"):
        ArrayWorld(np.zeros(5, dtype=bool))
    with pytest.raises(InvalidProblem, match="empty axis"):
        ArrayWorld(np.zeros((0, 3), dtype=bool))
    # Still ValueErrors, for callers that catch those.
    with pytest.raises(ValueError, match="boolean"):
        ArrayWorld(np.zeros((3, 3), dtype=float))


# -- what each planner senses ---------------------------------------------------------

SENSOR_CASES = [
    ("hdi", {"alpha": 0.5, "lookahead": 1}),
    ("hdi", {"alpha": 0.03, "lookahead": 3}),
    ("hdi", {"alpha": 0.5, "lookahead": 0}),
    ("class1", {"direction": "cw", "lookahead": 1}),
    ("class1", {"direction": "ccw", "lookahead": 3}),
    ("class1", {"direction": "cw", "lookahead": 0}),
]


def _problems(seed: int, shape: tuple[int, ...], count: int) -> list[tuple[np.ndarray, tuple]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        occ = ref.random_map(rng, shape, [0.15, 0.3, 0.4][i % 3])
        if (~occ).sum() < 2:
            continue
        s, g = ref.pick_free(rng, occ)
        out.append((occ, (s, g)))
    return out


def _check_recorded(world: ref.RecordingWorld, result: hdplan.PlanResult) -> None:
    assert len(world.asked) == len(set(world.asked)), "a cell was checked twice"
    assert result.checks == len(set(world.asked))


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize(("planner", "options"), SENSOR_CASES)
def test_sensor_based_planners_sense_only_the_allowed_cells(
    planner: str, options: dict, corner_cutting: bool
) -> None:
    shapes = [(18, 21)] if planner == "class1" else [(18, 21), (7, 8, 6)]
    for k, shape in enumerate(shapes):
        for occ, (s, g) in _problems(100 + k, shape, 25):
            world = ref.RecordingWorld(occ)
            r = hdplan.plan(world, s, g, planner=planner, corner_cutting=corner_cutting, **options)
            assert r.status in (hdplan.Status.SUCCESS, hdplan.Status.NO_PATH)
            _check_recorded(world, r)
            allowed = ref.allowed_sensing(
                r.motion, s, g, occ.shape, options["lookahead"], corner_cutting
            )
            extra = set(world.asked) - allowed
            assert not extra, f"{planner} sensed cells it may not: {sorted(extra)[:5]}"


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("planner", ["bf", "astar"])
def test_model_based_lazy_sensing_generates_only_neighbours_of_expanded(
    planner: str, corner_cutting: bool
) -> None:
    for k, shape in enumerate([(18, 21), (7, 8, 6)]):
        for occ, (s, g) in _problems(200 + k, shape, 20):
            world = ref.RecordingWorld(occ)
            r = hdplan.plan(world, s, g, planner=planner, corner_cutting=corner_cutting)
            _check_recorded(world, r)
            allowed = {s, g}
            for c in r.visited:
                allowed.update(ref.neighbour_cells(c, occ.shape))
            assert set(world.asked) <= allowed


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("planner", ["bf", "astar"])
def test_lazy_and_eager_model_based_search_agree(planner: str, corner_cutting: bool) -> None:
    for k, shape in enumerate([(18, 21), (7, 8, 6)]):
        for occ, (s, g) in _problems(300 + k, shape, 15):
            lazy = hdplan.plan(occ, s, g, planner=planner, corner_cutting=corner_cutting)
            world = ref.RecordingWorld(occ)
            eager = hdplan.plan(
                world, s, g, planner=planner, corner_cutting=corner_cutting, eager=True
            )
            assert eager.status is lazy.status
            assert eager.P == pytest.approx(lazy.P, abs=ref.TOL)
            assert eager.path == lazy.path
            assert eager.checks == occ.size
            assert eager.sensing == "eager" and lazy.sensing == "lazy"
            assert lazy.checks <= occ.size
            assert len(world.asked) == occ.size
