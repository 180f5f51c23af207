"""D* Lite against references: scipy's Dijkstra on the robot's belief at every step,
A* on known maps, connected components for success, the Moving AI optima.

The belief at a step is what the robot's sensor knows then: every sensed Obs cell
is Obs, every other cell Free (the free-space assumption). The references are
rebuilt from it in ``reference.py`` (numpy and scipy only).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hdplan
import reference as ref
import torus_reference as torus
from conftest import BENCHMARKS, identity_problem, result_fields
from hdplan import Status, maps
from hdplan.planners import dstar_arrays, dstar_lite
from hdplan.planners.base import Problem
from hdplan.planners.dstar_lite import plan_dstar_lite, remove_loops
from hdplan.result import FlatCells, PlanResult
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld

BENCH = BENCHMARKS
needs_benchmarks = pytest.mark.skipif(
    not BENCH.is_dir(),
    reason=f"Moving AI benchmark folder not found at {BENCH} (set HDPLAN_BENCHMARKS)",
)
CC = pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
GUARD = {"max_expansions": 200_000, "time_limit": 30.0}


def _belief(sensor: Sensor, shape: tuple[int, ...]) -> np.ndarray:
    """The robot's map now: Obs where it sensed Obs, Free everywhere else."""
    b = np.zeros(shape, dtype=bool)
    for c in sensor.sensed:
        if sensor.known(c):
            b[c] = True
    return b


def _run(
    occ: np.ndarray,
    start: tuple[int, ...],
    goal: tuple[int, ...],
    corner_cutting: bool,
    *,
    eager: bool = False,
    lookahead: int = 1,
    replay: bool = False,
) -> tuple[PlanResult, list[tuple[tuple[int, ...], float, float]]]:
    """Plan; with replay, (cell, plan cost, Dijkstra on the belief) at every step."""
    sensor = Sensor(ArrayWorld(occ), eager=eager)
    steps: list[tuple[tuple[int, ...], float, float]] = []

    def hook(cell: tuple[int, ...], cost: float) -> None:
        known = occ if eager else _belief(sensor, occ.shape)
        d = float(ref.shortest_lengths(known, goal, corner_cutting)[cell])
        steps.append((cell, cost, d))

    problem = Problem(occ.shape, start, goal, corner_cutting, **GUARD)  # type: ignore[arg-type]
    r = plan_dstar_lite(problem, sensor, lookahead=lookahead, on_step=hook if replay else None)
    return r, steps


def _same(a: float, b: float) -> bool:
    return (math.isinf(a) and math.isinf(b)) or abs(a - b) <= ref.TOL * max(1.0, abs(b))


def _check_motion(occ: np.ndarray, r: PlanResult, corner_cutting: bool, lookahead: int) -> None:
    """Legal moves, P = the motion without loops, every sensed cell allowed."""
    assert ref.first_illegal_move(occ, list(r.motion), corner_cutting) is None
    assert r.S == pytest.approx(ref.length(r.motion), abs=ref.TOL)
    if r.success:
        assert r.path[0] == r.start and r.path[-1] == r.goal
        assert len(set(r.path)) == len(r.path)  # no loops left
        assert ref.first_illegal_move(occ, list(r.path), corner_cutting) is None
        assert r.P == pytest.approx(ref.length(r.path), abs=ref.TOL)
        assert r.P <= r.S + ref.TOL
    assert set(r.motion) <= set(r.visited)
    assert r.N == len(r.visited) == len(set(r.visited))


# -- the plan at every step equals Dijkstra on the belief ---------------------------------


@CC
@pytest.mark.parametrize("lookahead", [0, 1, 3])
def test_every_plan_cost_equals_dijkstra_on_the_current_belief(
    corner_cutting: bool, lookahead: int
) -> None:
    rng = np.random.default_rng(14 + lookahead)
    replans = 0
    for _ in range(12):
        n = int(rng.integers(10, 26))
        occ = ref.random_map(rng, (n, n), float(rng.uniform(0.1, 0.35)))
        s, g = ref.pick_free(rng, occ)
        r, steps = _run(occ, s, g, corner_cutting, lookahead=lookahead, replay=True)
        assert steps, "the hook runs at least once"
        # One step per cell the robot stood on (the last one where it stopped).
        assert [c for c, _, _ in steps] == list(r.motion)
        for cell, cost, d in steps:
            assert _same(cost, d), (cell, cost, d)
        replans += len({cost for _, cost, _ in steps})
        _check_motion(occ, r, corner_cutting, lookahead)
        allowed = ref.allowed_sensing(r.motion, s, g, occ.shape, lookahead, corner_cutting)
        assert set(_asked_cells(r, occ, corner_cutting, lookahead)) <= allowed
    assert replans > 50  # the maps made it replan, not just walk


def _asked_cells(
    r: PlanResult, occ: np.ndarray, corner_cutting: bool, lookahead: int
) -> list[tuple[int, ...]]:
    """Every cell the planner asked the world about, replayed with a recording world."""
    world = ref.RecordingWorld(occ)
    problem = Problem(occ.shape, r.start, r.goal, corner_cutting, **GUARD)  # type: ignore[arg-type]
    again = plan_dstar_lite(problem, Sensor(world), lookahead=lookahead)
    assert again.motion == r.motion  # deterministic
    return world.asked


def test_3d_plan_costs_equal_dijkstra_on_the_belief() -> None:
    rng = np.random.default_rng(3)
    for cc in (True, False):
        for _ in range(3):
            occ = ref.random_map(rng, (9, 9, 9), 0.25)
            s, g = ref.pick_free(rng, occ)
            r, steps = _run(occ, s, g, cc, replay=True)
            assert all(_same(cost, d) for _, cost, d in steps), steps
            _check_motion(occ, r, cc, 1)


# -- known maps: the first plan is A*'s -------------------------------------------------


@CC
@pytest.mark.parametrize("shape", [(30, 30), (8, 8, 8)], ids=["2d", "3d"])
def test_on_a_known_map_the_plan_is_shortest_and_the_robot_drives_it(
    corner_cutting: bool, shape: tuple[int, ...]
) -> None:
    rng = np.random.default_rng(len(shape))
    for _ in range(6):
        occ = ref.random_map(rng, shape, 0.3)
        s, g = ref.pick_free(rng, occ)
        r, steps = _run(occ, s, g, corner_cutting, eager=True, replay=True)
        dijkstra = float(ref.shortest_lengths(occ, s, corner_cutting)[g])
        astar = hdplan.plan(occ, s, g, planner="astar", corner_cutting=corner_cutting)
        first = steps[0][1]
        assert _same(first, dijkstra)
        if astar.success:
            assert first == pytest.approx(astar.P, abs=ref.TOL)
            assert r.success and r.hits == 0
            assert r.P == pytest.approx(astar.P, abs=ref.TOL)
            assert r.S == pytest.approx(r.P, abs=ref.TOL)  # nothing new: no detour
        else:
            assert r.status is Status.NO_PATH and math.isinf(first)


# -- success exactly when connected -----------------------------------------------------


@CC
@pytest.mark.parametrize("shape", [(24, 24), (7, 7, 7), (4, 4, 4, 4)], ids=["2d", "3d", "4d"])
def test_success_iff_start_and_goal_are_connected(
    corner_cutting: bool, shape: tuple[int, ...]
) -> None:
    rng = np.random.default_rng(sum(shape))
    outcomes = set()
    for _ in range(25):
        occ = ref.random_map(rng, shape, float(rng.uniform(0.2, 0.45)))
        if rng.random() < 0.4:  # a wall across axis 0, maybe with a gap
            k = int(rng.integers(1, shape[0] - 1))
            occ[k] = True
            if rng.random() < 0.5:
                occ[(k, *(int(rng.integers(n)) for n in shape[1:]))] = False
        s, g = ref.pick_free(rng, occ)
        r = hdplan.plan(occ, s, g, planner="dstar_lite", corner_cutting=corner_cutting, **GUARD)
        assert r.status in (Status.SUCCESS, Status.NO_PATH), r.status
        assert r.success == ref.connected(occ, s, g, corner_cutting), (s, g)
        outcomes.add(r.success)
        _check_motion(occ, r, corner_cutting, 1)
    assert outcomes == {True, False}


def test_no_path_when_the_start_is_walled_in() -> None:
    occ = np.zeros((12, 12), dtype=bool)
    occ[3:8, 3:8] = True
    occ[4:7, 4:7] = False  # a closed room around (5, 5)
    r = hdplan.plan(occ, (5, 5), (10, 10), planner="dstar_lite")
    assert r.status is Status.NO_PATH and r.path == () and r.P == 0.0
    assert set(r.motion) <= {(4 + i, 4 + j) for i in range(3) for j in range(3)}


# -- the Moving AI optima ----------------------------------------------------------------


@needs_benchmarks
def test_known_maps_match_the_moving_ai_optimal_lengths_on_a_sample() -> None:
    cases = [("arena.map", "arena.map.scen", 40), ("maze512-1-1.map", "maze512-1-1.map.scen", 8)]
    cases += [("Simple.3dmap", "Simple.3dmap.3dscen", 8)]
    for name, scen_name, k in cases:
        occ = maps.load(BENCH / name)
        scen = maps.load_scenarios(BENCH / scen_name)
        # Short problems (a known-map D* Lite expands like a backward A*), the
        # first k by length, and the longest of the arena.
        order = np.argsort([s.optimal for s in scen])
        picks = [int(i) for i in order[:k]]
        if name == "arena.map":
            picks.append(int(order[-1]))
        for i in picks:
            s = scen[i]
            r = hdplan.plan(occ, s.start, s.goal, planner="dstar_lite", corner_cutting=False,
                            eager=True)  # fmt: skip
            assert r.success and r.P == pytest.approx(s.optimal, abs=1e-4), (name, i)


# -- limits, options, result -------------------------------------------------------------


def test_limits_stop_it_with_a_status() -> None:
    occ = np.zeros((60, 60), dtype=bool)
    occ[30, 5:60] = True
    r = hdplan.plan(occ, (55, 50), (2, 50), planner="dstar_lite", max_expansions=50)
    assert r.status is Status.EXPANSION_LIMIT and r.expansions <= 50 and r.path == ()
    r = hdplan.plan(occ, (55, 50), (2, 50), planner="dstar_lite", time_limit=1e-6)
    assert r.status is Status.TIME_LIMIT


def test_bad_options_are_clear_errors() -> None:
    occ = np.zeros((5, 5), dtype=bool)
    with pytest.raises(hdplan.errors.InvalidOption, match="lookahead"):
        hdplan.plan(occ, (0, 0), (4, 4), planner="dstar_lite", alpha=0.5)
    with pytest.raises(hdplan.errors.InvalidOption, match="lookahead must be an integer"):
        hdplan.plan(occ, (0, 0), (4, 4), planner="dstar_lite", lookahead=-1)
    with pytest.raises(hdplan.errors.InvalidOption, match="on_step must be callable"):
        hdplan.plan(occ, (0, 0), (4, 4), planner="dstar_lite", on_step=3)


def test_result_round_trips_and_counts_hits_and_expansions() -> None:
    occ = np.zeros((40, 40), dtype=bool)
    occ[20, 5:35] = True  # a wall across the straight line
    r = hdplan.plan(occ, (35, 20), (5, 20), planner="dstar_lite")
    assert r.success and r.hits > 0 and r.expansions >= r.N - len(set(r.motion))
    assert r.options == {"lookahead": 1}
    assert PlanResult.from_dict(r.to_dict()) == r


def test_remove_loops_cuts_back_to_the_first_visit() -> None:
    a, b, c, d = (0, 0), (0, 1), (1, 1), (1, 2)
    assert remove_loops([a, b, c, b, a, b, d]) == [a, b, d]
    assert remove_loops([a]) == [a]


def _torus_run(
    occ: np.ndarray,
    start: tuple[int, ...],
    goal: tuple[int, ...],
    periodic: tuple[bool, ...],
    corner_cutting: bool,
) -> tuple[PlanResult, list[tuple[float, float]]]:
    """Plan on circular axes; (plan cost, Dijkstra on the torus belief) at every step."""
    sensor = Sensor(ArrayWorld(occ), periodic=periodic)
    steps: list[tuple[float, float]] = []

    def hook(cell: tuple[int, ...], cost: float) -> None:
        b = _belief(sensor, occ.shape)
        steps.append((cost, torus.torus_length(b, periodic, cell, goal, corner_cutting)))

    problem = Problem(occ.shape, start, goal, corner_cutting, periodic=periodic, **GUARD)  # type: ignore[arg-type]
    return plan_dstar_lite(problem, sensor, on_step=hook), steps


@CC
@pytest.mark.parametrize(
    ("shape", "periodic"),
    [((16, 16), (True, True)), ((16, 16), (False, True)), ((6, 6, 6), (True, False, True))],
)
def test_on_circular_axes_every_plan_cost_equals_dijkstra_on_the_torus_belief(
    corner_cutting: bool, shape: tuple[int, ...], periodic: tuple[bool, ...]
) -> None:
    """Continuous joints: at every step the plan's cost is Dijkstra's on the belief, on
    an explicitly built periodic graph (tests/torus_reference.py); success exactly when
    start and goal are connected on the torus; every move is an edge of that graph."""
    rng = np.random.default_rng(41 + len(shape))
    outcomes, seams = set(), 0
    for k in range(8):
        occ = ref.random_map(rng, shape, ((0.25, 0.72) if len(shape) == 2 else (0.3, 0.9))[k % 2])
        s, g = ref.pick_free(rng, occ)
        r, steps = _torus_run(occ, s, g, periodic, corner_cutting)
        assert all(_same(cost, d) for cost, d in steps), steps
        assert r.success == torus.torus_connected(occ, periodic, s, g, corner_cutting)
        edges = torus.torus_graph(occ, periodic, corner_cutting)
        for a, b in zip(r.motion, r.motion[1:], strict=False):
            ia, ib = (int(np.ravel_multi_index(c, shape)) for c in (a, b))
            assert edges[ia, ib] > 0, (a, b)
            seams += any(abs(x - y) > 1 for x, y in zip(a, b, strict=True))
        outcomes.add(r.success)
    assert outcomes == {True, False} and seams > 0  # both outcomes, and seam crossings


# -- the compiled search (kernels/dstar.py) is the Python one -------------------


@pytest.mark.parametrize("shape", [(32, 32), (14, 14, 14), (6, 6, 6, 6)], ids=["2d", "3d", "4d"])
def test_compiled_search_matches_the_python_dicts(
    shape: tuple[int, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The compiled D* Lite against the Python one (``compiled=False``):
    the same result field by field (status, motion, path, visited in order,
    expansions, hits, N, S, P, checks), the world asked about the same cells in the
    same batches, the same cells sensed in order; both corner rules, lookahead 0/1/3,
    expansion limits, eager and lazy sensors, maps without a path, a tiny first heap
    (it grows) and a time limit far off (the kernel comes back to ask the clock)."""
    statuses = set()
    for seed in range(12):
        occ, start, goal = identity_problem(seed, shape)
        problem = Problem(
            shape, start, goal, corner_cutting=seed % 2 == 0,
            max_expansions=[None, None, 40, None, 3, None][seed % 6],
            time_limit=60.0 if seed % 4 == 1 else None,
        )  # fmt: skip
        eager, look = seed % 7 == 3, [0, 1, 3][seed % 3]
        runs = []
        for fast in (True, False):
            world = ref.RecordingWorld(occ)
            sensor = Sensor(world, eager=eager)
            assert dstar_lite.compiled_applies(
                problem, sensor, dstar_lite.DStarLiteOptions(lookahead=look)
            )
            with monkeypatch.context() as m:  # a tiny first heap: it grows
                m.setattr(dstar_arrays.CompiledRun, "HEAP_ROWS", 1 + seed % 3 * 40)
                r = dstar_lite.DSTAR_LITE.run(problem, sensor, compiled=fast, lookahead=look)
            assert isinstance(r.visited, FlatCells) == fast  # the kernel ran, or did not
            runs.append((result_fields(r), world.asked, world.calls, sensor.sensed))
        assert runs[0] == runs[1], (seed, problem, look, eager)
        statuses.add(runs[0][0]["status"])
    assert {Status.SUCCESS, Status.NO_PATH, Status.EXPANSION_LIMIT} <= statuses


def test_compiled_search_on_a_sensor_that_knows_cells() -> None:
    """A second run on a sensor that already knows cells (from a run with the other
    corner rule), and a run from the goal: as the Python dicts."""
    run = dstar_lite.DSTAR_LITE.run
    for seed in (1, 2, 3):
        occ, start, goal = identity_problem(seed, (20, 20, 20))
        runs = []
        for fast in (True, False):
            sensor = Sensor(ArrayWorld(occ))
            first = run(Problem(occ.shape, start, goal, True), sensor, compiled=fast)
            again = run(Problem(occ.shape, goal, start, False), sensor, compiled=fast)
            home = run(Problem(occ.shape, goal, goal, False), sensor, compiled=fast)
            assert isinstance(first.visited, FlatCells) == fast
            runs.append([result_fields(r) for r in (first, again, home)] + [sensor.sensed])
        assert runs[0] == runs[1], seed
        assert runs[0][2]["status"] is Status.SUCCESS


def test_the_python_dicts_run_where_the_kernel_does_not_apply() -> None:
    """Circular axes, an on_step hook and grids beyond the dense arrays' bound take
    the Python D* Lite (the kernel's moves do not cross seams, the hook may change
    the sensor between steps)."""
    occ = np.zeros((12, 12), dtype=bool)
    opts = dstar_lite.DStarLiteOptions()
    plain = Problem(occ.shape, (0, 0), (11, 11))
    assert dstar_lite.compiled_applies(plain, Sensor(ArrayWorld(occ)), opts)
    wrapped = Problem(occ.shape, (0, 0), (11, 11), periodic=(True, False))
    sensor = Sensor(ArrayWorld(occ), periodic=(True, False))
    assert not dstar_lite.compiled_applies(wrapped, sensor, opts)
    hooked = dstar_lite.DStarLiteOptions(on_step=lambda cell, cost: None)
    assert not dstar_lite.compiled_applies(plain, Sensor(ArrayWorld(occ)), hooked)
    big = Problem((8192, 8192), (0, 0), (1, 1))  # 2^26 cells, padded more
    assert not dstar_lite.compiled_applies(big, Sensor(ArrayWorld(np.zeros((1, 1), bool))), opts)
