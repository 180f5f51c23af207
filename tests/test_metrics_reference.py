"""The metrics of BF, A* and Class1 recomputed by references (docs/design.md, 4).

S_lb and S_route are recomputed from the expansion order by walking parent chains
(the parents rebuilt independently: a reference BF; for A*, the earliest-expanded
neighbour that gives the shortest distance); N and collision checks are recounted
from a world that records every cell it is asked about.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import hdplan
import reference as ref
import reference_hdi as rh

Cell = tuple[int, ...]


def problems(seed: int, shape: tuple[int, ...], n: int) -> list[tuple[np.ndarray, Cell, Cell]]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        occ = ref.random_map(rng, shape, [0.15, 0.3, 0.4][len(out) % 3])
        if (~occ).sum() >= 2:
            s, g = ref.pick_free(rng, occ)
            out.append((occ, s, g))
    return out


def reference_bf(occ: np.ndarray, s: Cell, g: Cell, cc: bool) -> tuple[str, list, dict]:
    """Greedy best-first (docs/design.md 5): pop the lowest h, ties to the earliest
    generated; neighbours generated in lexicographic order; goal test at generation."""
    world = rh.Knowledge(occ)
    parents: dict[Cell, Cell | None] = {s: None}
    open_list = [(rh.metric(s, g), 0, s)]
    generated = 1
    expanded: list[Cell] = []
    while open_list:
        best = min(open_list)
        open_list.remove(best)
        p = best[2]
        expanded.append(p)
        for n in rh.neighbours_of(p):
            if n in parents or not world.may_step(p, n, cc):
                continue
            parents[n] = p
            if n == g:
                return "success", expanded, parents
            open_list.append((rh.metric(n, g), generated, n))
            generated += 1
    return "no_path", expanded, parents


def astar_visit_parents(
    occ: np.ndarray, order: tuple[Cell, ...], cc: bool, dist: np.ndarray
) -> dict[Cell, Cell | None]:
    """Each expanded node's pointer when A* expanded it: among the neighbours expanded
    before it, the first (in expansion order) giving the shortest distance."""
    parents: dict[Cell, Cell | None] = {order[0]: None}
    rank = {c: i for i, c in enumerate(order)}
    for i, e in enumerate(order[1:], start=1):
        best: tuple[float, int] | None = None
        earlier = [n for n in ref.neighbour_cells(e, occ.shape) if rank.get(n, i) < i]
        for n in sorted(earlier, key=rank.__getitem__):
            if ref.move_is_legal(occ, n, e, cc):
                via = float(dist[n]) + ref.step_cost(n, e)
                if best is None or via < best[0] - 1e-9:
                    best = (via, rank[n])
        assert best is not None, f"{e} was expanded before any of its neighbours"
        assert best[0] == pytest.approx(float(dist[e]), abs=ref.TOL)  # A* expands at g*
        parents[e] = order[best[1]]
    return parents


def walked_along_tree(visits: list[Cell], parents: dict[Cell, Cell | None]) -> float:
    """Consecutive visits travelled along the tree: both chains walked to their meeting."""
    tree = rh.Tree(visits[0])
    tree.parent = dict(parents)
    return math.fsum(tree.route_length(a, b) for a, b in itertools.pairwise(visits))


def straight(visits: list[Cell]) -> float:
    return math.fsum(rh.metric(a, b) for a, b in itertools.pairwise(visits))


def check_recorded(world: ref.RecordingWorld, r: hdplan.PlanResult) -> None:
    assert len(world.asked) == len(set(world.asked)), "a cell was checked twice"
    assert r.checks == len(set(world.asked))


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("shape", [(14, 17), (6, 7, 6), (4, 5, 4, 4)])
def test_bf_expansion_order_and_metrics_equal_the_reference(
    shape: tuple[int, ...], corner_cutting: bool
) -> None:
    for occ, s, g in problems(len(shape) * 7 + corner_cutting, shape, 12):
        world = ref.RecordingWorld(occ)
        r = hdplan.plan(world, s, g, planner="bf", corner_cutting=corner_cutting)
        status, expanded, parents = reference_bf(occ, s, g, corner_cutting)
        assert r.status.value == status
        assert r.visited == tuple(expanded)
        visits = expanded + ([g] if status == "success" else [])
        assert r.S_lb == pytest.approx(straight(visits), abs=ref.TOL)
        assert r.S == r.S_lb
        assert r.S_route == pytest.approx(walked_along_tree(visits, parents), abs=ref.TOL)
        assert r.S_route >= r.S_lb - ref.TOL
        assert r.N == r.expansions == len(expanded)
        check_recorded(world, r)
        sensed = {s, g}.union(*(ref.neighbour_cells(c, occ.shape) for c in expanded))
        assert set(world.asked) == sensed


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("shape", [(14, 17), (6, 7, 6), (4, 5, 4, 4)])
def test_astar_metrics_recomputed_from_its_expansion_order(
    shape: tuple[int, ...], corner_cutting: bool
) -> None:
    for occ, s, g in problems(len(shape) * 11 + corner_cutting, shape, 12):
        world = ref.RecordingWorld(occ)
        r = hdplan.plan(world, s, g, planner="astar", corner_cutting=corner_cutting)
        dist = ref.shortest_lengths(occ, s, corner_cutting)
        order = r.visited
        assert r.success == (not math.isinf(dist[g]))
        # Expanded in non-decreasing f = g* + h (a consistent heuristic), each once.
        f = [float(dist[c]) + rh.metric(c, g) for c in order]
        assert all(b >= a - ref.TOL for a, b in itertools.pairwise(f))
        assert len(set(order)) == len(order) == r.N == r.expansions
        if r.success:
            assert order[-1] == g
            # Every node with f below the optimum is expanded before the goal.
            below = {
                c
                for c in map(tuple, ref.free_cells(occ).tolist())
                if float(dist[c]) + rh.metric(c, g) < float(dist[g]) - ref.TOL
            }
            assert below <= set(order)
        else:  # no path: the whole component of the start was expanded
            assert set(order) == {c for c in map(tuple, np.argwhere(np.isfinite(dist)).tolist())}
        parents = astar_visit_parents(occ, order, corner_cutting, dist)
        assert r.S_lb == pytest.approx(straight(list(order)), abs=ref.TOL)
        assert r.S == r.S_lb
        assert r.S_route == pytest.approx(walked_along_tree(list(order), parents), abs=ref.TOL)
        check_recorded(world, r)
        sensed_around = order[:-1] if r.success else order  # the goal is not expanded
        sensed = {s, g}.union(*(ref.neighbour_cells(c, occ.shape) for c in sensed_around))
        assert set(world.asked) == sensed


@pytest.mark.parametrize("planner", ["bf", "astar"])
def test_eager_model_based_checks_every_cell_once(planner: str) -> None:
    for occ, s, g in problems(5, (9, 11), 4):
        world = ref.RecordingWorld(occ)
        r = hdplan.plan(world, s, g, planner=planner, eager=True)
        assert sorted(world.asked) == sorted(map(tuple, np.argwhere(occ | ~occ).tolist()))
        assert r.checks == occ.size


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("direction", ["cw", "ccw"])
def test_class1_metrics_recounted_from_its_motion_and_a_recording_world(
    direction: str, corner_cutting: bool
) -> None:
    traced = 0
    for occ, s, g in problems(60 + corner_cutting, (16, 19), 30):
        world = ref.RecordingWorld(occ)
        r = hdplan.plan(
            world, s, g, planner="class1", direction=direction, corner_cutting=corner_cutting
        )
        length = ref.length(r.motion)
        assert r.S == pytest.approx(length, abs=ref.TOL)
        assert r.S_lb == pytest.approx(length, abs=ref.TOL)
        assert r.S_route == pytest.approx(length, abs=ref.TOL)
        assert r.visited == tuple(dict.fromkeys(r.motion))
        assert r.N == len(set(r.motion))
        if r.success:
            assert r.P == pytest.approx(length, abs=ref.TOL)
        assert ref.first_illegal_move(occ, r.motion, corner_cutting) is None
        check_recorded(world, r)
        traced += r.hits > 0
    assert traced >= 10  # most problems trace a boundary


@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
def test_class1_cw_on_a_map_is_ccw_on_its_mirror_image(corner_cutting: bool) -> None:
    """Mirroring the columns turns clockwise tracing into counter-clockwise tracing."""
    differ = 0
    for occ, s, g in problems(70 + corner_cutting, (16, 19), 30):
        cols = occ.shape[1]

        def mirror(c: Cell, cols: int = cols) -> Cell:
            return (c[0], cols - 1 - c[1])

        cw = hdplan.plan(occ, s, g, planner="class1", direction="cw", corner_cutting=corner_cutting)
        ccw = hdplan.plan(
            occ[:, ::-1].copy(),
            mirror(s),
            mirror(g),
            planner="class1",
            direction="ccw",
            corner_cutting=corner_cutting,
        )
        assert ccw.status is cw.status
        assert ccw.motion == tuple(mirror(c) for c in cw.motion)
        other = hdplan.plan(
            occ, s, g, planner="class1", direction="ccw", corner_cutting=corner_cutting
        )
        differ += other.motion != cw.motion
    assert differ >= 5  # the orientation matters on these maps
