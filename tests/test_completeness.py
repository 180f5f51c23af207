"""Completeness: HD-I and Class1 reach the goal exactly when it is connected to the start.

Connectivity comes from scipy.ndimage.label: full 3^m - 1 connectivity with corner
cutting, face connectivity without (a diagonal move needs its whole box free, so it
splits into face moves). The planners' own limits only guard the tests: a run that
hits them fails the test.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest
import scipy.ndimage as ndi

import hdplan
import reference as ref
from conftest import BENCHMARKS
from hdplan import Status, maps

BENCH = BENCHMARKS
GUARD = {"max_expansions": 500_000, "time_limit": 60.0}

HDI_OPTIONS = [
    {"alpha": 0.5, "lookahead": 1},
    {"alpha": 0.03, "lookahead": 1},
    {"alpha": 0.5, "lookahead": 3},
    {"alpha": 0.03, "lookahead": 3},
]
CLASS1_OPTIONS = [
    {"direction": d, "lookahead": k} for d in ("cw", "ccw") for k in (0, 1, 3)
]  # fmt: skip
CC = pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])


def _endpoints(
    rng: np.random.Generator, occ: np.ndarray, corner_cutting: bool
) -> tuple[tuple[int, ...], tuple[int, ...]] | None:
    """Random free start and goal: a third of the time the goal is drawn from the
    start's component, a third from another component (where there is one), a third
    from all free cells, so that both outcomes are common."""
    free = ref.free_cells(occ)
    if len(free) < 2:
        return None
    s = tuple(int(x) for x in free[rng.integers(len(free))])
    structure = ndi.generate_binary_structure(occ.ndim, occ.ndim if corner_cutting else 1)
    labels, _ = ndi.label(~occ, structure=structure)
    same = labels[tuple(free.T)] == labels[s]
    pool = [free[same], free[~same], free][int(rng.integers(3))]
    pool = pool[(pool != np.array(s)).any(axis=1)]
    if len(pool) == 0:
        pool = free[(free != np.array(s)).any(axis=1)]
    g = tuple(int(x) for x in pool[rng.integers(len(pool))])
    return s, g


def _split_map(rng: np.random.Generator, shape: tuple[int, ...], density: float) -> np.ndarray:
    """Random clutter and a wall across axis 0, with no gap or with a one-cell gap."""
    occ = ref.random_map(rng, shape, density)
    k = int(rng.integers(1, shape[0] - 1))
    occ[k] = True
    if rng.random() < 0.5:
        gap = tuple(int(rng.integers(n)) for n in shape[1:])
        occ[(k, *gap)] = False
    return occ


def _rooms_map(rng: np.random.Generator, shape: tuple[int, ...], density: float) -> np.ndarray:
    """Random clutter and a few closed rooms (hollow boxes), some with a one-cell door."""
    occ = ref.random_map(rng, shape, density)
    for _ in range(int(rng.integers(1, 4))):
        lo = np.array([int(rng.integers(0, n - 3)) for n in shape])
        hi = np.array(
            [
                int(rng.integers(a + 3, min(n, a + 3 + n // 2) + 1))
                for a, n in zip(lo, shape, strict=True)
            ]
        )
        box = tuple(slice(a, b) for a, b in zip(lo, hi, strict=True))
        inner = tuple(slice(a + 1, b - 1) for a, b in zip(lo, hi, strict=True))
        occ[box] = True
        occ[inner] = False
        if rng.random() < 0.3:
            door = [int(rng.integers(a + 1, b - 1)) for a, b in zip(lo, hi, strict=True)]
            door[0] = int(lo[0])
            occ[tuple(door)] = False
    return occ


def _random_maps(
    seed: int, ndim: int, count: int, corner_cutting: bool
) -> list[tuple[np.ndarray, tuple[int, ...], tuple[int, ...]]]:
    """Uniform random clutter (densities up to 0.45), random boxes, split maps, rooms."""
    rng = np.random.default_rng(seed)
    sizes = {2: (14, 26), 3: (6, 10), 4: (4, 7)}[ndim]
    out = []
    while len(out) < count:
        shape = tuple(int(rng.integers(*sizes)) for _ in range(ndim))
        kind = rng.random()
        if kind < 0.35:
            occ = ref.random_map(rng, shape, float(rng.uniform(0.05, 0.45)))
        elif kind < 0.55:
            side = max(2, shape[0] // 3)
            occ = ref.boxes_map(rng, shape, int(rng.integers(3, 4 * ndim + 8)), side)
        elif kind < 0.75:
            occ = _split_map(rng, shape, float(rng.uniform(0.0, 0.3)))
        else:
            occ = _rooms_map(rng, shape, float(rng.uniform(0.0, 0.3)))
        ends = _endpoints(rng, occ, corner_cutting)
        if ends is not None:
            out.append((occ, *ends))
    return out


def _assert_complete(
    occ: np.ndarray,
    s: tuple[int, ...],
    g: tuple[int, ...],
    planner: str,
    corner_cutting: bool,
    options: dict,
) -> bool:
    r = hdplan.plan(occ, s, g, planner=planner, corner_cutting=corner_cutting, **GUARD, **options)
    reachable = ref.connected(occ, s, g, corner_cutting)
    assert r.status in (Status.SUCCESS, Status.NO_PATH), (planner, options, r.summary())
    assert r.success == reachable, (
        f"{planner} {options} corner_cutting={corner_cutting}: {r.status.value} but "
        f"connected={reachable}; start {s}, goal {g}, map\n{occ.astype(int)}"
    )
    if r.success:
        assert r.path[-1] == g and r.motion[-1] == g
        assert ref.first_illegal_move(occ, r.motion, corner_cutting) is None
    return reachable


def _both_outcomes(outcomes: list[bool]) -> None:
    """The sample must contain both reachable and unreachable goals (or it proves little)."""
    n_yes = sum(outcomes)
    assert 0.1 * len(outcomes) <= n_yes <= 0.9 * len(outcomes), (n_yes, len(outcomes))


@CC
@pytest.mark.parametrize(("ndim", "per_option"), [(2, 40), (3, 30), (4, 15)])
def test_hdi_succeeds_iff_connected_on_random_maps(
    ndim: int, per_option: int, corner_cutting: bool
) -> None:
    outcomes = []
    for k, options in enumerate(HDI_OPTIONS):
        seed = 1000 * ndim + 10 * k + corner_cutting
        for occ, s, g in _random_maps(seed, ndim, per_option, corner_cutting):
            outcomes.append(_assert_complete(occ, s, g, "hdi", corner_cutting, options))
    _both_outcomes(outcomes)


@CC
def test_class1_succeeds_iff_connected_on_random_maps(corner_cutting: bool) -> None:
    outcomes = []
    for k, options in enumerate(CLASS1_OPTIONS):
        for occ, s, g in _random_maps(5000 + 10 * k + corner_cutting, 2, 40, corner_cutting):
            outcomes.append(_assert_complete(occ, s, g, "class1", corner_cutting, options))
    _both_outcomes(outcomes)


def _dfs_mazes(seed: int, ndim: int, count: int) -> list[np.ndarray]:
    """Perfect mazes, some with loops, some with random corridor cells blocked."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        rooms = tuple(
            int(rng.integers(4, 12) if ndim == 2 else rng.integers(3, 5)) for _ in range(ndim)
        )
        occ = ref.dfs_maze_nd(rng, rooms, extra_openings=int(rng.integers(0, 3)) * (i % 3))
        if i % 2:
            free = ref.free_cells(occ)
            for c in free[rng.choice(len(free), size=3, replace=False)]:
                occ[tuple(c)] = True
        out.append(occ)
    return out


@CC
@pytest.mark.parametrize("ndim", [2, 3])
def test_hdi_succeeds_iff_connected_in_dfs_mazes(ndim: int, corner_cutting: bool) -> None:
    rng = np.random.default_rng(77 + ndim)
    outcomes = []
    for i, occ in enumerate(_dfs_mazes(70 + ndim, ndim, 30)):
        s, g = ref.pick_free(rng, occ)
        options = HDI_OPTIONS[i % len(HDI_OPTIONS)]
        outcomes.append(_assert_complete(occ, s, g, "hdi", corner_cutting, options))
    assert any(outcomes) and not all(outcomes)


@CC
def test_class1_succeeds_iff_connected_in_dfs_mazes(corner_cutting: bool) -> None:
    rng = np.random.default_rng(91)
    outcomes = []
    for i, occ in enumerate(_dfs_mazes(90, 2, 30)):
        s, g = ref.pick_free(rng, occ)
        options = CLASS1_OPTIONS[i % len(CLASS1_OPTIONS)]
        outcomes.append(_assert_complete(occ, s, g, "class1", corner_cutting, options))
    assert any(outcomes) and not all(outcomes)


@pytest.mark.skipif(
    not (BENCH / "maze512-1-1.map").is_file(),
    reason=f"maze512-1-1.map not found in {BENCH} (set HDPLAN_BENCHMARKS)",
)
@CC
@pytest.mark.parametrize("planner", ["hdi", "class1"])
def test_succeeds_iff_connected_in_maze512_crops(planner: str, corner_cutting: bool) -> None:
    maze = maps.load(BENCH / "maze512-1-1.map")
    rng = np.random.default_rng(512 + corner_cutting)
    options_list = HDI_OPTIONS if planner == "hdi" else CLASS1_OPTIONS
    outcomes = []
    for i in range(16):
        y, x = (int(v) for v in rng.integers(0, 512 - 48, size=2))
        occ = maze[y : y + 48, x : x + 48].copy()
        ends = _endpoints(rng, occ, corner_cutting)
        assert ends is not None
        options = options_list[i % len(options_list)]
        outcomes.append(_assert_complete(occ, *ends, planner, corner_cutting, options))
    assert any(outcomes) and not all(outcomes)


# -- no path ----------------------------------------------------------------------------


def _enclosed(ndim: int, n: int, inner: tuple[int, ...], seed: int) -> np.ndarray:
    """A map with random clutter and a closed shell (Chebyshev radius 2) around ``inner``."""
    rng = np.random.default_rng(seed)
    occ = ref.random_map(rng, (n,) * ndim, 0.1)
    idx = np.indices(occ.shape)
    cheb = np.max(np.abs(idx - np.array(inner).reshape((-1,) + (1,) * ndim)), axis=0)
    occ[cheb <= 1] = False
    occ[cheb == 2] = True
    occ[(0,) * ndim] = False
    return occ


NO_PATH_CASES = [
    ("hdi", 2, {"alpha": 0.03, "lookahead": 1}),
    ("hdi", 2, {"alpha": 0.5, "lookahead": 3}),
    ("hdi", 3, {"alpha": 0.5, "lookahead": 1}),
    ("hdi", 4, {"alpha": 0.5, "lookahead": 1}),
    ("class1", 2, {"direction": "cw", "lookahead": 1}),
    ("class1", 2, {"direction": "ccw", "lookahead": 0}),
]


@CC
@pytest.mark.parametrize(("planner", "ndim", "options"), NO_PATH_CASES)
def test_enclosed_goal_or_start_gives_no_path(
    planner: str, ndim: int, options: dict, corner_cutting: bool
) -> None:
    n = {2: 30, 3: 12, 4: 8}[ndim]
    inner = (n // 2,) * ndim
    occ = _enclosed(ndim, n, inner, seed=ndim)
    outside = (0,) * ndim
    assert not ref.connected(occ, outside, inner, corner_cutting)
    for s, g in [(outside, inner), (inner, outside)]:
        t = time.perf_counter()
        r = hdplan.plan(
            occ, s, g, planner=planner, corner_cutting=corner_cutting, **GUARD, **options
        )
        assert time.perf_counter() - t < 30.0
        assert r.status is Status.NO_PATH, r.summary()
        assert r.path == () and r.P == 0.0 and r.hits >= 1
        assert ref.first_illegal_move(occ, r.motion, corner_cutting) is None


# -- sparse knowledge in six dimensions ---------------------------------------------------


def test_hdi_plans_in_6d_without_allocating_the_grid() -> None:
    n, m = 64, 6
    world = ref.FormulaWorld(
        n,
        m,
        spheres=[((32,) * m, 16.0), ((50, 52, 50, 49, 51, 50), 6.0)],
        boxes=[((8,) * m, (12,) + (14,) * (m - 1))],
    )
    s, g = (3,) * m, (60,) * m
    tracemalloc.start()
    try:
        r = hdplan.plan(world, s, g, planner="hdi", alpha=0.5, **GUARD)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert r.success, r.summary()
    assert r.hits >= 3  # it went round the box and both spheres
    assert r.checks == world.queries  # each sensed cell asked once
    assert r.checks < 1e-5 * n**m  # a tiny share of the 6.9e10 cells
    assert peak < 200e6, f"tracemalloc peak {peak / 1e6:.1f} MB"
    # The motion stays in free space: re-check every cell with the formula.
    cells = np.array(r.motion)
    assert not world.is_obs_many(cells).any()
    assert (np.abs(np.diff(cells, axis=0)).max(axis=1) == 1).all()


def test_hdi_in_7d_stays_small_in_memory() -> None:
    """A 7-DOF arm's C-space: memory follows what was sensed, not 3^m x 3^m x m tables."""
    m = 7
    world = ref.FormulaWorld(32, m, spheres=[((16,) * m, 6.0)])
    tracemalloc.start()
    try:
        r = hdplan.plan(world, (2,) * m, (29,) * m, planner="hdi", alpha=0.5, **GUARD)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert r.success and r.hits >= 1, r.summary()
    assert r.checks == world.queries
    assert peak < 200e6, f"tracemalloc peak {peak / 1e6:.1f} MB"
