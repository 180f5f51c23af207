"""Property-based tests of the digital map's geometry (hdplan.grid), with Hypothesis.

Derandomized (the same examples on every run) with bounded example counts, so the
default test run stays fast and reproducible. The references are rebuilt from the
design page (docs/design.md, 1 and 3): Dijkstra on the empty grid, the Euclidean
length of an offset, Chebyshev adjacency.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from hdplan import grid

# The same examples on every run, no example database written, a bounded count.
seeded = settings(derandomize=True, database=None, max_examples=60, deadline=None)


def cells(m: int, lo: int = -6, hi: int = 6) -> st.SearchStrategy[tuple[int, ...]]:
    return st.tuples(*[st.integers(lo, hi)] * m)


def pairs(m_min: int = 2, m_max: int = 6, lo: int = -6, hi: int = 6) -> st.SearchStrategy:
    return st.integers(m_min, m_max).flatmap(
        lambda m: st.tuples(cells(m, lo, hi), cells(m, lo, hi))
    )


def dijkstra_on_empty_grid(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    """Shortest path a -> b on an empty box grid that holds both (plus a margin)."""
    lo = [min(x, y) - 1 for x, y in zip(a, b, strict=True)]
    shape = tuple(abs(x - y) + 3 for x, y in zip(a, b, strict=True))
    occ = np.zeros(shape, dtype=bool)
    sa = tuple(x - o for x, o in zip(a, lo, strict=True))
    sb = tuple(x - o for x, o in zip(b, lo, strict=True))
    return float(ref.shortest_lengths(occ, sa, True)[sb])


@settings(seeded, max_examples=40)
@given(pairs(2, 4, 0, 5))
def test_distance_equals_the_shortest_path_on_the_empty_grid(ab: tuple) -> None:
    a, b = ab
    assert math.isclose(grid.distance(a, b), dijkstra_on_empty_grid(a, b), abs_tol=1e-9)


@seeded
@given(pairs())
def test_distance_is_a_symmetric_metric_and_vectorised_agrees(ab: tuple) -> None:
    a, b = ab
    d = grid.distance(a, b)
    assert d == grid.distance(b, a)
    assert (d == 0) == (a == b)
    # Between the Chebyshev distance and the Euclidean length times sqrt(m)... and
    # exactly the Euclidean length when the offset is one of the 3^m - 1 neighbours.
    cheb = max(abs(x - y) for x, y in zip(a, b, strict=True))
    assert cheb - 1e-9 <= d <= cheb * math.sqrt(len(a)) + 1e-9
    if cheb == 1:
        assert math.isclose(d, ref.step_cost(a, b))
    assert math.isclose(float(grid.distances(np.array([a]), b)[0]), d, abs_tol=1e-9)


@seeded
@given(pairs(), st.data())
def test_distance_obeys_the_triangle_inequality(ab: tuple, data: st.DataObject) -> None:
    a, b = ab
    c = data.draw(cells(len(a)))
    assert grid.distance(a, b) <= grid.distance(a, c) + grid.distance(c, b) + 1e-9


@seeded
@given(pairs())
def test_each_segment_step_lowers_the_distance_by_exactly_its_cost(ab: tuple) -> None:
    p, g = ab
    steps = 0
    while p != g:
        nxt = grid.segment_step(p, g)
        assert nxt == ref.seg_step(p, g)
        assert ref.is_neighbour(p, nxt)
        cost = ref.step_cost(p, nxt)
        assert math.isclose(grid.move_cost(p, nxt), cost)
        assert math.isclose(grid.distance(p, g) - grid.distance(nxt, g), cost, abs_tol=1e-9)
        p, steps = nxt, steps + 1
    assert steps == max(abs(x - y) for x, y in zip(*ab, strict=True))
    assert grid.segment_step(g, g) == g


@seeded
@given(pairs(), st.integers(0, 20))
def test_segment_cells_are_the_first_k_steps_and_stop_at_the_goal(ab: tuple, k: int) -> None:
    p, g = ab
    walk, c = [], p
    while c != g and len(walk) < k:
        c = ref.seg_step(c, g)
        walk.append(c)
    assert grid.segment_cells(p, g, k) == walk


@seeded
@given(st.integers(2, 6), st.data())
def test_neighbours_and_move_costs_in_m_dimensions(m: int, data: st.DataObject) -> None:
    offs = grid.neighbour_offsets(m)
    assert len(offs) == 3**m - 1 == len(set(offs))
    assert list(offs) == sorted(offs)  # lexicographic
    assert set(offs) == set(itertools.product((-1, 0, 1), repeat=m)) - {(0,) * m}
    np.testing.assert_array_equal(grid.neighbour_offsets_array(m), np.array(offs))
    np.testing.assert_allclose(grid.offset_costs(m), [math.hypot(*o) for o in offs])
    c = data.draw(cells(m))
    o = data.draw(st.sampled_from(offs))
    n = tuple(x + d for x, d in zip(c, o, strict=True))
    assert math.isclose(grid.move_cost(c, n), math.sqrt(sum(d * d for d in o)))
    assert grid.move_cost(c, n) == grid.move_cost(n, c)


@seeded
@given(st.integers(2, 6), st.data())
def test_box_cells_are_the_corners_of_the_move_box(m: int, data: st.DataObject) -> None:
    a = data.draw(cells(m))
    o = data.draw(st.sampled_from(grid.neighbour_offsets(m)))
    b = tuple(x + d for x, d in zip(a, o, strict=True))
    box = list(grid.box_cells(a, b))
    assert len(box) == len(set(box)) == 2 ** sum(map(abs, o)) - 2
    assert sorted(box) == sorted(ref.box_corners(a, b))
    # The corner-cutting rule is symmetric: the box of a -> b is the box of b -> a.
    assert sorted(box) == sorted(grid.box_cells(b, a))


@seeded
@given(st.integers(2, 4), st.data())
def test_the_movement_rule_is_symmetric(m: int, data: st.DataObject) -> None:
    from hdplan.sensing import Sensor
    from hdplan.world import ArrayWorld

    seed = data.draw(st.integers(0, 2**16))
    occ = np.random.default_rng(seed).random((3,) * m) < 0.4
    sensor = Sensor(ArrayWorld(occ))
    a = data.draw(cells(m, 0, 2))
    b = data.draw(cells(m, 0, 2))
    if not ref.is_neighbour(a, b):
        return
    for cc in (True, False):
        forward = (not sensor.is_obs(a)) and sensor.can_move(a, b, cc)
        backward = (not sensor.is_obs(b)) and sensor.can_move(b, a, cc)
        assert forward == backward == ref.move_is_legal(occ, a, b, cc)


@seeded
@given(st.integers(1, 4).flatmap(lambda m: st.tuples(cells(m, -3, 6), cells(m, 1, 5))))
def test_in_grid(cs: tuple) -> None:
    c, shape = cs
    assert grid.in_grid(c, shape) == all(0 <= x < n for x, n in zip(c, shape, strict=True))


@seeded
@given(
    st.lists(st.integers(2, 6), min_size=1, max_size=1).flatmap(
        lambda ms: st.lists(st.sampled_from(grid.neighbour_offsets(ms[0])), max_size=12)
    )
)
def test_path_length_sums_the_move_costs(offs: list) -> None:
    m = len(offs[0]) if offs else 2
    path = [(0,) * m]
    for o in offs:
        path.append(tuple(x + d for x, d in zip(path[-1], o, strict=True)))
    assert math.isclose(grid.path_length(path), math.fsum(math.hypot(*o) for o in offs))
