"""HD-I written for clarity, not speed: the reference that ``plan_hdi`` is compared with.

It follows docs/design.md, 8 literally: after every expansion every
OPEN node is re-scored with q = alpha * m + h, where m is found by walking both parent
chains back to the hit node, dropping the common part and adding up the step costs
of the rest (paper Fig. 8); the robot walks the tree route to every node it expands.
It also makes the choices that docs/design.md (section 12, "Decisions beyond") and
``plan_hdi``'s docstring document:

- candidates of an expanded node p: Free neighbours of p that the robot may step to
  and that are themselves neighbours (3^m - 1 sense) of an Obs neighbour of p
  (paper Fig. 7; cells outside the grid are Obs), taken in lexicographic offset order;
- when OPEN empties after c fell at a node whose look-ahead was blocked, the robot
  walks to the last such node and leaves from it; "no path" only when c never fell;
- ties in q (within 1e-9) go to the lower h, then to the node opened first;
- sensing: the straight phase senses the next cell of the segment (and, without
  corner cutting, the cells of the move's box); an expansion senses all in-grid
  neighbours of the expanded node; the look-ahead from a candidate senses the next
  ``lookahead`` segment steps (with their boxes); ``hdplan.plan`` senses start and
  goal before planning;
- without corner cutting a move needs every cell of its box Free.

Nothing here imports hdplan: the grid rules are rebuilt from the design page.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

Cell = tuple[int, ...]

LENGTH_TOL = 1e-6  # c "falls" only by more than this (path lengths are sums of roots)
Q_TIE = 1e-9  # two scores closer than this are a tie


# -- the grid, from the design page ---------------------------------------------------


def metric(a: Sequence[int], b: Sequence[int]) -> float:
    """Piecewise L2: |a - b| sorted decreasing, d = sum_k sqrt(k) (d_k - d_k+1)."""
    d = [*sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True), 0]
    total = 0.0
    for k in range(len(a)):
        total += math.sqrt(k + 1) * (d[k] - d[k + 1])
    return total


def step_cost(a: Sequence[int], b: Sequence[int]) -> float:
    """Euclidean length of the offset between two neighbouring cells."""
    return math.sqrt(sum(1 for x, y in zip(a, b, strict=True) if x != y))


def neighbours_of(c: Cell) -> list[Cell]:
    """All 3^m - 1 neighbours, in lexicographic order of the offset (-1 < 0 < 1)."""
    out = []
    for off in itertools.product((-1, 0, 1), repeat=len(c)):
        if any(off):
            out.append(tuple(x + d for x, d in zip(c, off, strict=True)))
    return out


def touching(a: Cell, b: Cell) -> bool:
    """Whether two distinct cells are neighbours (differ by at most 1 on every axis)."""
    return a != b and all(abs(x - y) <= 1 for x, y in zip(a, b, strict=True))


def segment_next(p: Cell, g: Cell) -> Cell:
    """Next cell of the digital segment p -> g: p + round(delta / max|delta|), halves away."""
    delta = [y - x for x, y in zip(p, g, strict=True)]
    big = max(abs(d) for d in delta)
    if big == 0:
        return p
    out = []
    for x, d in zip(p, delta, strict=True):
        r = math.floor(abs(d) / big + 0.5)
        out.append(x + (r if d >= 0 else -r))
    return tuple(out)


def box_between(a: Cell, b: Cell) -> list[Cell]:
    """Cells of the box spanned by neighbours a and b, a and b excluded.

    Listed by taking b's value on a subset of the changed axes, the subsets in
    binary counting order with the first changed axis as the most significant bit.
    """
    axes = [i for i in range(len(a)) if a[i] != b[i]]
    out = []
    for bits in itertools.product((0, 1), repeat=len(axes)):
        if 0 < sum(bits) < len(axes):
            c = list(a)
            for i, bit in zip(axes, bits, strict=True):
                if bit:
                    c[i] = b[i]
            out.append(tuple(c))
    return out


# -- what the robot knows --------------------------------------------------------------


class Knowledge:
    """The robot's map: a cell is learnt by sensing it, once; outside the grid is Obs."""

    def __init__(self, occupancy: npt.NDArray[np.bool_]) -> None:
        self._occ = occupancy
        self.shape = occupancy.shape
        self.sensed: dict[Cell, bool] = {}  # in first-sensed order

    def inside(self, c: Cell) -> bool:
        return all(0 <= x < n for x, n in zip(c, self.shape, strict=True))

    def obs(self, c: Cell) -> bool:
        if not self.inside(c):
            return True
        if c not in self.sensed:
            self.sensed[c] = bool(self._occ[c])
        return self.sensed[c]

    def may_step(self, a: Cell, b: Cell, corner_cutting: bool) -> bool:
        if self.obs(b):
            return False
        if corner_cutting:
            return True
        for c in box_between(a, b):
            if self.obs(c):
                return False
        return True


# -- the search tree, as the paper draws it (Fig. 8) -----------------------------------


class Tree:
    """Nodes are cells; each but the root (the hit node) has a parent pointer."""

    def __init__(self, root: Cell) -> None:
        self.root = root
        self.parent: dict[Cell, Cell | None] = {root: None}
        self.order: list[Cell] = [root]  # nodes in the order they were opened

    def chain(self, n: Cell) -> list[Cell]:
        """n, its parent, its parent's parent, ..., the root."""
        out = [n]
        while self.parent[out[-1]] is not None:
            p = self.parent[out[-1]]
            assert p is not None
            out.append(p)
        return out

    def route(self, a: Cell, b: Cell) -> list[Cell]:
        """The tree route a -> b: both chains back to the root, common part dropped."""
        ca, cb = self.chain(a), self.chain(b)
        while len(ca) > 1 and len(cb) > 1 and ca[-2] == cb[-2]:
            ca.pop()
            cb.pop()
        # ca[-1] == cb[-1] is now the lowest common ancestor.
        return ca + cb[-2::-1]

    def route_length(self, a: Cell, b: Cell) -> float:
        r = self.route(a, b)
        return math.fsum(step_cost(x, y) for x, y in itertools.pairwise(r))


# -- HD-I ------------------------------------------------------------------------------


@dataclasses.dataclass
class Run:
    """What the reference did, as plan_hdi reports it, plus its expansion order."""

    status: str  # "success" or "no_path"
    motion: list[Cell]
    path: list[Cell]
    targets: list[Cell]  # cells the robot headed for, in order (S_lb)
    expanded: list[Cell]
    hits: list[Cell]
    leaves: list[Cell]
    sensed: list[Cell]
    fallbacks: int = 0  # leaves from the closest node after OPEN emptied

    @property
    def N(self) -> int:
        return len(set(self.motion))

    @property
    def S(self) -> float:
        return math.fsum(step_cost(a, b) for a, b in itertools.pairwise(self.motion))

    @property
    def P(self) -> float:
        if self.status != "success":
            return 0.0
        return math.fsum(step_cost(a, b) for a, b in itertools.pairwise(self.path))

    @property
    def S_lb(self) -> float:
        return math.fsum(metric(a, b) for a, b in itertools.pairwise(self.targets))

    @property
    def checks(self) -> int:
        return len(self.sensed)


def hdi(
    occupancy: npt.NDArray[np.bool_],
    start: Cell,
    goal: Cell,
    *,
    alpha: float,
    lookahead: int,
    corner_cutting: bool,
) -> Run:
    """HD-I from start to goal on a map the robot learns only by sensing."""
    world = Knowledge(np.asarray(occupancy, dtype=bool))
    cc = corner_cutting
    assert not world.obs(start) and not world.obs(goal)  # hdplan.plan checks both first

    def free_ahead(n: Cell) -> bool:
        """The next `lookahead` cells from n toward the goal can be stepped through."""
        cur = n
        for _ in range(lookahead):
            if cur == goal:
                return True
            nxt = segment_next(cur, goal)
            if not world.may_step(cur, nxt, cc):
                return False
            cur = nxt
        return True

    motion, path, targets = [start], [start], [start]
    expanded: list[Cell] = []
    hits: list[Cell] = []
    leaves: list[Cell] = []
    robot = start
    c = metric(start, goal)

    fallbacks = 0

    def finish(status: str) -> Run:
        sensed = list(world.sensed)
        return Run(status, motion, path, targets, expanded, hits, leaves, sensed, fallbacks)

    while True:
        # Step 2: straight toward the goal until the next step is blocked.
        while robot != goal:
            nxt = segment_next(robot, goal)
            if not world.may_step(robot, nxt, cc):
                break
            robot = nxt
            motion.append(robot)
            path.append(robot)
            targets.append(robot)
        if robot == goal:
            return finish("success")
        hit = robot
        hits.append(hit)
        c = min(c, metric(hit, goal))

        # Step 3: a fresh search tree rooted at the hit node.
        tree = Tree(hit)
        open_list: list[Cell] = [hit]
        closed: set[Cell] = set()
        at = hit  # the tree node the robot stands on
        closest: Cell | None = None  # where c last fell with the look-ahead blocked
        leave: Cell | None = None
        while leave is None:
            # Step 4: OPEN empty.
            if not open_list:
                if closest is None:
                    return finish("no_path")
                walk = tree.route(at, closest)[1:]
                motion.extend(walk)
                targets.append(closest)
                path.extend(tree.chain(closest)[-2::-1])
                leaves.append(closest)
                robot = closest
                fallbacks += 1
                break

            # Step 5 with 6(d): score every OPEN node from where the robot stands.
            scores = {n: alpha * tree.route_length(at, n) + metric(n, goal) for n in open_list}
            best_q = min(scores.values())
            tied = [n for n in open_list if scores[n] <= best_q + Q_TIE]
            n_p = min(tied, key=lambda n: (metric(n, goal), tree.order.index(n)))
            open_list.remove(n_p)
            closed.add(n_p)
            expanded.append(n_p)
            motion.extend(tree.route(at, n_p)[1:])
            at = n_p
            targets.append(n_p)

            # Step 6: the candidates around n_p.
            around = neighbours_of(n_p)
            for n in around:
                if world.inside(n):
                    world.obs(n)  # an expansion senses every neighbour
            obstacles = [o for o in around if world.obs(o)]
            for n in around:
                if world.obs(n) or not any(touching(n, o) for o in obstacles):
                    continue  # not a Free neighbour next to an Obs neighbour
                if not world.may_step(n_p, n, cc):
                    continue
                if n in open_list or n in closed:
                    continue  # (its distance was compared with c when it was opened)
                if n == goal:  # (a)
                    motion.append(n)
                    targets.append(n)
                    path.extend([*tree.chain(n_p)[-2::-1], n])
                    return finish("success")
                d = metric(n, goal)
                fell = d < c - LENGTH_TOL
                if fell:  # (b)
                    c = d
                    if free_ahead(n):
                        motion.append(n)
                        targets.append(n)
                        path.extend([*tree.chain(n_p)[-2::-1], n])
                        leaves.append(n)
                        leave = n
                        robot = n
                        break
                # (c) open it under n_p.
                tree.parent[n] = n_p
                tree.order.append(n)
                open_list.append(n)
                if fell:
                    closest = n
