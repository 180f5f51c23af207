"""An independent move graph on grids with circular axes, for the wrap tests.

Nothing here imports hdplan: the graph is built from the design page's rules
(docs/design.md, 1) with the seam made explicit: on a circular axis of n cells,
index n - 1 and index 0 are neighbours; on a line, cells outside are Obs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra

Cell = tuple[int, ...]


def _step(c: Sequence[int], o: Sequence[int], shape: Sequence[int], periodic: Sequence[bool]):
    out = []
    for x, d, n, p in zip(c, o, shape, periodic, strict=True):
        y = x + d
        if p:
            y %= n
        elif not 0 <= y < n:
            return None
        out.append(y)
    return tuple(out)


def torus_graph(
    occupancy: npt.NDArray[np.bool_], periodic: Sequence[bool], corner_cutting: bool
) -> sp.csr_matrix:
    """Edges a -> b of weight |offset|_2 between free neighbours, across seams.

    Without corner cutting every corner of the move's box (taken across the seam
    too) must be free.
    """
    occ = np.asarray(occupancy, dtype=bool)
    shape, m = occ.shape, occ.ndim
    offs = [o for o in itertools.product((-1, 0, 1), repeat=m) if any(o)]
    rows, cols, vals = [], [], []
    for c in map(tuple, np.argwhere(~occ)):
        for o in offs:
            b = _step(c, o, shape, periodic)
            if b is None or occ[b]:
                continue
            if not corner_cutting:
                axes = [i for i, v in enumerate(o) if v]
                ok = True
                for bits in itertools.product((0, 1), repeat=len(axes)):
                    part = [0] * m
                    for i, bit in zip(axes, bits, strict=True):
                        part[i] = o[i] * bit
                    corner = _step(c, part, shape, periodic)
                    if corner is None or occ[corner]:
                        ok = False
                        break
                if not ok:
                    continue
            rows.append(np.ravel_multi_index(c, shape))
            cols.append(np.ravel_multi_index(b, shape))
            vals.append(math.sqrt(sum(abs(v) for v in o)))
    return sp.csr_matrix((vals, (rows, cols)), shape=(occ.size, occ.size))


def torus_length(occ, periodic, a: Cell, b: Cell, corner_cutting: bool) -> float:
    """Shortest path length from a to b (inf when disconnected)."""
    g = torus_graph(occ, periodic, corner_cutting)
    d = dijkstra(g, directed=True, indices=int(np.ravel_multi_index(a, occ.shape)))
    return float(d[np.ravel_multi_index(b, occ.shape)])


def torus_connected(occ, periodic, a: Cell, b: Cell, corner_cutting: bool) -> bool:
    """Whether a and b lie in one connected component of the periodic graph."""
    g = torus_graph(occ, periodic, corner_cutting)
    _, labels = connected_components(g, directed=True, connection="strong")
    ia, ib = (np.ravel_multi_index(c, occ.shape) for c in (a, b))
    return bool(labels[ia] == labels[ib])
