"""Refinement rules compared on the cells lazy HD-I senses: today's 2^m-way split
against a binary split along one joint (a prototype, for the next rule's decision).

    python scripts/bench_refinement_rules.py                  # default scene, arm6 (6 joints)
    python scripts/bench_refinement_rules.py --limit 1000     # fewer arm6 cells

Today's rule (docs/certified.md, "Refinement") splits a cell that fails into its 2^m
children, down to K levels; the compiled certificate computes them until one decides
the cell. The prototype splits a failing piece in two along the planning joint whose
largest contribution to the bound (``CellBound.contributions``, max over geoms) is the
largest, among the joints halved fewer than K times, depth first; a piece halved K
times on every joint that still fails, or a child whose centre collides, makes the
cell Obs, as today. Both are counted in certificates computed per sensed cell, by what
decides the cell, and the verdicts are compared cell by cell. The prototype runs the
certificate's passes one cell at a time (its counts, not its speed, are the point).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import mujoco
import numpy as np

from hdplan.api import plan
from hdplan.targets import DEFAULT_RESOLUTION, default_scene, load_target

FREE, FAILS, COLLIDES = 0, 1, 2


def sensed_cells(target: Any) -> np.ndarray:
    """The centres [rad] of the cells lazy HD-I asks the certifier about, in order."""
    certifier = target.world.scene.certifier()
    asked: list[np.ndarray] = []
    classify = certifier.classify

    def spy(q: Any, hw: Any, **kw: Any) -> Any:
        asked.append(np.array(q))
        return classify(q, hw, **kw)

    certifier.classify = spy
    plan(target.world, target.start, target.goal, planner="hdi")
    certifier.classify = classify
    return np.concatenate(asked)


class Binary:
    """The prototype rule on one target's certifier (module doc)."""

    def __init__(self, target: Any, depth: int) -> None:
        self.certifier = target.world.scene.certifier()
        self.scene = target.scene
        self.depth = depth
        self.hw = target.grid.cell_size / 2
        self.model = self.certifier.models[0]
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = self.scene.hold_qpos

    def one(self, q: np.ndarray, hw: np.ndarray) -> tuple[int, np.ndarray | None]:
        """FREE, FAILS or COLLIDES, and per joint its largest contribution where FAILS."""
        centre, cert = self.certifier.classify(q[None], hw, depth=0)
        if centre[0]:
            return COLLIDES, None
        if not cert[0]:
            return FREE, None
        d = self.data
        d.qpos[self.scene.qpos_adr] = q
        mujoco.mj_kinematics(self.model, d)
        part = self.certifier.bound.contributions(
            d.geom_xpos[None], d.geom_xmat[None], d.xanchor[None], d.xaxis[None], hw
        )[0]
        return FAILS, part.max(axis=1)

    def classify(self, q: np.ndarray) -> tuple[str, bool, int]:
        """(what decides the cell, Obs, certificates computed)."""
        r, score = self.one(q, self.hw)
        if r != FAILS:
            return ("centre collides" if r == COLLIDES else "Free at depth 0"), r == COLLIDES, 1
        assert score is not None
        certs, obs = 1, False
        stack = [(q, np.zeros(len(q), dtype=np.int64), score)]
        while stack and not obs:
            piece, halved, score = stack.pop()
            room = halved < self.depth
            if not room.any():
                obs = True  # a leaf that fails
                break
            a = int(np.argmax(np.where(room, score, -np.inf)))
            halved = halved.copy()
            halved[a] += 1
            hw = self.hw / 2.0**halved
            for sign in (-1.0, 1.0):
                kid = piece.copy()
                kid[a] += sign * hw[a]
                rk, sk = self.one(kid, hw)
                certs += 1
                if rk == COLLIDES:
                    obs = True
                    break
                if rk == FAILS:
                    assert sk is not None
                    stack.append((kid, halved, sk))
        return ("Obs after refinement" if obs else "Free after refinement"), obs, certs


def compare(name: str, target: Any, depth: int, limit: int | None) -> None:
    cells = sensed_cells(target)[:limit]
    certifier = target.world.scene.certifier()
    binary = Binary(target, depth)
    rows: dict[str, list[tuple[int, int]]] = {}
    changed = 0
    for q in cells:
        before = certifier.computed
        _, today = certifier.classify(q[None], binary.hw, depth=depth)
        spent_today = certifier.computed - before
        kind, obs, spent = binary.classify(q)
        changed += obs != bool(today[0])
        rows.setdefault(kind, []).append((spent_today, spent))
    print(f"{name}, K = {depth}: {len(cells):,} sensed cells, verdicts that differ: {changed}")
    print(f"    {'decided by':<22} {'cells':>6}   certificates a cell: 2^m-way   binary")
    totals = [0, 0]
    for kind, pairs in sorted(rows.items()):
        a, b = sum(s for s, _ in pairs), sum(s for _, s in pairs)
        totals[0] += a
        totals[1] += b
        print(f"    {kind:<22} {len(pairs):>6,}   {a / len(pairs):>27.1f} {b / len(pairs):>8.1f}")
    print(f"    all: {totals[0]:,} certificates (2^m-way), {totals[1]:,} (binary), "
          f"ratio {totals[1] / totals[0]:.2f}")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--limit", type=int, default=3000, help="arm6 cells compared (default 3000)")
    args = p.parse_args(argv)
    scene = load_target(default_scene(), resolution=DEFAULT_RESOLUTION, cells="certified",
                        certify_depth=2)  # fmt: skip
    compare(f"default scene, l = {DEFAULT_RESOLUTION}", scene, 2, None)
    arm6 = load_target("arm6", resolution=7, joints="all", cells="certified", certify_depth=1)
    compare("arm6, all six joints, l = 7", arm6, 1, args.limit)
    return 0


if __name__ == "__main__":
    sys.exit(main())
