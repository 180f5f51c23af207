"""The metrics of the compiled searches (numba), the same floats as :mod:`hdplan.grid`.

:func:`metric` is :func:`hdplan.grid.distance` (the piecewise L2 metric, docs/design.md,
2) in the same operations; :func:`visit_metrics` gives a search's consecutive visit
distances and visit-tree routes (S_lb and S_route, docs/design.md, 4) as
:func:`hdplan.planners.base.straight_lower_bound` and
:func:`~hdplan.planners.base.tree_route_total` compute them, and :func:`fsum` sums
them as ``math.fsum`` does. The kernels of A*, BF, HD-I and the learned path use them;
their Python twins (``hdplan.plan(..., compiled=False)``) use :mod:`hdplan.grid`, and
``tests/test_grid_kernels.py`` compares :func:`fsum` and :func:`consecutive_lcas` with
their references. Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)


@numba.njit(cache=True, nogil=True, inline="always")
def decode(i: int, shape: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    for k in range(shape.shape[0] - 1, -1, -1):
        out[k] = i % shape[k]
        i //= shape[k]


@numba.njit(cache=True, nogil=True, inline="always")
def metric(diff: np.ndarray) -> float:  # pragma: no cover
    """hdplan.grid.distance of |diff| (sorted decreasing in place), the same operations."""
    m = diff.shape[0]
    for k in range(m):
        diff[k] = abs(diff[k])
    for k in range(1, m):  # insertion sort, decreasing
        v = diff[k]
        j = k - 1
        while j >= 0 and diff[j] < v:
            diff[j + 1] = diff[j]
            j -= 1
        diff[j + 1] = v
    total = 0.0
    for k in range(m):
        nxt = diff[k + 1] if k + 1 < m else 0
        total += math.sqrt(k + 1) * (diff[k] - nxt)
    return total


@numba.njit(cache=True, nogil=True)
def coords(ids, shape):  # type: ignore[no-untyped-def]  # pragma: no cover
    """(n, m) cells of flat C-order ids."""
    m = shape.shape[0]
    out = np.empty((ids.shape[0], m), dtype=np.int64)
    for i in range(ids.shape[0]):
        x = ids[i]
        for k in range(m - 1, -1, -1):
            out[i, k] = x % shape[k]
            x //= shape[k]
    return out


@numba.njit(cache=True, nogil=True)
def visit_metrics(visits, vpar, shape, sqrt):  # type: ignore[no-untyped-def]  # pragma: no cover
    """d(v_i, v_i+1) and the visit-tree route v_i -> v_i+1, as hdplan computes them.

    visits: flat ids in a grid of this shape; vpar: each visit's parent visit (-1:
    the root, visit 0)."""
    work = np.empty((3, visits.shape[0]), dtype=np.int64)
    return tree_metrics(coords(visits, shape), vpar, sqrt, work)


@numba.njit(cache=True, nogil=True)
def tree_metrics(co, vpar, sqrt, work):  # type: ignore[no-untyped-def]  # pragma: no cover
    """:func:`visit_metrics` of the visits' cells co (n, m); work: as for
    :func:`consecutive_lcas`."""
    n, m = co.shape
    cost = np.zeros(n)
    for i in range(1, n):
        p = vpar[i]
        changed = 0
        for k in range(m):
            if co[i, k] != co[p, k]:
                changed += 1
        cost[i] = cost[p] + sqrt[changed]
    lca = consecutive_lcas(vpar, work)
    diff = np.empty(m, dtype=np.int64)
    dist = np.empty(max(0, n - 1))
    route = np.empty(max(0, n - 1))
    for i in range(n - 1):
        for k in range(m):
            diff[k] = co[i, k] - co[i + 1, k]
        dist[i] = metric(diff)
        route[i] = cost[i] + cost[i + 1] - 2.0 * cost[lca[i]]
    return dist, route


@numba.njit(cache=True, nogil=True)
def consecutive_lcas(vpar, work):  # type: ignore[no-untyped-def]  # pragma: no cover
    """lca[i]: the lowest common ancestor of visits i and i + 1 in the visit tree
    (vpar: each visit's parent, -1 for the root, visit 0; parents come first).

    Tarjan's offline algorithm (1979) in one depth-first walk along first-child /
    next-sibling links: a finished visit points toward its parent (path halving),
    so it leads to its deepest unfinished ancestor; when a visit finishes, its lca
    with a finished neighbour in visit order is where that neighbour leads.
    Near-linear time; work: (3, n) scratch of any integer type (int32 is faster).
    """
    n = vpar.shape[0]
    lca = np.empty(max(0, n - 1), dtype=np.int64)
    if n < 2:
        return lca
    first, sib, up = work[0], work[1], work[2]
    first[:n] = -1
    for i in range(n - 1, 0, -1):
        p = vpar[i]
        sib[i] = first[p]
        first[p] = i
    for i in range(n):
        up[i] = i  # itself while unfinished
    u = 0
    while first[u] >= 0:
        u = first[u]
    while True:  # u: finished
        for w in (u - 1, u + 1):
            if 0 <= w < n and up[w] != w:
                r = w
                while up[up[r]] != up[r]:
                    up[r] = up[up[r]]
                    r = up[r]
                lca[min(u, w)] = up[r]
        if u == 0:
            return lca
        p = vpar[u]
        up[u] = p
        if sib[u] >= 0:
            u = sib[u]
            while first[u] >= 0:
                u = first[u]
        else:
            u = p


@numba.njit(cache=True, nogil=True)
def fsum(xs):  # type: ignore[no-untyped-def]  # pragma: no cover
    """math.fsum of an array of finite floats: the exact sum, rounded once (half to
    even), as math.fsum rounds it (tests compare the two on hard cases).

    The sum is kept exact as an integer count of 2^-1074 (the least subnormal) in
    32-bit limbs held in int64 (carries propagated every 2^28 terms): each term adds
    its 53-bit mantissa, shifted by its exponent, to three limbs. NaN if a term is
    not finite."""
    bits = xs.view(np.int64)
    acc = np.zeros(_LIMBS, dtype=np.int64)
    for i in range(bits.shape[0]):
        b = bits[i]
        e = (b >> 52) & 0x7FF
        mant = b & 0xFFFFFFFFFFFFF
        if e == 0x7FF:
            return np.nan
        if e:  # normal: (2^52 + fraction) * 2^(e - 1075)
            mant |= 1 << 52
            e -= 1
        k, r = e >> 5, e & 31
        lo = (mant & 0xFFFFFFFF) << r
        hi = (mant >> 32) << r
        c0, c1, c2 = lo & 0xFFFFFFFF, (lo >> 32) + (hi & 0xFFFFFFFF), hi >> 32
        if b < 0:
            acc[k] -= c0
            acc[k + 1] -= c1
            acc[k + 2] -= c2
        else:
            acc[k] += c0
            acc[k + 1] += c1
            acc[k + 2] += c2
        if (i & 0xFFFFFFF) == 0xFFFFFFF:
            _carry(acc)
    _carry(acc)
    sign = 1.0
    if acc[-1] < 0:
        sign = -1.0
        acc = -acc
        _carry(acc)
    t = _LIMBS - 1
    while t >= 0 and acc[t] == 0:
        t -= 1
    if t < 0:
        return 0.0
    top = 31
    while (acc[t] >> top) & 1 == 0:
        top -= 1
    high = 32 * t + top  # the highest bit set
    if high <= 52:  # exact
        v = 0
        for k in range(t, -1, -1):
            v = (v << 32) | acc[k]
        return sign * math.ldexp(float(v), -1074)
    mant = 0
    for pos in range(high, high - 53, -1):
        mant = (mant << 1) | ((acc[pos >> 5] >> (pos & 31)) & 1)
    g = high - 53
    guard = (acc[g >> 5] >> (g & 31)) & 1
    sticky = (acc[g >> 5] & ((1 << (g & 31)) - 1)) != 0
    for k in range(g >> 5):
        sticky = sticky or acc[k] != 0
    if guard and (sticky or mant & 1):
        mant += 1
    return sign * math.ldexp(float(mant), high - 52 - 1074)


_LIMBS = 72  # 2^-1074 .. 2^1024 and room for the carries


@numba.njit(cache=True, nogil=True, inline="always")
def _carry(acc):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Limbs 0..-2 into [0, 2^32), the rest carried up (the last keeps the sign)."""
    for k in range(acc.shape[0] - 1):
        c = acc[k] >> 32
        acc[k] -= c << 32
        acc[k + 1] += c
