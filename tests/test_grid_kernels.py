"""The compiled searches' exact parts against plain references, and FlatCells.

The compiled A*/BF on a known grid (:mod:`hdplan.kernels.grid`) sum S_lb, S_route
and P with their own exact summation (:mod:`hdplan.kernels.metric`), find the visit
tree's lowest common ancestors with
Tarjan's offline algorithm, and hand their visited cells over as flat ids
(:class:`hdplan.result.FlatCells`). Each is checked here against an independent
reference: ``math.fsum``, a naive walk up the tree, the tuple of the cells.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

import hdplan
from hdplan.kernels import metric
from hdplan.result import FlatCells, PlanResult


def _hard_sums(rng: np.random.Generator) -> list[np.ndarray]:
    """Seeded arrays where a float sum goes wrong: wide exponents, cancellation,
    exact halfway cases, subnormals, route-like cost differences."""
    out: list[np.ndarray] = [np.zeros(0), np.array([-0.0]), np.array([5e-324, -5e-324])]
    for t in range(900):
        n = int(rng.integers(1, 60))
        kind = t % 6
        if kind == 0:
            a = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)
        elif kind == 1:
            a = rng.normal(size=n) * 10.0 ** rng.integers(-20, 20, size=n)
            a = np.concatenate([a, -a[::-1] * (1 + 1e-16)])
        elif kind == 2:  # 2^53 + 1 + (0 or a tiny push either way): round half to even
            b = 2.0 ** int(rng.integers(-60, 60))
            tiny = b * float(rng.choice([0.0, 2.0**-60, -(2.0**-60)]))
            a = rng.permutation([b * 2.0**53, b, tiny, 0.0])
        elif kind == 3:
            a = rng.integers(-(2**40), 2**40, size=n) * 5e-324  # subnormals
        elif kind == 4:
            x = rng.normal(size=n) * 1e300
            a = np.concatenate([x, -x, rng.normal(size=3) * 1e-300])
        else:
            c = np.cumsum(np.sqrt(rng.integers(1, 4, size=n + 1).astype(float)))
            a = c[:-1] + c[1:] - 2.0 * c[rng.integers(0, n, size=n)]
        out.append(np.asarray(a, dtype=np.float64))
    return out


def test_fsum_kernel_is_math_fsum() -> None:
    """The kernels' exact sum rounds as math.fsum does, sign of zero included."""
    for a in _hard_sums(np.random.default_rng(12)):
        want = math.fsum(a.tolist())
        got = metric.fsum(a)
        assert got == want and math.copysign(1, got) == math.copysign(1, want), a.tolist()
    assert math.isnan(metric.fsum(np.array([1.0, math.inf])))


def _naive_lca(parent: list[int], a: int, b: int) -> int:
    seen = set()
    while a >= 0:
        seen.add(a)
        a = parent[a]
    while b not in seen:
        b = parent[b]
    return b


@pytest.mark.parametrize("seed", range(6))
def test_consecutive_lcas_match_a_naive_walk(seed: int) -> None:
    """lca(visit i, visit i + 1) for random trees whose parents come first: as walking up."""
    rng = np.random.default_rng(seed)
    for n in (0, 1, 2, 3, 10, 200):
        # seed 0: a path (deep); 1: a star; others: random recent parents (A*-like)
        if seed == 0:
            parent = [i - 1 for i in range(n)]
        elif seed == 1:
            parent = [-1] + [0] * (n - 1)
        else:
            parent = [-1] + [int(rng.integers(max(0, i - 20), i)) for i in range(1, n)]
        want = [_naive_lca(parent, i, i + 1) for i in range(n - 1)]
        for index in (np.int32, np.int64):
            work = np.empty((3, n), dtype=index)
            got = metric.consecutive_lcas(np.asarray(parent, dtype=np.int64), work).tolist()
            assert got == want, (seed, n, index)


def test_flat_cells_read_as_the_tuple_of_their_cells() -> None:
    """FlatCells: indexing, slices, iteration, equality both ways, hash, repr, +,
    pickle, copies and np.asarray, as the tuple of its cells."""
    shape = (4, 5, 3)
    ids = np.array([0, 7, 59, 13, 7], dtype=np.int64)
    cells = tuple(tuple(int(x) for x in np.unravel_index(i, shape)) for i in ids)
    fc = FlatCells(ids, shape)
    ids[0] = 1  # its own copy
    assert len(fc) == 5 and fc[2] == (3, 4, 2) and fc[-1] == cells[-1] and fc[1:3] == cells[1:3]
    assert list(fc) == list(cells) and (3, 4, 2) in fc and (3, 4, 1) not in fc
    assert fc == cells and cells == fc and fc != cells[:-1] and fc != list(cells)
    assert fc == FlatCells(ids=[0, 7, 59, 13, 7], shape=shape)
    assert fc != FlatCells([0, 7, 59, 13, 8], shape)
    assert FlatCells([5], (2, 3)) == FlatCells([5], (6, 3)) == ((1, 2),) != FlatCells([5], (6, 1))
    assert hash(fc) == hash(cells) and repr(fc) == repr(cells) and str(fc) == str(cells)
    more = ((9, 9, 9),)
    assert fc + more == (*cells, *more) and more + fc == (*more, *cells)
    assert pickle.loads(pickle.dumps(fc)) == cells and copy.deepcopy(fc) == cells
    assert fc.count(cells[1]) == 2 and fc.index(cells[3]) == 3
    arr = np.asarray(fc)
    assert arr.dtype == np.int64 and arr.tolist() == [list(c) for c in cells]
    assert not fc.ids.flags.writeable


def test_known_grid_result_visited_is_flat_and_round_trips() -> None:
    """The compiled A* result keeps its visited cells as flat ids, and still
    compares, serialises and replaces as before (asdict, to_dict/from_dict, replace)."""
    rng = np.random.default_rng(3)
    occ = rng.random((30, 30)) < 0.25
    occ[0, 0] = occ[-1, -1] = False
    r = hdplan.plan(occ, (0, 0), (29, 29), planner="astar", eager=True, check_endpoints=False)
    assert isinstance(r.visited, FlatCells) and r.N == len(r.visited) > 1
    as_tuple = tuple(r.visited)
    back = PlanResult.from_dict(r.to_dict())
    assert back == r and back.visited == as_tuple and isinstance(back.visited, tuple)
    assert dataclasses.asdict(r)["visited"] == as_tuple
    assert dataclasses.replace(r, wall_time=0.0).visited == as_tuple
