"""Planners against references: A* against Dijkstra and the Moving AI optimal lengths,
invariants of every planner's result, bad input, limits, and result serialisation.
"""

from __future__ import annotations

import functools
import itertools
import json
import math

import numpy as np
import pytest

import hdplan
import reference as ref
from conftest import BENCHMARKS
from hdplan import Status, maps
from hdplan.errors import HdplanError, InvalidOption, InvalidProblem, UnknownName

BENCH = BENCHMARKS
needs_benchmarks = pytest.mark.skipif(
    not BENCH.is_dir(),
    reason=f"Moving AI benchmark folder not found at {BENCH} (set HDPLAN_BENCHMARKS)",
)
# Moving AI files print lengths with 5 to 8 significant digits.
MOVINGAI_TOL = 1e-3


def _check_path(occ: np.ndarray, r: hdplan.PlanResult) -> None:
    """A successful result's path: start to goal, legal moves, P recomputed."""
    assert r.success, r.summary()
    assert r.path[0] == r.start and r.path[-1] == r.goal
    bad = ref.first_illegal_move(occ, r.path, r.corner_cutting)
    assert bad is None, f"illegal move {bad} in {r.planner}'s path"
    assert r.P == pytest.approx(ref.length(r.path), abs=ref.TOL)


# -- A* is optimal ----------------------------------------------------------------------

ASTAR_MAPS = [
    ((30, 35), 0.1, 0),
    ((30, 35), 0.25, 1),
    ((30, 35), 0.4, 2),
    ((40, 23), 0.3, 3),
    ((10, 11, 9), 0.1, 4),
    ((10, 11, 9), 0.25, 5),
    ((10, 11, 9), 0.4, 6),
    ((5, 6, 5, 6), 0.3, 7),
]


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize(("shape", "density", "seed"), ASTAR_MAPS)
def test_astar_length_equals_dijkstra(
    shape: tuple[int, ...], density: float, seed: int, corner_cutting: bool
) -> None:
    rng = np.random.default_rng(seed)
    occ = ref.random_map(rng, shape, density)
    graph = ref.grid_graph(occ, corner_cutting)
    reached = unreachable = 0
    for _ in range(3):
        start = ref.pick_free(rng, occ, 1)[0]
        truth = ref.shortest_lengths(occ, start, corner_cutting, graph)
        for goal in ref.pick_free(rng, occ, 6):
            r = hdplan.plan(occ, start, goal, planner="astar", corner_cutting=corner_cutting)
            if math.isinf(truth[goal]):
                assert r.status is Status.NO_PATH
                assert r.path == () and r.P == 0.0
                unreachable += 1
            else:
                _check_path(occ, r)
                assert r.P == pytest.approx(truth[goal], abs=ref.TOL)
                reached += 1
    assert reached > 0  # the sample exercises real paths


def _movingai_2d(name: str) -> tuple[np.ndarray, list[maps.Scenario]]:
    return maps.load(BENCH / name), maps.load_scenarios(BENCH / f"{name}.scen")


@needs_benchmarks
def test_astar_matches_every_arena_optimal_length() -> None:
    occ, scen = _movingai_2d("arena.map")
    assert len(scen) == 160
    for s in scen:
        r = hdplan.plan(occ, s.start, s.goal, planner="astar", corner_cutting=False)
        _check_path(occ, r)
        assert r.P == pytest.approx(s.optimal, abs=MOVINGAI_TOL), s


def _spread_sample(
    scen: list[maps.Scenario], rng: np.random.Generator, counts: dict[tuple[float, float], int]
) -> list[maps.Scenario]:
    """``counts[(lo, hi)]`` problems from the buckets in that quantile range of the file's."""
    buckets = np.array([s.bucket for s in scen])
    pick: list[int] = []
    for (lo, hi), k in counts.items():
        a, b = np.quantile(buckets, lo), np.quantile(buckets, hi)
        inside = np.flatnonzero((buckets >= a) & ((buckets < b) if hi < 1 else (buckets <= b)))
        pick += rng.choice(inside, k, replace=False).tolist()
    return [scen[i] for i in sorted(pick)]


@needs_benchmarks
def test_astar_matches_maze512_optimal_lengths_on_a_sample() -> None:
    occ, scen = _movingai_2d("maze512-1-1.map")
    # Long maze problems cost A* seconds each (it expands most of the maze): many
    # short ones, a few of middle length, two from the last tenth of the buckets.
    counts = {(0.0, 0.15): 26, (0.15, 0.9): 2, (0.9, 1.0): 2}
    sample = _spread_sample(scen, np.random.default_rng(512), counts)
    assert len(sample) == 30
    assert max(s.bucket for s in sample) >= 0.9 * max(s.bucket for s in scen)
    for s in sample:
        r = hdplan.plan(occ, s.start, s.goal, planner="astar", corner_cutting=False)
        _check_path(occ, r)
        assert r.P == pytest.approx(s.optimal, abs=MOVINGAI_TOL), s


@needs_benchmarks
def test_astar_matches_simple_3dmap_optimal_lengths_on_a_sample() -> None:
    occ = maps.load(BENCH / "Simple.3dmap")
    scen = maps.load_scenarios(BENCH / "Simple.3dmap.3dscen")
    rng = np.random.default_rng(3)
    order = np.argsort([s.optimal for s in scen])
    # 40 problems spread over the range of lengths, the longest included.
    picks = sorted(
        {int(order[i]) for i in np.linspace(0, len(scen) - 1, 38).astype(int)}
        | {int(i) for i in rng.choice(len(scen), 2, replace=False)}
    )
    assert len(picks) >= 35
    for i in picks:
        s = scen[i]
        r = hdplan.plan(occ, s.start, s.goal, planner="astar", corner_cutting=False)
        _check_path(occ, r)
        assert r.P == pytest.approx(s.optimal, abs=MOVINGAI_TOL), s


# -- invariants of every planner's result ---------------------------------------------------

PLANNER_CASES = [
    ("bf", {}),
    ("astar", {}),
    ("class1", {"direction": "cw", "lookahead": 1}),
    ("class1", {"direction": "ccw", "lookahead": 0}),
    ("class1", {"direction": "cw", "lookahead": 3}),
    ("hdi", {"alpha": 0.5, "lookahead": 1}),
    ("hdi", {"alpha": 0.03, "lookahead": 1}),
    ("hdi", {"alpha": 0.5, "lookahead": 3}),
]


def _invariant_problems(ndim: int, count: int, seed: int) -> list[tuple[np.ndarray, tuple]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        shape = (24, 30) if ndim == 2 else (9, 10, 8)
        if i % 2:
            occ = ref.random_map(rng, shape, [0.1, 0.25, 0.4][i % 3])
        else:
            n_boxes = int(rng.integers(5, 25))
            occ = ref.boxes_map(rng, shape, n_boxes, 7 if ndim == 2 else 4)
        s, g = ref.pick_free(rng, occ)
        out.append((occ, (s, g)))
    return out


def _check_invariants(occ: np.ndarray, r: hdplan.PlanResult) -> None:
    sensor_based = hdplan.PLANNERS[r.planner].sensor_based
    tol = ref.TOL
    assert r.status in (Status.SUCCESS, Status.NO_PATH)
    # The motion steps between neighbouring Free cells, under the movement rule.
    if sensor_based or r.success:
        assert r.motion and r.motion[0] == r.start
    bad = ref.first_illegal_move(occ, r.motion, r.corner_cutting)
    assert bad is None, f"{r.planner} motion makes an illegal move {bad}"
    if r.success:
        _check_path(occ, r)
        if sensor_based:
            assert r.motion[-1] == r.goal
    else:
        assert r.path == () and r.P == 0.0
    # Hit distances fall strictly from one hit to the next.
    hd = [ref_distance(h, r.goal) for h in r.hit_nodes]
    assert all(b < a - tol for a, b in itertools.pairwise(hd)), hd
    assert r.hits == len(r.hit_nodes) and len(r.leave_nodes) <= r.hits
    # Visited nodes are distinct; N counts them.
    assert r.N == len(r.visited) == len(set(r.visited))
    # The selected path is no longer than the robot's moves.
    assert r.P <= r.S_route + tol
    assert r.S_lb <= r.S_route + tol
    if sensor_based:
        assert r.S == pytest.approx(ref.length(r.motion), abs=tol)
        assert r.S == r.S_route
        assert r.P <= r.S + tol
        assert set(r.visited) == set(r.motion)
    else:
        assert r.hits == 0 and r.motion == r.path
        assert r.S == r.S_lb
        assert r.expansions == r.N  # BF never re-opens; A* with consistent h neither
    if r.planner == "class1":
        assert r.path == (r.motion if r.success else ())
        assert r.S == pytest.approx(ref.length(r.motion), abs=tol)
        if r.success:
            assert r.P == pytest.approx(r.S, abs=tol)


def ref_distance(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    d = [*sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True), 0]
    return sum(math.sqrt(k + 1) * (d[k] - d[k + 1]) for k in range(len(a)))


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("ndim", [2, 3])
def test_result_invariants_hold_for_every_planner(ndim: int, corner_cutting: bool) -> None:
    for occ, (s, g) in _invariant_problems(ndim, 60, seed=40 + ndim):
        optimal = ref.shortest_lengths(occ, s, corner_cutting)[g]
        for planner, options in PLANNER_CASES:
            if not hdplan.PLANNERS[planner].applies_to(ndim):
                continue
            r = hdplan.plan(occ, s, g, planner=planner, corner_cutting=corner_cutting, **options)
            _check_invariants(occ, r)
            # Every planner is complete on these maps, and none beats A*'s length.
            assert r.success == (not math.isinf(optimal)), (planner, options, r.summary())
            if r.success:
                assert r.P >= optimal - ref.TOL


def test_results_are_deterministic() -> None:
    for occ, (s, g) in _invariant_problems(2, 6, seed=7) + _invariant_problems(3, 4, seed=8):
        for planner, options in PLANNER_CASES:
            if not hdplan.PLANNERS[planner].applies_to(occ.ndim):
                continue
            a = hdplan.plan(occ, s, g, planner=planner, **options).to_dict()
            b = hdplan.plan(occ, s, g, planner=planner, **options).to_dict()
            a.pop("wall_time")
            b.pop("wall_time")
            assert a == b, planner


def test_bf_and_astar_never_expand_a_node_twice() -> None:
    """With h depending on the node only (BF) and a consistent h (A*), nothing is
    re-opened: expansions == N == distinct expanded cells. (The expansion order
    itself is checked against references in test_metrics_reference.py.)"""
    rng = np.random.default_rng(11)
    occ = ref.random_map(rng, (40, 40), 0.3)
    s, g = ref.pick_free(rng, occ)
    for planner in ("bf", "astar"):
        r = hdplan.plan(occ, s, g, planner=planner)
        assert r.expansions == r.N == len(set(r.visited)) > 1, planner


def test_straight_line_on_an_empty_map() -> None:
    occ = np.zeros((12, 12, 12), dtype=bool)
    s, g = (1, 2, 3), (10, 7, 4)
    d = ref_distance(s, g)
    for planner, options in [("hdi", {}), ("astar", {}), ("bf", {})]:
        r = hdplan.plan(occ, s, g, planner=planner, **options)
        assert r.success and r.P == pytest.approx(d, abs=ref.TOL)
        assert r.hits == 0
    r = hdplan.plan(occ, s, g, planner="hdi")
    assert r.S == pytest.approx(d, abs=ref.TOL) and r.N == len(r.motion) == 10


def test_start_equals_goal() -> None:
    occ = np.zeros((5, 5), dtype=bool)
    for planner in hdplan.PLANNERS:
        r = hdplan.plan(occ, (2, 2), (2, 2), planner=planner)
        assert r.success and r.path == ((2, 2),) and r.P == 0.0, planner


# -- bad input -------------------------------------------------------------------------------


def _open(shape: tuple[int, ...] = (6, 7)) -> np.ndarray:
    occ = np.zeros(shape, dtype=bool)
    occ[2, 3] = True
    return occ


@pytest.mark.parametrize("planner", ["bf", "astar", "class1", "hdi"])
def test_endpoints_outside_the_grid_raise(planner: str) -> None:
    occ = _open()
    with pytest.raises(InvalidProblem, match=r"start \(6, 0\) lies outside the grid of shape"):
        hdplan.plan(occ, (6, 0), (0, 0), planner=planner)
    with pytest.raises(InvalidProblem, match=r"goal \(0, -1\) lies outside the grid"):
        hdplan.plan(occ, (0, 0), (0, -1), planner=planner)


@pytest.mark.parametrize("planner", ["bf", "astar", "class1", "hdi"])
def test_endpoints_on_obs_raise_or_give_a_status(planner: str) -> None:
    occ = _open()
    with pytest.raises(InvalidProblem, match=r"the start cell \(2, 3\) is Obs"):
        hdplan.plan(occ, (2, 3), (0, 0), planner=planner)
    with pytest.raises(InvalidProblem, match=r"the goal cell \(2, 3\) is Obs"):
        hdplan.plan(occ, (0, 0), (2, 3), planner=planner)
    r = hdplan.plan(occ, (2, 3), (0, 0), planner=planner, check_endpoints=False)
    assert r.status is Status.INVALID_START and not r.success and r.path == ()
    r = hdplan.plan(occ, (0, 0), (2, 3), planner=planner, check_endpoints=False)
    assert r.status is Status.INVALID_GOAL and r.path == () and r.P == 0.0
    assert r.message == "the goal cell is Obs"


def test_wrong_dimensionality_raises() -> None:
    occ = _open()
    with pytest.raises(InvalidProblem, match=r"start .* has 3 coordinates but the map has 2"):
        hdplan.plan(occ, (0, 0, 0), (1, 1))
    with pytest.raises(InvalidProblem, match=r"goal .* has 1 coordinates but the map has 2"):
        hdplan.plan(occ, (0, 0), (1,))


class _OneDWorld:
    shape = (8,)

    def is_obs_many(self, cells: np.ndarray) -> np.ndarray:
        return np.zeros(len(cells), dtype=bool)


def test_one_dimensional_maps_raise() -> None:
    with pytest.raises(InvalidProblem, match="at least 2 dimensions"):
        hdplan.plan(np.zeros(8, dtype=bool), (0,), (5,))
    with pytest.raises(InvalidProblem, match="at least 2 dimensions, got shape"):
        hdplan.plan(_OneDWorld(), (0,), (5,))


def test_non_bool_occupancy_raises() -> None:
    with pytest.raises(InvalidProblem, match=r"must be a boolean array .* got dtype int64"):
        hdplan.plan(np.zeros((4, 4), dtype=np.int64), (0, 0), (3, 3))


def test_class1_on_a_3d_map_raises() -> None:
    with pytest.raises(InvalidOption, match=r"class1 plans in 2-D maps only.*use planner 'hdi'"):
        hdplan.plan(np.zeros((4, 4, 4), dtype=bool), (0, 0, 0), (3, 3, 3), planner="class1")


@pytest.mark.parametrize("alpha", [0, 1, -0.1, 1.5])
def test_alpha_outside_the_open_unit_interval_raises(alpha: float) -> None:
    with pytest.raises(InvalidOption, match=r"alpha must lie in \(0, 1\), got"):
        hdplan.plan(_open(), (0, 0), (5, 6), planner="hdi", alpha=alpha)


def test_bad_planner_options_raise() -> None:
    with pytest.raises(InvalidOption, match="direction must be 'cw' or 'ccw'"):
        hdplan.plan(_open(), (0, 0), (5, 6), planner="class1", direction="left")
    for planner in ("class1", "hdi"):
        with pytest.raises(InvalidOption, match="lookahead must be an integer >= 0"):
            hdplan.plan(_open(), (0, 0), (5, 6), planner=planner, lookahead=-1)


def test_unknown_planner_lists_the_known_ones() -> None:
    with pytest.raises(
        UnknownName, match="unknown planner 'dijkstra'; known planners: 'astar', 'bf', 'class1'"
    ) as info:
        hdplan.plan(_open(), (0, 0), (5, 6), planner="dijkstra")
    assert set(info.value.known) == set(hdplan.PLANNERS)


@pytest.mark.parametrize(
    ("planner", "option", "listing"),
    [
        ("astar", "alpha", r"\(none\)"),
        ("bf", "lookahead", r"\(none\)"),
        ("hdi", "direction", "alpha, lookahead"),
        ("class1", "alpha", "direction, lookahead"),
    ],
)
def test_unknown_option_raises(planner: str, option: str, listing: str) -> None:
    with pytest.raises(
        InvalidOption, match=f"planner '{planner}' does not take option.*{option}.*{listing}"
    ):
        hdplan.plan(_open(), (0, 0), (5, 6), planner=planner, **{option: 1})


def test_errors_are_value_errors() -> None:
    assert issubclass(HdplanError, ValueError)
    for cls in (InvalidProblem, InvalidOption, UnknownName):
        assert issubclass(cls, HdplanError)


# -- limits ---------------------------------------------------------------------------------


@functools.cache
def _long_maze() -> tuple[np.ndarray, tuple[int, int], tuple[int, int]]:
    occ = ref.dfs_maze(np.random.default_rng(1), 60, 60)
    return occ, (1, 1), (occ.shape[0] - 2, occ.shape[1] - 2)


@functools.cache
def _big_maze() -> np.ndarray:
    # 301 x 301 cells; unlimited, each planner needs 15 ms (BF, compiled) to 2 s
    # (Class1) here: at least 5x the 3 ms limit below.
    return ref.dfs_maze(np.random.default_rng(2), 150, 150, extra_openings=200)


@pytest.mark.parametrize(
    ("planner", "options"),
    [("bf", {}), ("astar", {}), ("class1", {}), ("hdi", {"alpha": 0.5})],
)
def test_max_expansions_stops_with_an_empty_path(planner: str, options: dict) -> None:
    occ, s, g = _long_maze()
    r = hdplan.plan(occ, s, g, planner=planner, max_expansions=20, **options)
    assert r.status is Status.EXPANSION_LIMIT
    assert r.path == () and r.P == 0.0 and not r.success
    assert r.expansions == 20
    assert ref.first_illegal_move(occ, r.motion, True) is None


@pytest.mark.parametrize(
    ("planner", "options"),
    [("bf", {}), ("astar", {}), ("class1", {}), ("hdi", {"alpha": 0.03})],
)
def test_time_limit_stops_a_big_problem(planner: str, options: dict) -> None:
    occ = _big_maze()
    s, g = (1, 1), (occ.shape[0] - 2, occ.shape[1] - 2)
    r = hdplan.plan(occ, s, g, planner=planner, time_limit=0.003, **options)
    assert r.status is Status.TIME_LIMIT, r.summary()
    assert r.path == () and r.P == 0.0
    assert r.wall_time < 3.0


# -- serialisation --------------------------------------------------------------------------


def test_to_dict_is_json_and_round_trips() -> None:
    occ, s, g = _long_maze()
    walled = np.zeros((5, 5), dtype=bool)
    walled[2, :] = True
    results = [
        hdplan.plan(occ, s, g, planner="hdi", alpha=0.03),
        hdplan.plan(occ, s, g, planner="astar", max_expansions=50),
        hdplan.plan(occ, s, g, planner="class1", direction="ccw", corner_cutting=False),
        hdplan.plan(occ, s, g, planner="bf", eager=True),
        hdplan.plan(np.zeros((4, 4, 4), dtype=bool), (0, 0, 0), (3, 2, 1), planner="hdi"),
        hdplan.plan(walled, (0, 0), (4, 4), planner="hdi"),
        hdplan.plan(walled, (0, 0), (2, 2), planner="class1", check_endpoints=False),
    ]
    assert results[0].success and results[1].status is Status.EXPANSION_LIMIT
    assert results[-2].status is Status.NO_PATH and results[-1].status is Status.INVALID_GOAL
    for r in results:
        d = r.to_dict()
        text = json.dumps(d)
        back = hdplan.PlanResult.from_dict(json.loads(text))
        assert back == r
        assert back.to_dict() == d
        assert d["success"] == r.success and d["message"] == r.status.message
        short = r.to_dict(cells=False)
        assert "path" not in short and "motion" not in short
        json.dumps(short)
    assert all(isinstance(st.message, str) and st.message for st in Status)


def test_non_integer_cells_and_options_raise() -> None:
    occ = np.zeros((6, 6), dtype=bool)
    with pytest.raises(InvalidProblem, match="sequence of integers"):
        hdplan.plan(occ, (0.9, 0.2), (5, 5))
    assert hdplan.plan(occ, (np.int64(0), np.int32(0)), (5, 5)).success
    with pytest.raises(InvalidOption, match="lookahead must be an integer >= 0"):
        hdplan.plan(occ, (0, 0), (5, 5), planner="hdi", lookahead=1.9)
    with pytest.raises(InvalidOption, match="lookahead must be an integer >= 0"):
        hdplan.plan(occ, (0, 0), (5, 5), planner="class1", lookahead=-1)
    assert hdplan.plan(occ, (0, 0), (5, 5), planner="hdi", lookahead=np.int64(2)).success
