"""plan_hdi against the clear reference HD-I (tests/reference_hdi.py), step by step.

Same status, same motion cell by cell, same path, same N, S, S_lb, P, collision checks
and the same sensed cells, on 304 seeded random problems in 2-D, 3-D and 4-D, under
both corner rules, alpha in {0.03, 0.2, 0.5, 0.9} and lookahead in {0, 1, 3}; one
problem in four has its goal walled in, so that OPEN empties (no path).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import hdplan
import reference as ref
import reference_hdi as rh

ALPHAS = [0.03, 0.2, 0.5, 0.9]
LOOKAHEADS = [0, 1, 3]
SHAPES = {2: (11, 13), 3: (5, 6, 5), 4: (4, 4, 4, 4)}
DENSITY = {2: 0.3, 3: 0.3, 4: 0.3}
# 2 corner rules x 4 alphas x (15 + 14 + 9) = 304 problems.
PER_CASE = {2: 15, 3: 14, 4: 9}


def problems(ndim: int, seed: int, n: int) -> list[tuple[np.ndarray, tuple, tuple]]:
    """n random maps with two free cells; every fourth has the goal walled in."""
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, tuple, tuple]] = []
    while len(out) < n:
        occ = ref.random_map(rng, SHAPES[ndim], DENSITY[ndim])
        if (~occ).sum() < 2:
            continue
        s, g = ref.pick_free(rng, occ)
        if len(out) % 4 == 3:
            if ref.is_neighbour(s, g):
                continue
            for nb in ref.neighbour_cells(g, occ.shape):
                occ[nb] = True
        out.append((occ, s, g))
    return out


def first_difference(a: tuple, b: list) -> str:
    for i, (x, y) in enumerate(itertools.zip_longest(a, b)):
        if x != y:
            return f"motion differs first at step {i}: plan_hdi {x}, reference {y}"
    return "motions equal"


def compare(occ: np.ndarray, s: tuple, g: tuple, alpha: float, k: int, cc: bool) -> rh.Run:
    """Run both on one problem and assert they did the same thing; return the reference."""
    world = ref.RecordingWorld(occ)
    r = hdplan.plan(world, s, g, planner="hdi", corner_cutting=cc, alpha=alpha, lookahead=k)
    want = rh.hdi(occ, s, g, alpha=alpha, lookahead=k, corner_cutting=cc)
    what = f"start {s} goal {g} alpha {alpha} lookahead {k} cc {cc}"
    assert r.status.value == want.status, what
    assert r.motion == tuple(want.motion), f"{what}: {first_difference(r.motion, want.motion)}"
    assert r.expansions == len(want.expanded), what
    assert r.hit_nodes == tuple(want.hits), what
    assert r.leave_nodes == tuple(want.leaves), what
    assert r.path == (tuple(want.path) if want.status == "success" else ()), what
    assert r.N == want.N, what
    assert r.S == pytest.approx(want.S, abs=ref.TOL), what
    assert r.S_route == pytest.approx(want.S, abs=ref.TOL), what
    assert r.S_lb == pytest.approx(want.S_lb, abs=ref.TOL), what
    assert r.P == pytest.approx(want.P, abs=ref.TOL), what
    assert r.checks == want.checks, what
    assert len(world.asked) == len(set(world.asked)), f"{what}: a cell was checked twice"
    assert set(world.asked) == set(want.sensed), f"{what}: sensed other cells"
    return want


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("corner_cutting", [True, False], ids=["cc", "nocc"])
@pytest.mark.parametrize("ndim", [2, 3, 4])
def test_plan_hdi_does_what_the_reference_hdi_does(
    ndim: int, corner_cutting: bool, alpha: float
) -> None:
    seed = 1000 * ndim + 10 * ALPHAS.index(alpha) + corner_cutting
    outcomes = {"success": 0, "no_path": 0}
    searched = fallbacks = 0
    for i, (occ, s, g) in enumerate(problems(ndim, seed, PER_CASE[ndim])):
        want = compare(occ, s, g, alpha, LOOKAHEADS[i % 3], corner_cutting)
        outcomes[want.status] += 1
        searched += bool(want.expanded)
        fallbacks += want.fallbacks
    # The sample exercises both outcomes and the boundary search itself.
    assert outcomes["success"] >= 2 and outcomes["no_path"] >= 2, outcomes
    assert searched >= PER_CASE[ndim] // 2, searched
    assert fallbacks >= 1  # OPEN emptied after c fell: the robot left from the closest node
