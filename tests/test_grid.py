"""The digital map's geometry (docs/design.md 1 and 3) against independent references."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.sparse.csgraph import dijkstra

import reference as ref
from hdplan import grid
from hdplan.errors import InvalidProblem


@pytest.mark.parametrize("m", [2, 3, 4, 5, 6])
def test_neighbour_offsets_are_the_3m_minus_1_unit_offsets(m: int) -> None:
    offs = grid.neighbour_offsets(m)
    assert len(offs) == 3**m - 1
    assert len(set(offs)) == len(offs)
    assert all(len(o) == m and any(o) and set(o) <= {-1, 0, 1} for o in offs)
    assert set(offs) == {tuple(int(x) for x in o) for o in ref.offsets(m)}
    arr = grid.neighbour_offsets_array(m)
    assert arr.shape == (3**m - 1, m)
    assert [tuple(r) for r in arr.tolist()] == list(offs)
    expected = np.sqrt((arr != 0).sum(axis=1))
    np.testing.assert_allclose(grid.offset_costs(m), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("m", [2, 3, 4, 5, 6])
def test_move_cost_is_root_of_changed_axes(m: int) -> None:
    a = (5,) * m
    for o in grid.neighbour_offsets(m):
        b = tuple(x + d for x, d in zip(a, o, strict=True))
        k = sum(1 for d in o if d)
        assert grid.move_cost(a, b) == pytest.approx(math.sqrt(k), abs=1e-12)
        assert grid.move_cost(a, b) == pytest.approx(ref.step_cost(a, b), abs=1e-12)


def test_move_cost_examples() -> None:
    assert grid.move_cost((0, 0), (0, 1)) == 1.0
    assert grid.move_cost((0, 0), (1, 1)) == pytest.approx(math.sqrt(2), abs=1e-12)
    assert grid.move_cost((0, 0, 0), (1, 1, 1)) == pytest.approx(math.sqrt(3), abs=1e-12)


def test_distance_formula_example() -> None:
    # |delta| = (3, 2, 1): one straight step, one face diagonal, one corner diagonal.
    expected = 1.0 * (3 - 2) + math.sqrt(2) * (2 - 1) + math.sqrt(3) * 1
    assert grid.distance((0, 0, 0), (3, -2, 1)) == pytest.approx(expected, abs=1e-12)
    assert grid.distance((4, 4), (4, 4)) == 0.0


@pytest.mark.parametrize(
    ("shape", "seed"), [((15, 17), 0), ((9, 8, 7), 1), ((5, 6, 4, 5), 2)], ids=["2d", "3d", "4d"]
)
def test_distance_equals_dijkstra_on_the_empty_grid(shape: tuple[int, ...], seed: int) -> None:
    rng = np.random.default_rng(seed)
    empty = np.zeros(shape, dtype=bool)
    graph = ref.grid_graph(empty, corner_cutting=True)
    assert graph.nnz == sum(len(ref.neighbour_cells(c, shape)) for c in np.ndindex(shape))
    cells = np.argwhere(~empty)
    sources = rng.choice(len(cells), size=6, replace=False)
    truth = dijkstra(graph, directed=True, indices=sources)
    for row, s in zip(truth, sources, strict=True):
        src = tuple(int(x) for x in cells[s])
        np.testing.assert_allclose(grid.distances(cells, src), row, rtol=0, atol=1e-9)
        for t in rng.choice(len(cells), size=40, replace=False):
            tgt = tuple(int(x) for x in cells[t])
            assert grid.distance(src, tgt) == pytest.approx(row[t], abs=1e-9)
            assert grid.distance(tgt, src) == pytest.approx(row[t], abs=1e-9)


@pytest.mark.parametrize("m", [2, 3, 4, 5, 6])
def test_distances_vectorised_equals_scalar(m: int) -> None:
    rng = np.random.default_rng(10 + m)
    cells = rng.integers(-100, 100, size=(200, m))
    goal = tuple(int(x) for x in rng.integers(-100, 100, size=m))
    vec = grid.distances(cells, goal)
    assert vec.shape == (200,)
    scalar = np.array([grid.distance(tuple(c), goal) for c in cells.tolist()])
    np.testing.assert_allclose(vec, scalar, rtol=0, atol=1e-9)


@pytest.mark.parametrize("m", [2, 3, 4, 5])
def test_segment_step_lowers_distance_by_its_cost_and_reaches_the_goal(m: int) -> None:
    rng = np.random.default_rng(20 + m)
    for _ in range(150):
        p = tuple(int(x) for x in rng.integers(-40, 40, size=m))
        g = tuple(int(x) for x in rng.integers(-40, 40, size=m))
        chebyshev = max(abs(a - b) for a, b in zip(p, g, strict=True))
        cur, steps = p, 0
        while cur != g:
            nxt = grid.segment_step(cur, g)
            assert nxt == ref.seg_step(cur, g)
            assert ref.is_neighbour(cur, nxt), (cur, nxt)
            drop = grid.distance(cur, g) - grid.distance(nxt, g)
            assert drop == pytest.approx(ref.step_cost(cur, nxt), abs=1e-9), (p, g, cur, nxt)
            cur, steps = nxt, steps + 1
            assert steps <= chebyshev
        assert steps == chebyshev
        assert grid.segment_step(g, g) == g


def test_segment_cells_stop_at_the_goal() -> None:
    assert grid.segment_cells((0, 0), (3, 1), 10) == [(1, 0), (2, 1), (3, 1)]
    assert grid.segment_cells((0, 0), (5, 5), 2) == [(1, 1), (2, 2)]
    assert grid.segment_cells((2, 2), (2, 2), 3) == []
    assert grid.segment_cells((0, 0), (5, 5), 0) == []


def test_segment_step_is_symmetric_in_signs() -> None:
    # delta (4, 2): 2/4 = 0.5 rounds away from zero on both sides.
    assert grid.segment_step((0, 0), (4, 2)) == (1, 1)
    assert grid.segment_step((0, 0), (-4, -2)) == (-1, -1)
    assert grid.segment_step((0, 0), (4, -2)) == (1, -1)


@pytest.mark.parametrize("m", [2, 3, 4, 5])
def test_box_cells_are_the_inner_corners_of_the_move_box(m: int) -> None:
    a = (3,) * m
    for o in grid.neighbour_offsets(m):
        b = tuple(x + d for x, d in zip(a, o, strict=True))
        got = list(grid.box_cells(a, b))
        k = sum(1 for d in o if d)
        assert len(got) == 2**k - 2
        assert len(set(got)) == len(got)
        assert set(got) == set(ref.box_corners(a, b))
        assert a not in got and b not in got


def test_box_cells_examples() -> None:
    assert sorted(grid.box_cells((0, 0), (1, 1))) == [(0, 1), (1, 0)]
    assert list(grid.box_cells((0, 0), (0, 1))) == []
    assert sorted(grid.box_cells((0, 0, 0), (1, 0, 1))) == [(0, 0, 1), (1, 0, 0)]
    corner = sorted(grid.box_cells((0, 0, 0), (1, 1, 1)))
    assert corner == sorted(set(itertools.product((0, 1), repeat=3)) - {(0, 0, 0), (1, 1, 1)})


def test_path_length_sums_move_costs() -> None:
    cells = [(0, 0), (1, 1), (1, 2), (2, 3)]
    assert grid.path_length(cells) == pytest.approx(1 + 2 * math.sqrt(2), abs=1e-12)
    assert grid.path_length([(0, 0)]) == 0.0
    assert grid.path_length([]) == 0.0


def test_in_grid_and_validate_cell() -> None:
    shape = (4, 5)
    assert grid.in_grid((0, 0), shape) and grid.in_grid((3, 4), shape)
    assert not grid.in_grid((4, 0), shape) and not grid.in_grid((0, -1), shape)
    assert grid.validate_cell(np.array([1, 2]), shape, "start") == (1, 2)
    with pytest.raises(InvalidProblem, match=r"start \(4, 0\) lies outside the grid"):
        grid.validate_cell((4, 0), shape, "start")
    with pytest.raises(InvalidProblem, match="has 3 coordinates but the map has 2"):
        grid.validate_cell((1, 1, 1), shape, "goal")
    with pytest.raises(InvalidProblem, match="must be a sequence of integers"):
        grid.validate_cell(("a", 1), shape, "goal")
