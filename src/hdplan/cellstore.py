"""A compact store of what is known about grid cells: flat integer ids in NumPy arrays.

A cell of a grid of shape (n1, ..., nm) is the integer id c1 * n2 * ... * nm + ... + cm
(C order, mixed radix). :class:`CellStore` keeps the ids in the order they were added
(``keys``) with one int8 state each (``states``), and finds an id through an
open-addressing hash table of int32 indices (``slots``, linear probing, load <= 1/2).
That is 4-8 B of table and 9 B of record per cell (about 20-35 B with the arrays'
doubling slack), against 200-300 B for a dict of tuples.

The probing runs compiled (numba, cached on disk); callers with many ids pass them
as arrays (:meth:`CellStore.states_of`, :meth:`CellStore.reserve`), and the compiled
planner loops (:mod:`hdplan.planners.hdi`) call the ``njit`` functions of this module
directly on the arrays.
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

from hdplan.kernels import cache as kernel_cache

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

IdArray = npt.NDArray[np.int64]

# States. Below PENDING: known. PENDING: reserved by the running reserve() call, its
# answer still to come; STALE: reserved by a call whose answer never came (the world
# raised): unknown, reserved again by the next reserve() that meets it.
FREE, OBS, PENDING, STALE = 0, 1, 2, 3
UNKNOWN = -1  # what states_of() reports for an id that is not known
OUTSIDE = -1  # the id of a cell outside the grid (always Obs)

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def flat_ids_fit(shape: tuple[int, ...]) -> bool:
    """Whether every cell of the grid has an int64 id (fewer than 2^62 cells)."""
    total = 1
    for n in shape:
        total *= int(n)
    return total < (1 << 62)


def grown(a: np.ndarray, size: int) -> np.ndarray:
    """A zeroed 1-D array of ``size`` holding a's values first: the pages past them
    are mapped only when written (growing by doubling costs no resident memory)."""
    out = np.zeros(size, dtype=a.dtype)
    out[: len(a)] = a
    return out


class CellStore:
    """Insertion-ordered int64 ids with an int8 state each.

    Args:
      capacity: Initial number of records (grows by doubling).

    Attributes:
      keys, states: The records, ``keys[:len(self)]`` in the order added.
      slots: The hash table: an index into ``keys`` per slot, -1 where empty.
      count: One-element array: the number of records (shared with compiled code).
    """

    def __init__(self, capacity: int = 1024) -> None:
        cap = max(16, 1 << (int(capacity) - 1).bit_length())
        self.keys = np.empty(cap, dtype=np.int64)
        self.states = np.empty(cap, dtype=np.int8)
        self.slots = np.full(2 * cap, -1, dtype=np.int32)
        self.count = np.zeros(1, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.count[0])

    def reserve_room(self, extra: int) -> None:
        """Make room for ``extra`` more records (call before compiled code adds them)."""
        need = int(self.count[0]) + int(extra)
        if need > len(self.keys):
            cap = 1 << (need - 1).bit_length()
            # Zeroed, filled up to the old size: pages past it are mapped when written.
            keys, states = np.zeros(cap, dtype=np.int64), np.zeros(cap, dtype=np.int8)
            n = int(self.count[0])
            keys[:n], states[:n] = self.keys[:n], self.states[:n]
            self.keys, self.states = keys, states
        if 2 * need > len(self.slots):
            slots = np.full(1 << (2 * need - 1).bit_length(), -1, dtype=np.int32)
            _rehash(self.keys, int(self.count[0]), slots)
            self.slots = slots

    def states_of(self, ids: IdArray) -> npt.NDArray[np.int8]:
        """Per id: FREE, OBS, or UNKNOWN; ids < 0 (outside the grid) are OBS."""
        out = np.empty(len(ids), dtype=np.int8)
        lookup_many(self.slots, self.keys, self.states, ids, out)
        return out

    def record(self, key: int) -> int:
        """The record of an id (its index in :attr:`keys`), or -1 where it has none."""
        if key < 0:
            return -1
        return int(self.slots[find_slot(self.slots, self.keys, key)])

    def state(self, key: int) -> int:
        """FREE, OBS or UNKNOWN for one id (OBS for an id < 0)."""
        return int(lookup_one(self.slots, self.keys, self.states, key))

    def reserve(self, ids: IdArray) -> npt.NDArray[np.int64]:
        """Reserve every unknown id of ``ids`` >= 0, once each, in order; their records.

        The records are PENDING until :meth:`fill` gives their states (or
        :meth:`abandon` gives them up).
        """
        self.reserve_room(len(ids))
        out = np.empty(len(ids), dtype=np.int64)
        k = reserve_many(self.slots, self.keys, self.states, self.count, ids, out)
        return out[:k]

    def fill(self, records: npt.NDArray[np.int64], obs: npt.NDArray[np.bool_]) -> None:
        """Give reserved records their states (True = Obs)."""
        self.states[records] = np.where(obs, OBS, FREE)

    def abandon(self, records: npt.NDArray[np.int64]) -> None:
        """Give up reserved records whose states never came (they stay unknown)."""
        self.states[records] = STALE

    def known_mask(self) -> npt.NDArray[np.bool_]:
        """Per record: True where its state is known (not PENDING or STALE)."""
        return np.asarray(self.states[: len(self)] < PENDING)


# -- compiled parts ------------------------------------------------------------------------


@numba.njit(cache=True, nogil=True)
def find_slot(slots: np.ndarray, keys: np.ndarray, key: int) -> int:  # pragma: no cover
    """The slot holding ``key``, or the empty slot where it would go (key >= 0)."""
    mask = len(slots) - 1
    i = np.int64((np.uint64(key) * _GOLDEN) >> np.uint64(32)) & mask
    while True:
        j = slots[i]
        if j < 0 or keys[j] == key:
            return int(i)
        i = (i + 1) & mask


@numba.njit(cache=True, nogil=True)
def lookup_one(
    slots: np.ndarray, keys: np.ndarray, states: np.ndarray, key: int
) -> int:  # pragma: no cover - compiled
    if key < 0:
        return OBS
    j = slots[find_slot(slots, keys, key)]
    if j < 0:
        return UNKNOWN
    s = states[j]
    return s if s < PENDING else UNKNOWN


@numba.njit(cache=True, nogil=True)
def lookup_many(
    slots: np.ndarray, keys: np.ndarray, states: np.ndarray, ids: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    for t in range(len(ids)):
        out[t] = lookup_one(slots, keys, states, ids[t])


@numba.njit(cache=True, nogil=True)
def reserve_many(
    slots: np.ndarray,
    keys: np.ndarray,
    states: np.ndarray,
    count: np.ndarray,
    ids: np.ndarray,
    out: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Reserve the unknown ids >= 0 of ``ids`` (first occurrences, in order): PENDING.

    Room for len(ids) new records must be made first. Writes their record indices
    to out and returns how many.
    """
    k = 0
    for t in range(len(ids)):
        key = ids[t]
        if key < 0:
            continue
        j = reserve_one(slots, keys, states, count, key)
        if j < 0:
            out[k] = -1 - j
            k += 1
    return k


@numba.njit(cache=True, nogil=True, inline="always")
def reserve_one(
    slots: np.ndarray, keys: np.ndarray, states: np.ndarray, count: np.ndarray, key: int
) -> int:  # pragma: no cover - compiled
    """Reserve id ``key`` >= 0 if it is unknown (PENDING): -1 - its record; the record
    of a known (or already pending) id. Room for one new record must be made first."""
    s = find_slot(slots, keys, key)
    j = slots[s]
    if j < 0:
        j = count[0]
        count[0] = j + 1
        keys[j] = key
        states[j] = PENDING
        slots[s] = j
    elif states[j] == STALE:
        states[j] = PENDING
    else:
        return int(j)
    return int(-1 - j)


@numba.njit(cache=True, nogil=True)
def _rehash(keys: np.ndarray, n: int, slots: np.ndarray) -> None:  # pragma: no cover
    for j in range(n):
        slots[find_slot(slots, keys, keys[j])] = j


@numba.njit(cache=True, nogil=True)
def unravel(ids: np.ndarray, shape: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """out[t] = the cell (C order) of ids[t] >= 0 in a grid of ``shape``."""
    m = len(shape)
    for t in range(len(ids)):
        x = ids[t]
        for a in range(m - 1, -1, -1):
            out[t, a] = x % shape[a]
            x //= shape[a]
