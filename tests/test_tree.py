"""SearchTree (binary-lifting LCA, route lengths, the robot's anchor) against naive
parent walking on random trees: deep chains, wide fans and mixed shapes, >= 10^4 nodes.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from hdplan.tree import SearchTree

STEP_COSTS = (1.0, math.sqrt(2.0), math.sqrt(3.0))


def random_parents(rng: np.random.Generator, n: int, shape: str) -> list[int]:
    """Parent of node i (< i) for i = 1..n-1; parents[0] = -1 for the root."""
    parents = [-1]
    tip = 0
    for i in range(1, n):
        if shape == "chain":  # one deep chain with a few short side branches
            if rng.random() < 0.97:
                p, tip = tip, i
            else:
                p = int(rng.integers(0, i))
        elif shape == "fan":  # most nodes hang off a handful of hubs
            p = int(rng.integers(0, min(i, 4)))
        else:  # mixed: recent nodes preferred, so depths of a few hundred
            p = max(0, i - 1 - int(rng.geometric(0.05)))
        parents.append(p)
    return parents


def build(rng: np.random.Generator, parents: list[int]) -> tuple[SearchTree, list[float]]:
    """The SearchTree of those parents (small initial capacity: it must grow) and costs."""
    tree = SearchTree((0,), capacity=2)
    steps = [0.0]
    for i in range(1, len(parents)):
        w = STEP_COSTS[int(rng.integers(3))]
        assert tree.add((i,), parents[i], w) == i
        steps.append(w)
    return tree, steps


def chain(parents: list[int], i: int) -> list[int]:
    out = [i]
    while parents[out[-1]] >= 0:
        out.append(parents[out[-1]])
    return out


def naive_lca(parents: list[int], a: int, b: int) -> int:
    above_a = set(chain(parents, a))
    return next(x for x in chain(parents, b) if x in above_a)


def naive_route(parents: list[int], a: int, b: int) -> list[int]:
    """a up to the LCA, then down to b."""
    c = naive_lca(parents, a, b)
    ca, cb = chain(parents, a), chain(parents, b)
    return ca[: ca.index(c) + 1] + cb[: cb.index(c)][::-1]


def naive_length(parents: list[int], steps: list[float], a: int, b: int) -> float:
    r = naive_route(parents, a, b)
    return math.fsum(steps[y] if parents[y] == x else steps[x] for x, y in itertools.pairwise(r))


@pytest.mark.parametrize("shape", ["chain", "fan", "mixed"])
def test_lca_and_route_lengths_equal_naive_parent_walking(shape: str) -> None:
    rng = np.random.default_rng(["chain", "fan", "mixed"].index(shape))
    n = 12_000
    parents = random_parents(rng, n, shape)
    tree, steps = build(rng, parents)
    assert len(tree) == n
    depth_max = max(len(chain(parents, i)) for i in range(0, n, 97)) - 1
    if shape == "chain":
        assert depth_max > 5000  # many lifting levels are exercised
    a = rng.integers(0, n, 300)
    b = rng.integers(0, n, 300)
    b[:20] = a[:20]  # a node with itself
    b[20:40] = [parents[x] if x else 0 for x in a[20:40]]  # with its parent
    want_lca = [naive_lca(parents, int(x), int(y)) for x, y in zip(a, b, strict=True)]
    assert tree.lca(a, b).tolist() == want_lca
    assert tree.lca(b, a).tolist() == want_lca
    want_len = [naive_length(parents, steps, int(x), int(y)) for x, y in zip(a, b, strict=True)]
    np.testing.assert_allclose(tree.route_lengths(a, b), want_len, rtol=0, atol=1e-9)
    # One node against many (broadcast), as BF's and A*'s S_route use it.
    got = tree.route_lengths(int(a[0]), b)
    want = [naive_length(parents, steps, int(a[0]), int(y)) for y in b]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def naive_lengths_from(
    parents: list[int], steps: list[float], a: int, bs: list[int]
) -> list[float]:
    """naive_length(a, b) for many b: walk each b up until it meets a's chain."""
    ca = chain(parents, a)
    up_from_a, walked = {}, 0.0
    for x in ca:
        up_from_a[x] = walked
        walked += steps[x]
    out = []
    for b in bs:
        walked = 0.0
        while b not in up_from_a:
            walked += steps[b]
            b = parents[b]
        out.append(walked + up_from_a[b])
    return out


@pytest.mark.parametrize("shape", ["chain", "fan", "mixed"])
def test_moving_the_anchor_walks_the_tree_route_and_scores_from_it(shape: str) -> None:
    rng = np.random.default_rng(10 + ["chain", "fan", "mixed"].index(shape))
    n = 10_000
    parents = random_parents(rng, n, shape)
    tree, steps = build(rng, parents)
    anchor = 0
    probe = rng.integers(0, n, 300)
    for target in [*rng.integers(0, n, 20).tolist(), 0, 0, int(n - 1)]:
        walked = tree.move_anchor(target)
        assert walked == naive_route(parents, anchor, target)
        anchor = target
        assert tree.anchor == anchor
        # on_path marks exactly the anchor's chain to the root.
        assert np.flatnonzero(tree.on_path[:n]).tolist() == sorted(chain(parents, anchor))
        want = naive_lengths_from(parents, steps, anchor, probe.tolist())
        np.testing.assert_allclose(tree.anchor_route_lengths(probe), want, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            tree.anchor_route_lengths(probe), tree.route_lengths(anchor, probe), atol=1e-9
        )


def test_path_to_root_membership_and_costs() -> None:
    rng = np.random.default_rng(3)
    parents = random_parents(rng, 2_000, "mixed")
    tree, steps = build(rng, parents)
    for i in rng.integers(0, len(parents), 50).tolist():
        assert tree.path_to_root(i) == chain(parents, i)
        assert tree.cost[i] == pytest.approx(math.fsum(steps[x] for x in chain(parents, i)))
        assert tree.depth[i] == len(chain(parents, i)) - 1
        assert tree.index[(i,)] == i and tree.cells[i] == (i,)
    assert (5,) in tree and (len(parents),) not in tree
    assert tree.path_to_root(0) == [0]
    assert tree.move_anchor(0) == [0]  # the anchor starts at the root


def test_growth_keeps_ancestor_tables_consistent() -> None:
    """A 1-node capacity tree grown to a 3000-deep chain: up[k, i] is the 2^k-th ancestor."""
    tree = SearchTree((0,), capacity=1)
    for i in range(1, 3000):
        tree.add((i,), i - 1, 1.0)
    up = tree.up
    assert up.shape[0] >= 12  # 2^11 < 2999
    for k in range(up.shape[0]):
        for i in (1, 7, 100, 2047, 2048, 2999):
            assert up[k, i] == max(0, i - (1 << k)), (k, i)
    assert tree.route_lengths(2999, np.array([0, 1500])).tolist() == [2999.0, 1499.0]
