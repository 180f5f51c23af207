"""The compiled paths give the same PlanResult as the Python loops, field by field.

``hdplan.plan(..., compiled=True)`` (the default) runs each planner's compiled path
where one applies (:attr:`hdplan.PlannerSpec.kernel`), ``compiled=False`` always its
Python loop: HD-I's boundary search on flat cell ids (kernels/hdi.py) against its
loop on tuples; A* and BF on a known grid and lazily (kernels/grid.py,
kernels/lazy.py) against their heap loops on tuples. Each test runs both on seeded
random maps (2-D to 4-D, both corner rules, several alphas and look-aheads, limits,
maps without a path), checks that the compiled path did run (the sensor switched to
flat ids, or the visits came back as flat ids) and the Python one did not, and
compares every field of the result but the wall time, bit for bit. HD-I's choice of
the best OPEN node (kernels/select.py, in both paths) is compared with a NumPy
reference here.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import hdplan
from conftest import identity_problem, result_fields
from hdplan.errors import InvalidOption
from hdplan.kernels import select as select_kernel
from hdplan.planners import PLANNERS
from hdplan.planners.base import Problem
from hdplan.result import FlatCells, Status
from hdplan.sensing import Sensor
from hdplan.tree import SearchTree
from hdplan.world import ArrayWorld

SHAPES = [(32, 32), (14, 14, 14), (6, 6, 6, 6)]
# Seeds per shape; HDPLAN_IDENTITY_SEEDS=200 for the long check (scripts/bench_speed.py).
SEEDS = int(os.environ.get("HDPLAN_IDENTITY_SEEDS", "10"))


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: f"{len(s)}d")
def test_hdi_compiled_matches_python_loop(shape: tuple[int, ...]) -> None:
    """HD-I compiled (flat ids) against its Python loop (tuples): same status, motion,
    path, N, S, P, checks, the same cells sensed in order, and the same learned path."""
    statuses = set()
    for seed in range(SEEDS):
        occ, start, goal = identity_problem(seed, shape)
        alpha = [0.03, 0.2, 0.5, 0.9][seed % 4]
        look = [0, 1, 3][seed % 3]
        problem = Problem(shape, start, goal, corner_cutting=seed % 2 == 0)
        runs = []
        for compiled in (True, False):
            sensor = Sensor(ArrayWorld(occ))
            r = PLANNERS["hdi"].run(problem, sensor, compiled=compiled, alpha=alpha, lookahead=look)
            assert (sensor.store is not None) == compiled  # the flat path ran, or did not
            runs.append((result_fields(r), sensor.sensed))
        assert runs[0] == runs[1], (seed, alpha, look)
        kw = dict(planner="hdi", alpha=alpha, lookahead=look, corner_cutting=seed % 2 == 0)
        # Through hdplan.plan, with the learned path (compiled, or its Python loop) too.
        fast, plain = (hdplan.plan(occ, start, goal, compiled=c, refine=True, **kw)
                       for c in (True, False))  # fmt: skip
        assert result_fields(fast) == result_fields(plain), (seed, kw)
        statuses.add(fast.status)
    assert Status.SUCCESS in statuses and Status.NO_PATH in statuses


def _select_reference(tree: SearchTree, ids: np.ndarray, h: np.ndarray, alpha: float) -> int:
    """HD-I's choice (docs/design.md, 8) in NumPy, scoring all of OPEN: the lowest
    q = alpha * m + h (m: the tree route from the anchor), scores within 1e-9 of it
    a tie, broken by the lower h, then the lower node."""
    q = alpha * tree.anchor_route_lengths(ids) + h
    best = np.flatnonzero(q <= q.min() + 1e-9)
    order = np.lexsort((ids[best], h[best]))
    return int(best[order[0]])


def test_selection_kernel_matches_numpy_reference() -> None:
    """kernels/select.py on random trees and OPEN sets (many near-ties in h, anchors
    anywhere, fewer and more nodes than its 64 seeds) against the NumPy reference."""
    rng = np.random.default_rng(11)
    for trial in range(60):
        tree = SearchTree((0,), capacity=8)
        n = int(rng.integers(2, 400))
        for i in range(1, n):
            p = i - 1 if rng.random() < 0.7 else int(rng.integers(0, i))
            tree.add((i,), p, float(rng.choice([1.0, np.sqrt(2.0), np.sqrt(3.0)])))
        tree.move_anchor(int(rng.integers(0, n)))
        k = int(rng.integers(1, n + 1))
        ids = np.sort(rng.choice(n, size=k, replace=False)).astype(np.intp)
        rng.shuffle(ids)
        h = np.round(rng.random(k) * 20, int(rng.integers(0, 3)))  # rounded: ties in h
        alpha = float(rng.choice([0.03, 0.5, 0.9]))
        seed = int(np.argmin(h))
        up = tree.up
        got = select_kernel.select(
            ids, h, alpha, tree.anchor, tree.on_path, up, tree.cost, 64, 1e-9, seed,
            up[0], up[0], False,
        )  # fmt: skip
        assert int(got) == _select_reference(tree, ids, h, alpha), trial


GRID_SHAPES = [(48, 48), (20, 20, 20), (8, 8, 8, 8)]


@pytest.mark.parametrize("planner", ["astar", "bf"])
@pytest.mark.parametrize("shape", GRID_SHAPES, ids=lambda s: f"{len(s)}d")
def test_known_grid_kernel_matches_python_loop(planner: str, shape: tuple[int, ...]) -> None:
    """A*/BF on a known grid compiled: the same result as the Python heap loop."""
    statuses = set()
    for seed in range(SEEDS):
        occ, start, goal = identity_problem(seed, shape)
        limit = 3 if seed % 7 == 3 else None
        kw = dict(planner=planner, eager=True, corner_cutting=seed % 2 == 0, max_expansions=limit)
        fast = hdplan.plan(occ, start, goal, compiled=True, **kw)
        plain = hdplan.plan(occ, start, goal, compiled=False, **kw)
        assert isinstance(fast.visited, FlatCells) and not isinstance(plain.visited, FlatCells)
        assert result_fields(fast) == result_fields(plain), (seed, kw)
        statuses.add(fast.status)
    assert {Status.SUCCESS, Status.NO_PATH, Status.EXPANSION_LIMIT} <= statuses


@pytest.mark.parametrize("planner", ["astar", "bf"])
@pytest.mark.parametrize("shape", GRID_SHAPES, ids=lambda s: f"{len(s)}d")
def test_lazy_kernel_matches_python_loop(planner: str, shape: tuple[int, ...]) -> None:
    """Lazy A*/BF on flat ids (kernels/lazy.py) against the Python heap loop
    on tuples: the same result field by field, and the world asked about the same
    cells in the same batches (it stays lazy: nothing sensed ahead)."""
    import reference as ref

    spec = PLANNERS[planner]
    statuses = set()
    for seed in range(SEEDS):
        occ, start, goal = identity_problem(seed, shape)
        limit = 3 if seed % 7 == 3 else None
        problem = Problem(shape, start, goal, corner_cutting=seed % 2 == 0, max_expansions=limit)
        runs = []
        for compiled in (True, False):
            world = ref.RecordingWorld(occ)
            sensor = Sensor(world)
            result = spec.run(problem, sensor, compiled=compiled)
            assert (sensor.store is not None) == compiled  # the flat path ran, or did not
            runs.append((result_fields(result), world.asked, world.calls, sensor.sensed))
        assert runs[0] == runs[1], (seed, problem)
        statuses.add(runs[0][0]["status"])
    assert {Status.SUCCESS, Status.NO_PATH, Status.EXPANSION_LIMIT} <= statuses


def test_lazy_kernel_on_a_sensor_that_knows_cells() -> None:
    """Lazy A*/BF on flat ids with a sensor that already knows cells (a second search on
    it, the other corner rule), start == goal and a limit of 0: as the Python loop."""
    occ, start, goal = identity_problem(1, (12, 12, 12))
    problems = [
        Problem(occ.shape, start, goal),
        Problem(occ.shape, goal, start, corner_cutting=False),
        Problem(occ.shape, goal, goal),
        Problem(occ.shape, start, goal, max_expansions=0),
    ]
    for name in ("astar", "bf"):
        runs = []
        for compiled in (True, False):
            sensor = Sensor(ArrayWorld(occ))
            results = [result_fields(PLANNERS[name].run(p, sensor, compiled=compiled))
                       for p in problems]  # fmt: skip
            assert (sensor.store is not None) == compiled
            runs.append((results, sensor.sensed, sensor.checks))
        assert runs[0] == runs[1], name
        assert runs[0][0][0]["status"] is Status.SUCCESS


@pytest.mark.parametrize("planner", ["astar", "bf"])
def test_lazy_kernel_time_limit(planner: str) -> None:
    """Lazy A*/BF on flat ids under a time limit: a limit already past stops both paths
    at the first clock read (TIME_LIMIT, nothing visited, nothing sensed); a generous
    one changes nothing (the same result as without a limit, through the kernel)."""
    spec = PLANNERS[planner]
    occ, start, goal = identity_problem(2, (20, 20, 20))
    free = Problem(occ.shape, start, goal)
    past = dataclasses.replace(free, time_limit=1e-9)
    runs = []
    for compiled in (True, False):
        sensor = Sensor(ArrayWorld(occ))
        runs.append((result_fields(spec.run(past, sensor, compiled=compiled)), sensor.checks))
    assert runs[0] == runs[1]
    assert runs[0][0]["status"] is Status.TIME_LIMIT and runs[0][0]["N"] == runs[0][1] == 0
    sensor = Sensor(ArrayWorld(occ))
    timed = spec.run(dataclasses.replace(free, time_limit=600.0), sensor)
    assert sensor.store is not None  # the kernel ran
    assert result_fields(timed) == result_fields(spec.run(free, Sensor(ArrayWorld(occ))))


@pytest.mark.parametrize("planner", ["astar", "bf"])
def test_known_grid_kernel_time_limit(planner: str) -> None:
    """A*/BF on a known grid under a time limit run compiled too: a limit already past
    stops the kernel and the Python loop at the first clock read (TIME_LIMIT, nothing
    visited); a generous one changes nothing, alone or with an expansion limit (that
    is not a multiple of the clock's 8 expansions), against the loop and against no
    limit."""
    spec = PLANNERS[planner]
    for seed, shape in ((4, (40, 40)), (6, (14, 14, 14))):
        occ, start, goal = identity_problem(seed, shape)
        free = Problem(occ.shape, start, goal, corner_cutting=seed % 4 == 0)
        for problem in (
            dataclasses.replace(free, time_limit=1e-9),
            dataclasses.replace(free, time_limit=600.0),
            dataclasses.replace(free, time_limit=600.0, max_expansions=21),
        ):
            runs = []
            for compiled in (True, False):
                r = spec.run(problem, Sensor(ArrayWorld(occ), eager=True), compiled=compiled)
                if r.N:  # the kernel's visits are flat ids, the loop's tuples
                    assert isinstance(r.visited, FlatCells) == compiled
                runs.append(result_fields(r))
            assert runs[0] == runs[1], (seed, problem)
            if problem.time_limit == 1e-9:
                assert runs[0]["status"] is Status.TIME_LIMIT and runs[0]["N"] == 0
            elif problem.max_expansions is None:
                untimed = spec.run(free, Sensor(ArrayWorld(occ), eager=True))
                assert runs[0] == result_fields(untimed)
            else:
                assert runs[0]["status"] is Status.EXPANSION_LIMIT
                assert runs[0]["expansions"] == 21


def test_compiled_must_be_a_bool() -> None:
    """compiled=1 is refused before any work, as the other flags are."""
    occ = np.zeros((4, 4), dtype=bool)
    with pytest.raises(InvalidOption, match="compiled must be True or False"):
        hdplan.plan(occ, (0, 0), (3, 3), compiled=1)
    with pytest.raises(InvalidOption, match="compiled must be True or False"):
        PLANNERS["astar"].run(Problem((4, 4), (0, 0), (3, 3)), Sensor(ArrayWorld(occ)),
                              compiled="no")  # fmt: skip


def test_known_grid_kernel_start_is_goal() -> None:
    """A* through the kernel with start == goal: one expansion, the one-cell path."""
    occ = np.zeros((5, 5, 5), dtype=bool)
    r = hdplan.plan(occ, (2, 2, 2), (2, 2, 2), planner="astar", eager=True)
    assert r.status is Status.SUCCESS and r.path == ((2, 2, 2),) and r.expansions == 1


def test_search_tree_compiled_bookkeeping_matches_naive_walks() -> None:
    """SearchTree's compiled lifting table and anchor moves against plain parent walks."""
    from hdplan.tree import SearchTree

    rng = np.random.default_rng(7)
    tree = SearchTree((0,), capacity=4)
    parents = [-1]
    for i in range(1, 600):
        # Mostly deep chains (long routes), sometimes a branch off an early node.
        p = i - 1 if rng.random() < 0.8 else int(rng.integers(0, i))
        tree.add((i,), p, 1.0)
        parents.append(p)

    def root_path(x: int) -> list[int]:
        out = [x]
        while parents[out[-1]] >= 0:
            out.append(parents[out[-1]])
        return out

    for i in range(len(parents)):
        for k in range(tree.up.shape[0]):
            a = i
            for _ in range(1 << k):
                a = max(parents[a], 0)
            assert tree.up[k, i] == a, (i, k)
    anchor = 0
    for node in rng.integers(0, len(parents), size=200).tolist():
        up, down = root_path(anchor), root_path(node)
        lca = next(x for x in up if x in set(down))
        want = up[: up.index(lca) + 1] + down[: down.index(lca)][::-1]
        assert tree.move_anchor(node) == want
        marked = set(np.flatnonzero(tree.on_path[: len(parents)]).tolist())
        assert marked == set(root_path(node))
        anchor = node


def test_cell_store_matches_a_dict_reference() -> None:
    """CellStore (hdplan.cellstore): batches with repeats, growth past its first
    capacity, ids outside the grid, and records given up (STALE) reserved again."""
    from hdplan.cellstore import FREE, OBS, UNKNOWN, CellStore

    rng = np.random.default_rng(5)
    store = CellStore(16)
    ref: dict[int, int] = {}
    order: list[int] = []
    for batch in range(60):
        ids = rng.integers(-3, 5000, size=int(rng.integers(1, 90)))
        records = store.reserve(ids)
        new = list(dict.fromkeys(int(i) for i in ids if i >= 0 and int(i) not in ref))
        assert store.keys[records].tolist() == new
        if batch % 9 == 4:  # the world raised: nothing learnt, asked again next time
            store.abandon(records)
            again = store.reserve(np.asarray(new, dtype=np.int64))
            assert sorted(again.tolist()) == sorted(records.tolist())
        obs = rng.random(len(records)) < 0.4
        store.fill(records, obs)
        for k, o in zip(new, obs.tolist(), strict=True):
            ref[k] = OBS if o else FREE
            order.append(k)
    probe = rng.integers(-2, 6000, size=3000)
    want = [OBS if i < 0 else ref.get(int(i), UNKNOWN) for i in probe]
    assert store.states_of(probe).tolist() == want
    assert len(store) == len(ref) and store.keys[: len(store)].tolist() == order


def test_flat_store_keeps_what_the_dict_knew() -> None:
    """Sensor.flat_store(): the cells sensed through the dict move over in order, the
    check count stays, and nothing is asked of the world twice."""
    import reference as ref
    from hdplan.sensing import Sensor

    rng = np.random.default_rng(2)
    occ = rng.random((9, 7, 5)) < 0.3
    world = ref.RecordingWorld(occ)
    sensor = Sensor(world)
    cells = [tuple(int(x) for x in rng.integers(0, (9, 7, 5))) for _ in range(40)]
    sensor.sense(cells[:20])
    for c in cells[20:]:
        sensor.is_obs(c)
    before, asked = sensor.sensed, len(world.asked)
    sensor.flat_store()
    assert sensor.sensed == before and sensor.checks == len(set(cells)) == asked
    assert all(sensor.is_obs(c) == bool(occ[c]) for c in cells)
    assert all(sensor.known(c) == bool(occ[c]) for c in cells)
    assert len(world.asked) == asked  # all answered from the store
    sensor.sense([(0, 0, 0), (8, 6, 4), (9, 0, 0)])
    assert sensor.is_obs((9, 0, 0)) and sensor.checks == len(set(world.asked))


@pytest.mark.parametrize("cells_mode", ["centre", "certified"])
def test_unchecked_world_call_matches_is_obs_many(cells_mode: str) -> None:
    """MujocoWorld.is_obs_unchecked (the sensor's flat path) gives is_obs_many's answers
    and counts, in one-cell calls and above the batch threshold, and both agree with
    Scene.in_collision at the cells' centres (centre mode)."""
    from hdplan.batching import BATCH_THRESHOLD
    from hdplan.targets import load_target

    scene = load_target(None, resolution=6).scene
    assert scene is not None
    rng = np.random.default_rng(12)
    n = 2 * BATCH_THRESHOLD if cells_mode == "centre" else 6
    cells = rng.integers(0, 64, size=(n, 3)).astype(np.intp)
    lean, full = scene.world(6, cells=cells_mode), scene.world(6, cells=cells_mode)
    many = full.is_obs_many(cells)
    assert lean.is_obs_unchecked(cells).tolist() == many.tolist()  # the batch path
    singles = [bool(lean.is_obs_unchecked(cells[i : i + 1])[0]) for i in range(n)]
    assert singles == many.tolist()
    assert (lean.checks, lean.classified) == (2 * n, 2 * n) and full.checks == n
    if cells_mode == "centre":
        want = [scene.in_collision(scene.config(tuple(c), 6)) for c in cells.tolist()]
        assert many.tolist() == want and 0 < sum(want) < n
