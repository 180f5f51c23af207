"""How collision checks are batched: chunk sizes and threads for ``mujoco.batch``,
and how much of the machine's memory an eager grid may take.

:class:`hdplan.Scene`, :class:`hdplan.mujoco.certify.Certifier` and
:class:`hdplan.MujocoWorld` share these numbers; they live here so that none of
them imports another for a constant.
"""

from __future__ import annotations

import os

# More configurations than this in one call go through mujoco.batch on all cores;
# fewer are checked in a plain loop. A batch call costs about 100 us before its
# first configuration (thread hand-off, copying outputs), the loop about 3.5 us a
# configuration for the shipped arm: a sensor's 26 neighbours are cheaper in the loop.
BATCH_THRESHOLD = 64

# A compiled checker (hdplan.mujoco.native) checks a batch of at least this many
# cells on all its threads (one MjData each), fewer on one. MEASURED: see below.
THREADS_MIN_CELLS = 32

# Simulations in the batch: the largest chunk classified in one batch call.
BATCH_SIZE = 1 << 15

# The smallest batch built (CollisionModel._batch_arrays grows it to the next power of two a
# call needs, up to BATCH_SIZE): a small call, under a time limit, does not pay for
# allocating a full batch.
MIN_BATCH = 1 << 11


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask), or 0 (MuJoCo: all CPUs)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return 0


# An eager grid may take at most this share of physical memory.
MEMORY_SHARE = 0.25


def physical_memory() -> int | None:
    """Physical memory [bytes], or None where the OS does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None
