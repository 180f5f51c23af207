"""HD-I's selection of the best OPEN node as one compiled loop (numba).

It has no Python twin in the library: both of HD-I's paths (``compiled=True`` and
``False``) call it, and its reference, the rule in NumPy scoring all of OPEN, is in
``tests/test_speed_identity.py``. The same rule, in the same floating-point
operations, as that NumPy version: bound the lowest q = alpha * m + h by
scoring the seeds (the last ``seeds`` opened nodes and the given lowest-h one), then
score only the nodes whose h does not exceed that bound (q >= h since m >= 0), and
among the scores within ``tie`` of the lowest take the lower h, then the earlier
node. A second, cheaper bound (m >= |cost(anchor) - cost(x)|) skips most of the
lifting; with its margin it drops only nodes the NumPy version scores and cannot
pick. The route m from the anchor a to x is cost(a) + cost(x) - 2 cost(lca), with
the lca lifted by the tree's binary-lifting table; the lca is unique, so the score
is the same float the NumPy version computes (numba does not fuse a * b + c
without fastmath). Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

# Far above the rounding of route bounds (costs < 1e6 cells: rounding < 1e-9).
_MARGIN = 1e-6
# Parent steps tried before binary lifting in _route.
_WALK = 4


@numba.njit(cache=True, nogil=True)
def _route(
    x: int, anchor: int, on_path: np.ndarray, up: np.ndarray, cost: np.ndarray
) -> float:  # pragma: no cover - compiled
    # The lca is the deepest ancestor of x on the anchor's root path: a few parent
    # steps find it for the nodes near the path (most seeds), lifting for the rest.
    y = x
    for _ in range(_WALK):
        if on_path[y]:
            return cost[anchor] + cost[x] - 2.0 * cost[y]
        y = up[0, y]
    if not on_path[y]:
        for k in range(up.shape[0] - 1, -1, -1):
            z = up[k, y]
            if not on_path[z]:
                y = z
        y = up[0, y]
    return cost[anchor] + cost[x] - 2.0 * cost[y]


@numba.njit(cache=True, nogil=True, inline="always")
def _route_jump(
    x: int, anchor: int, on_path: np.ndarray, parent: np.ndarray, jump: np.ndarray, cost: np.ndarray
) -> float:  # pragma: no cover - compiled
    """:func:`_route` through skew-binary jump pointers instead of a lifting table.

    The anchor's root path is a prefix of every root path it meets: when jump[y] is off
    the path, so is every node between y and it, so jumping skips no candidate.
    """
    y = x
    while not on_path[y]:
        j = jump[y]
        y = j if not on_path[j] else parent[y]
    return cost[anchor] + cost[x] - 2.0 * cost[y]


@numba.njit(cache=True, nogil=True, inline="always")
def _route_by(
    x: int,
    anchor: int,
    on_path: np.ndarray,
    up: np.ndarray,
    parent: np.ndarray,
    jump: np.ndarray,
    cost: np.ndarray,
    use_jump: bool,
) -> float:  # pragma: no cover - compiled
    """The route length from the anchor to x: :func:`_route_jump` or :func:`_route`."""
    if use_jump:
        return _route_jump(x, anchor, on_path, parent, jump, cost)
    return _route(x, anchor, on_path, up, cost)


@numba.njit(cache=True, nogil=True)
def select(
    ids: np.ndarray,
    h: np.ndarray,
    alpha: float,
    anchor: int,
    on_path: np.ndarray,
    up: np.ndarray,
    cost: np.ndarray,
    seeds: int,
    tie: float,
    seed: int,
    parent: np.ndarray,
    jump: np.ndarray,
    use_jump: bool,
) -> int:  # pragma: no cover - compiled
    """Index into ids of the OPEN node with the lowest q (see the module docstring).

    seed: one extra seed, any index (the seeds only bound the lowest q from above, so
    the choice is the same); the lowest-h node bounds it tightly.
    use_jump: find the lowest common ancestors through the tree's jump pointers
    (parent, jump) instead of its lifting table (up): the same ancestors.
    """
    n = ids.shape[0]
    q0 = alpha * _route_by(ids[seed], anchor, on_path, up, parent, jump, cost, use_jump) + h[seed]
    for i in range(max(0, n - seeds), n):
        q = alpha * _route_by(ids[i], anchor, on_path, up, parent, jump, cost, use_jump) + h[i]
        if q < q0:
            q0 = q
    bound = q0 + tie
    # A cheaper bound first: the route is at least |cost(anchor) - cost(x)| (the lca
    # costs no more than either end), so q >= alpha * |cost(a) - cost(x)| + h. With a
    # margin far above the rounding of either float, no node that can reach the lowest
    # q, or tie with it, is skipped: the candidates that matter are those of the NumPy
    # version.
    loose = bound + _MARGIN
    c_anchor = cost[anchor]
    # Score the candidates once; keep them to apply the tie rule against the true minimum.
    cand = np.empty(n, dtype=np.intp)
    qs = np.empty(n, dtype=np.float64)
    m = 0
    q_min = np.inf
    for i in range(n):
        if h[i] <= bound and alpha * abs(c_anchor - cost[ids[i]]) + h[i] <= loose:
            q = alpha * _route_by(ids[i], anchor, on_path, up, parent, jump, cost, use_jump) + h[i]
            cand[m] = i
            qs[m] = q
            m += 1
            if q < q_min:
                q_min = q
    limit = q_min + tie
    best = -1
    for j in range(m):
        if qs[j] <= limit:
            i = cand[j]
            if best < 0 or h[i] < h[best] or (h[i] == h[best] and ids[i] < ids[best]):
                best = i
    return best
