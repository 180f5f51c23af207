"""A growing search tree with vectorised tree-route lengths.

HD-I re-scores every OPEN node at every expansion by the length of the tree route
between the robot's node and that node (docs/design.md, 8d). The route between a and
b is cost(a) + cost(b) - 2 cost(lca(a, b)); the lowest common ancestors of one node
with thousands of others are found at once by binary lifting over numpy arrays.
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

from hdplan.cellstore import grown
from hdplan.grid import Cell
from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

IntArray = npt.NDArray[np.intp]
NodeArray = npt.NDArray[np.int32]
# Node ids in the tree's own arrays (parent, depth, lifting table): 4 bytes each, the
# lifting table being the tree's bulk (one row per power of two up to the depth).
NODE = np.int32


class SearchTree:
    """Nodes are ints in insertion order; node 0 is the root.

    Args:
      root: The root's cell.
      capacity: Initial number of node slots (grows by doubling).
    """

    def __init__(self, root: Cell, capacity: int = 1024) -> None:
        self.cells: list[Cell] = [root]
        self.index: dict[Cell, int] = {root: 0}
        self._cap = max(2, capacity)
        self.parent = np.zeros(self._cap, dtype=NODE)
        self.depth = np.zeros(self._cap, dtype=NODE)
        self.cost = np.zeros(self._cap, dtype=np.float64)
        # up[k, i]: the 2^k-th ancestor of i (the root is its own parent).
        self.up = np.zeros((1, self._cap), dtype=NODE)
        # The anchor (where the robot stands) and the marks of its root path.
        self.anchor = 0
        self.on_path = np.zeros(self._cap, dtype=bool)
        self.on_path[0] = True
        # jump[i]: a skew-binary jump pointer (Myers 1983), for compiled code that adds
        # nodes itself without lifting rows (see reserve): an ancestor of i such that
        # walking jump or parent pointers reaches any ancestor in O(log depth) steps.
        self.jump = np.zeros(self._cap, dtype=NODE)

    @classmethod
    def from_parents(
        cls, cells: list[Cell], parent_ids: list[int], step_costs: list[float]
    ) -> SearchTree:
        """The tree of :meth:`add` called for cells[1:] in order, built at once.

        Args:
          cells: The nodes' cells; cells[0] is the root.
          parent_ids: Each node's parent id (< its own id); parent_ids[0] is ignored.
          step_costs: The cost of each node's move from its parent; [0] is ignored.
        """
        n = len(cells)
        tree = cls(cells[0], capacity=n + 1)
        tree.cells = list(cells)
        tree.index = {c: i for i, c in enumerate(cells)}
        depth = [0] * n
        cost = [0.0] * n
        for i in range(1, n):
            p = parent_ids[i]
            depth[i] = depth[p] + 1
            cost[i] = cost[p] + step_costs[i]
        cap = tree._cap
        tree.parent[:n] = parent_ids[:n]
        tree.parent[0] = 0
        tree.depth[:n] = depth
        tree.cost[:n] = cost
        levels = max(1, max(depth).bit_length())
        up = np.zeros((levels, cap), dtype=NODE)
        up[0] = tree.parent
        for k in range(1, levels):
            up[k] = up[k - 1][up[k - 1]]
        tree.up = up
        return tree

    def __len__(self) -> int:
        return len(self.cells)

    def __contains__(self, cell: Cell) -> bool:
        return cell in self.index

    def add(self, cell: Cell, parent: int, step_cost: float) -> int:
        """Add a node under ``parent`` reached by a move of ``step_cost``; return its id."""
        i = len(self.cells)
        if i == self._cap:
            self._grow()
        self.cells.append(cell)
        self.index[cell] = i
        self.parent[i] = parent
        d = int(self.depth[parent]) + 1
        self.depth[i] = d
        self.cost[i] = self.cost[parent] + step_cost
        if d >= (1 << self.up.shape[0]):
            self._add_level()
        _fill_lifting(self.up, i, parent)
        return i

    def reserve(self, size: int, depth: int | None = None) -> None:
        """Room for ``size`` nodes, and lifting rows for a node at ``depth`` (None: none).

        For compiled code that adds nodes to the arrays itself (HD-I's expansion on
        flat ids, :mod:`hdplan.kernels.hdi`, which fills parent, depth, cost
        and :attr:`jump` instead of lifting rows): it keeps the cells elsewhere, so
        :attr:`cells`, :attr:`index` and ``len()`` then know only the root.
        """
        while size > self._cap:
            self._grow()
        while depth is not None and depth >= (1 << self.up.shape[0]):
            self._add_level()

    def lca(self, a: IntArray, b: IntArray) -> IntArray:
        """Lowest common ancestors of node pairs (a[i], b[i])."""
        a = np.asarray(a, dtype=np.intp).copy()
        b = np.asarray(b, dtype=np.intp).copy()
        a, b = np.broadcast_arrays(a, b)
        a, b = a.copy(), b.copy()
        da, db = self.depth[a], self.depth[b]
        swap = da < db
        a[swap], b[swap] = b[swap], a[swap].copy()
        diff = np.abs(da - db)
        up = self.up
        for k in range(up.shape[0]):
            bit = ((diff >> k) & 1).astype(bool)
            if bit.any():
                a[bit] = up[k, a[bit]]
        same = a == b
        for k in range(up.shape[0] - 1, -1, -1):
            ua, ub = up[k, a], up[k, b]
            ne = ua != ub
            a[ne] = ua[ne]
            b[ne] = ub[ne]
        return np.where(same, a, up[0, a])

    def move_anchor(self, node: int) -> list[int]:
        """Move the anchor to ``node``; return the tree route walked (ids, both ends)."""
        route = _move_anchor(self.parent, self.on_path, self.anchor, node)
        self.anchor = node
        return list(route.tolist())

    def anchor_route_lengths(self, b: IntArray) -> npt.NDArray[np.float64]:
        """Lengths of the tree routes from the anchor to each node of b.

        The lowest common ancestor of the anchor and x is the deepest ancestor of
        x on the anchor's root path: lift x by binary lifting while the ancestor
        reached is off that path (three array operations per level).
        """
        x = np.asarray(b, dtype=np.intp)
        on_path, up = self.on_path, self.up
        lca = x.copy()
        off = ~on_path[lca]
        if off.any():
            y = lca[off]
            # Jumps longer than the deepest node reach the root, which is on the path.
            top = min(up.shape[0], int(self.depth[y].max()).bit_length())
            for k in range(top - 1, -1, -1):
                z = up[k, y]
                lift = ~on_path[z]
                y = np.where(lift, z, y)
            lca[off] = up[0, y]
        cost = self.cost
        return np.asarray(cost[self.anchor] + cost[x] - 2.0 * cost[lca], dtype=np.float64)

    def route_lengths(self, a: IntArray | int, b: IntArray) -> npt.NDArray[np.float64]:
        """Lengths of the tree routes between node pairs (broadcast a against b)."""
        a_arr, b_arr = np.broadcast_arrays(np.asarray(a, dtype=np.intp), np.asarray(b))
        c = self.lca(a_arr, b_arr)
        cost = self.cost
        return np.asarray(cost[a_arr] + cost[b_arr] - 2.0 * cost[c], dtype=np.float64)

    def path_to_root(self, i: int) -> list[int]:
        """Node ids from i up to the root, both included."""
        out = [i]
        parent = self.parent
        while i != 0:
            i = int(parent[i])
            out.append(i)
        return out

    def _grow(self) -> None:
        cap = self._cap * 2
        # Zeroed arrays, filled up to the old size: the pages past it are mapped only
        # when nodes are written there.
        self.parent = grown(self.parent, cap)
        self.depth = grown(self.depth, cap)
        self.cost = grown(self.cost, cap)
        up = np.zeros((self.up.shape[0], cap), dtype=NODE)
        up[:, : self._cap] = self.up
        self.up = up
        on_path = np.zeros(cap, dtype=bool)
        on_path[: self._cap] = self.on_path
        self.on_path = on_path
        self.jump = grown(self.jump, cap)
        self._cap = cap

    def _add_level(self) -> None:
        prev = self.up[-1]
        self.up = np.vstack([self.up, prev[prev]])


# -- compiled parts (integer bookkeeping only: nothing here rounds) ----------------------


@numba.njit(cache=True, nogil=True)
def _fill_lifting(up: NodeArray, i: int, parent: int) -> None:  # pragma: no cover - compiled
    """up[k, i] = the 2^k-th ancestor of the new node i."""
    a = parent
    up[0, i] = a
    for k in range(1, up.shape[0]):
        a = up[k - 1, a]
        up[k, i] = a


@numba.njit(cache=True, nogil=True)
def _move_anchor(
    parent: NodeArray, on_path: npt.NDArray[np.bool_], anchor: int, node: int
) -> IntArray:  # pragma: no cover - compiled
    """Re-mark the anchor's root path for ``node``; the tree route walked, both ends."""
    # node up to the first ancestor on the anchor's path (the LCA), then anchor up to it.
    n_down = 1
    x = node
    while not on_path[x]:
        x = parent[x]
        n_down += 1
    lca = x
    n_up = 1
    x = anchor
    while x != lca:
        x = parent[x]
        n_up += 1
    route = np.empty(n_up + n_down - 1, dtype=np.intp)
    x = anchor
    for j in range(n_up - 1):
        route[j] = x
        on_path[x] = False
        x = parent[x]
    route[n_up - 1] = lca
    x = node
    for j in range(n_down - 1):
        route[n_up + n_down - 2 - j] = x
        on_path[x] = True
        x = parent[x]
    return route
