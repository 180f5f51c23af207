"""HD-I on maps small enough to work out on paper, with the expected sequences written out.

Maps are drawn as rows (row 0 at the top), cells are (row, column), '#' is Obs, and
cells outside the map are Obs. d is the piecewise L2 distance to the goal:
d = (big - small) + sqrt(2) * small in 2-D. Each expected expansion sequence was worked
out by hand from docs/design.md 8 (the key steps are in the comments); both plan_hdi
and the reference HD-I (tests/reference_hdi.py) must produce it.
"""

from __future__ import annotations

import numpy as np
import pytest

import hdplan
import reference_hdi as rh

Cell = tuple[int, ...]


def grid(*rows: str) -> np.ndarray:
    return np.array([[ch == "#" for ch in row] for row in rows])


def run(occ: np.ndarray, s: Cell, g: Cell, **options: float) -> tuple[hdplan.PlanResult, rh.Run]:
    alpha, k = float(options["alpha"]), int(options["lookahead"])
    r = hdplan.plan(occ, s, g, planner="hdi", alpha=alpha, lookahead=k)
    want = rh.hdi(occ, s, g, alpha=alpha, lookahead=k, corner_cutting=True)
    assert r.motion == tuple(want.motion)
    assert r.expansions == len(want.expanded)
    return r, want


# A wall in column 4, rows 1-5; start (3,0), goal (3,8).
WALL = grid(
    ".........",
    "....#....",
    "....#....",
    "....#....",
    "....#....",
    "....#....",
    ".........",
)


@pytest.mark.parametrize(
    ("alpha", "expanded", "leave", "motion", "path"),
    [
        (
            0.03,
            [(3, 3), (2, 3), (4, 3), (5, 3), (6, 4)],
            (5, 5),
            [(3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (3, 3), (4, 3), (5, 3), (6, 4), (5, 5),
             (4, 6), (3, 7), (3, 8)],
            [(3, 0), (3, 1), (3, 2), (3, 3), (4, 3), (5, 3), (6, 4), (5, 5), (4, 6), (3, 7),
             (3, 8)],
        ),
        (
            0.9,
            [(3, 3), (2, 3), (1, 3), (0, 4)],
            (0, 5),
            [(3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (1, 3), (0, 4), (0, 5), (1, 6), (2, 7),
             (3, 8)],
            [(3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (1, 3), (0, 4), (0, 5), (1, 6), (2, 7),
             (3, 8)],
        ),
    ],
)  # fmt: skip
def test_alpha_decides_the_third_expansion(
    alpha: float, expanded: list[Cell], leave: Cell, motion: list[Cell], path: list[Cell]
) -> None:
    """Hit at (3,3) (next step (3,4) is Obs), c = 5.

    Expansion 1, (3,3): candidates (2,3) and (4,3), both d = 4 + sqrt2 = 5.414.
    Expansion 2, the tie goes to the node opened first, (2,3): it opens (1,3),
    d = 3 + 2 sqrt2 = 5.828. The robot stands on (2,3). OPEN:
      (4,3): m = 2 (via (3,3)), h = 5.414;   (1,3): m = 1, h = 5.828.
    Expansion 3: alpha 0.03: q = 5.474 vs 5.858, (4,3) (round the bottom);
                 alpha 0.9:  q = 7.214 vs 6.728, (1,3) (stay near, round the top).
    alpha 0.03 goes on with (5,3), then (6,4) (d = 1 + 3 sqrt2 = 5.243), whose
    candidate (5,5) has d = 1 + 2 sqrt2 = 3.83 < 5 and a free next step (4,6): leave.
    alpha 0.9 goes on with (0,4) (d = 5.243), whose candidate (0,5) has d = 3 sqrt2
    = 4.24 < 5 and a free next step (1,6): leave.
    """
    r, want = run(WALL, (3, 0), (3, 8), alpha=alpha, lookahead=1)
    assert want.expanded == expanded
    assert r.success and r.hit_nodes == ((3, 3),) and r.leave_nodes == (leave,)
    assert list(r.motion) == motion
    assert list(r.path) == path  # straight, the tree route hit -> leave, straight


def test_hit_and_leave_around_a_u_shaped_obstacle() -> None:
    """The robot runs into the bottom of a cup that opens toward it, searches the
    inside of the cup (nothing there is closer than the hit node), climbs out over
    the upper arm and leaves at (1,7), the first candidate with d < 5.

    Hit (4,5), c = d((4,5), (4,10)) = 5. (1,6) has d = 1 + 3 sqrt2 = 5.243, not
    below 5; (1,7) has d = 3 sqrt2 = 4.24, and its next step (2,8) is free.
    """
    cup = grid(
        "...........",
        "...........",
        "...####....",
        "......#....",
        "......#....",
        "......#....",
        "...####....",
        "...........",
        "...........",
    )
    r, want = run(cup, (4, 0), (4, 10), alpha=0.03, lookahead=1)
    assert want.expanded == [
        (4, 5), (3, 5), (5, 5), (5, 4), (3, 4), (3, 3), (5, 3), (5, 2), (3, 2), (2, 2),
        (1, 3), (1, 4), (1, 5), (1, 6),
    ]  # fmt: skip
    assert r.success and r.hit_nodes == ((4, 5),) and r.leave_nodes == ((1, 7),)
    # The selected path: straight to the hit, the tree route hit -> leave, straight on.
    assert list(r.path) == [
        (4, 0), (4, 1), (4, 2), (4, 3), (4, 4), (4, 5),
        (3, 5), (3, 4), (3, 3), (2, 2), (1, 3), (1, 4), (1, 5), (1, 6), (1, 7),
        (2, 8), (3, 9), (4, 10),
    ]  # fmt: skip
    # The motion walks the tree between expansions: back and forth inside the cup.
    assert r.motion[5:12] == ((4, 5), (3, 5), (4, 5), (5, 5), (5, 4), (5, 5), (4, 5))
    assert r.S > r.P + 10


def test_open_empties_around_an_enclosed_goal() -> None:
    """The goal (2,3) is walled in. Hit (2,1), c = 2. Every free cell (16 of them) is
    next to the ring or the map's edge, so each becomes a candidate; none has d < 2
    ((0,3) and (4,3) have exactly 2), so c never falls: when OPEN empties, no path.

    Expansion 1, (2,1): opens (1,1) and (3,1), d = 1 + sqrt2. Expansion 2, (1,1) (the
    tie goes to the earlier node): opens (0,1), d = 2 sqrt2, and (0,2), d = 1 + sqrt2.
    Expansion 3: q(0,2) = 2.414 + 0.03 sqrt2 < q(3,1) = 2.414 + 0.03 * 2: (0,2).
    """
    ring = grid(
        ".....",
        "..###",
        "..#.#",
        "..###",
        ".....",
    )
    r, want = run(ring, (2, 0), (2, 3), alpha=0.03, lookahead=1)
    assert want.expanded == [
        (2, 1), (1, 1), (0, 2), (0, 3), (0, 4), (3, 1), (4, 2), (4, 3), (4, 4), (4, 1),
        (0, 1), (0, 0), (1, 0), (2, 0), (3, 0), (4, 0),
    ]  # fmt: skip
    reachable = {tuple(c) for c in np.argwhere(~ring).tolist()} - {(2, 3)}
    assert sorted(want.expanded) == sorted(reachable)
    assert r.status is hdplan.Status.NO_PATH and r.path == () and r.P == 0
    assert r.hit_nodes == ((2, 1),) and r.leave_nodes == ()
    assert r.N == 16 and r.motion[-1] == (4, 0)


def test_the_lookahead_blocks_a_leave() -> None:
    """Hit (3,3), c = 5. Expansion 2, (2,3), meets candidate (1,4) with d = 2 + 2 sqrt2
    = 4.83 < 5: c falls. Its next step toward the goal is (2,5), which is Obs.

    lookahead 0: (1,4) is a leave node; the straight step (2,5) is blocked at once, so
    (1,4) is the second hit, and its candidate (1,5) (d = 1 + 2 sqrt2 = 3.83) leaves.
    lookahead 1: (1,4) is opened instead (the closest node so far) and expanded next
    (q = 4.83 + 0.03 sqrt2); its candidate (1,5) has a free next step (2,6): leave.
    The robot moves the same way; the hit and leave nodes differ.
    """
    occ = grid(
        ".........",
        ".........",
        "....##...",
        "....#....",
        "....#....",
        ".........",
        ".........",
    )
    motion = ((3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (1, 4), (1, 5), (2, 6), (3, 7), (3, 8))
    r0, want0 = run(occ, (3, 0), (3, 8), alpha=0.03, lookahead=0)
    assert want0.expanded == [(3, 3), (2, 3), (1, 4)]
    assert r0.hit_nodes == ((3, 3), (1, 4)) and r0.leave_nodes == ((1, 4), (1, 5))
    r1, want1 = run(occ, (3, 0), (3, 8), alpha=0.03, lookahead=1)
    assert want1.expanded == [(3, 3), (2, 3), (1, 4)]
    assert r1.hit_nodes == ((3, 3),) and r1.leave_nodes == ((1, 5),)
    assert r0.motion == r1.motion == motion
    assert r0.success and r1.success and r0.path == r1.path == motion
