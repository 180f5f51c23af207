"""The one binary heap of hdplan's kernels (numba): rows in a 2-D array.

A row is (k0, k1, k2, payload) in an array of any number type (float64 for A*, BF
and the learned path: (f, h, generation, node); int64 for D* Lite: (k1, k2, vertex,
vertex)); rows are ordered by k0, then k1, then k2, and the payload rides along. Keys
that differ in some column pop in key order in any binary heap, so a kernel pops its
entries in the order of its Python twin's ``heapq`` of tuples wherever its keys are
distinct (a generation counter makes them so; D* Lite's equal rows belong to one
vertex and are interchangeable). One row a move in one array is 1.5x faster than
four arrays on maze512. The Python twins (``hdplan.plan(..., compiled=False)``) use
``heapq``. Compiled once and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)


@numba.njit(cache=True, nogil=True, inline="always")
def less(a0, a1, a2, b0, b1, b2):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Whether key (a0, a1, a2) comes before (b0, b1, b2)."""
    return a0 < b0 or (a0 == b0 and (a1 < b1 or (a1 == b1 and a2 < b2)))


@numba.njit(cache=True, nogil=True, inline="always")
def push(heap, n, k0, k1, k2, v):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Put row (k0, k1, k2, v) into the heap of n rows (room for n + 1)."""
    pos = n
    while pos > 0:
        up = (pos - 1) >> 1
        if less(k0, k1, k2, heap[up, 0], heap[up, 1], heap[up, 2]):
            heap[pos, 0], heap[pos, 1] = heap[up, 0], heap[up, 1]
            heap[pos, 2], heap[pos, 3] = heap[up, 2], heap[up, 3]
            pos = up
        else:
            break
    heap[pos, 0], heap[pos, 1], heap[pos, 2], heap[pos, 3] = k0, k1, k2, v


@numba.njit(cache=True, nogil=True, inline="always")
def sift_down(heap, n, k0, k1, k2, v):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Put row (k0, k1, k2, v) at the top of the heap of n rows, in place of its top row,
    and sift it down."""
    pos = 0
    while True:
        a = 2 * pos + 1
        if a >= n:
            break
        if a + 1 < n and less(
            heap[a + 1, 0], heap[a + 1, 1], heap[a + 1, 2], heap[a, 0], heap[a, 1], heap[a, 2]
        ):
            a += 1
        if less(heap[a, 0], heap[a, 1], heap[a, 2], k0, k1, k2):
            heap[pos, 0], heap[pos, 1] = heap[a, 0], heap[a, 1]
            heap[pos, 2], heap[pos, 3] = heap[a, 2], heap[a, 3]
            pos = a
        else:
            break
    heap[pos, 0], heap[pos, 1], heap[pos, 2], heap[pos, 3] = k0, k1, k2, v


@numba.njit(cache=True, nogil=True, inline="always")
def pop(heap, n):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Remove the top row of the heap of n rows (read it before); n - 1 remain."""
    n -= 1
    if n > 0:
        sift_down(heap, n, heap[n, 0], heap[n, 1], heap[n, 2], heap[n, 3])


@numba.njit(cache=True, nogil=True)
def grown(heap: np.ndarray) -> np.ndarray:  # pragma: no cover
    """The heap in an array of twice the rows (the new rows uninitialised)."""
    out = np.empty((2 * heap.shape[0], heap.shape[1]), dtype=heap.dtype)
    out[: heap.shape[0]] = heap
    return out
