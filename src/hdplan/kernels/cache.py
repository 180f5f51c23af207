"""numba's disk cache for hdplan's compiled kernels, valid for exactly this source.

numba keys a cached function on the content of its own file only. hdplan's kernels
inline functions and freeze constants from other modules (the lazy search inlines
:func:`hdplan.mujoco.native.check_cells` and the known-grid heap of
``kernels/grid.py``; HD-I's kernel the tree's and the store's probes), so
an edit of one of those would leave the others' cached machine code stale: after a
``git pull`` that changed only ``mujoco/native.py``, the searches would still run
the old checks, silently. Here every hdplan kernel's cache entry is stamped with one
hash of all the sources that are compiled into kernels (:data:`KERNEL_SOURCES`), so
a change to any of them recompiles them all (20-40 s each, once) and nothing stale
is ever loaded.

Every module that defines cached kernels calls :func:`install` before them (it is
idempotent). Functions outside hdplan keep numba's own locators.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from numba.core import caching
from numba.core import event as numba_event

PACKAGE = Path(__file__).resolve().parents[1]

# The modules whose code or constants end up inside hdplan's compiled kernels: those
# that define them, and those whose module-level constants they read (numba freezes
# a global's value into the machine code). tests/test_kernel_cache.py keeps it whole.
KERNEL_SOURCES = (
    "batching.py",
    "cellstore.py",
    "grid.py",
    "jointgrid.py",
    "kernels/cache.py",
    "kernels/dstar.py",
    "kernels/grid.py",
    "kernels/hdi.py",
    "kernels/lazy.py",
    "kernels/refine.py",
    "kernels/select.py",
    "mujoco/certkernel.py",
    "mujoco/native.py",
    "result.py",
    "tree.py",
)


@functools.cache
def source_stamp() -> str:
    """sha256 (hex) of every file of :data:`KERNEL_SOURCES`, read once per process."""
    h = hashlib.sha256()
    for name in KERNEL_SOURCES:
        h.update(name.encode() + b"\0" + (PACKAGE / name).read_bytes() + b"\0")
    return h.hexdigest()


def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE)
    except OSError:
        return False


class _Stamped:
    """A numba cache locator for hdplan's files, stamped with :func:`source_stamp`."""

    def get_source_stamp(self) -> str:
        return source_stamp()

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not _in_package(py_file):
            return None  # not hdplan's: numba's own locators take it
        return super().from_function(py_func, py_file)  # type: ignore[misc]


def _numba(name: str) -> Any:
    """A class of numba.core.caching by its name (older numba: with a leading _)."""
    return getattr(caching, name, None) or getattr(caching, "_" + name)


class UserProvidedKernelLocator(_Stamped, _numba("UserProvidedCacheLocator")):  # type: ignore[misc]
    """In ``NUMBA_CACHE_DIR`` when the user set it."""


class InTreeKernelLocator(_Stamped, _numba("InTreeCacheLocator")):  # type: ignore[misc]
    """Beside the sources, in ``__pycache__`` (where it is writable)."""


class UserWideKernelLocator(_Stamped, _numba("UserWideCacheLocator")):  # type: ignore[misc]
    """In the user's cache folder (a read-only install)."""


LOCATORS = (UserProvidedKernelLocator, InTreeKernelLocator, UserWideKernelLocator)


def install() -> None:
    """Put hdplan's locators first in numba's list, in numba's own order of preference."""
    classes = _numba("CacheImpl")._locator_classes
    for cls in reversed(LOCATORS):
        if cls not in classes:
            classes.insert(0, cls)


# -- startup: compiling the kernels or loading them, apart from planning ---------------

#: What compiling one planner's kernels takes on a first run, measured on a loaded
#: 2-core machine with an empty numba cache (python scripts/run_scene.py on a fresh
#: clone: HD-I 26.9 s, BF and A* 17.9 s, D* Lite 16.5 s).
FIRST_COMPILE_S = "20-30"


class StartupClock:
    """Seconds numba held its compiler lock (compiling kernels, or loading them from
    its disk cache) since this clock started; nested holds counted once."""

    def __init__(self) -> None:
        self._listener = numba_event.TimingListener()

    @property
    def seconds(self) -> float:
        return float(self._listener.duration) if self._listener.done else 0.0


@contextlib.contextmanager
def startup_clock() -> Iterator[StartupClock]:
    """Measure, while inside, the time numba spends compiling or loading kernels.

    numba's ``numba:compiler_lock`` event spans every compilation and every load of
    a compiled kernel from the disk cache (:func:`numba.core.event.install_timer`).
    """
    clock = StartupClock()
    with numba_event.install_listener("numba:compiler_lock", clock._listener):
        yield clock


class _Announcer(numba_event.Listener):
    """Calls ``say`` once, when numba starts its first real compilation (not a load)."""

    def __init__(self, say: Callable[[str], None]) -> None:
        self.say = say
        self.said = False
        self._lock = threading.Lock()

    def on_start(self, event: Any) -> None:
        with self._lock:
            if self.said:
                return
            self.said = True
        self.say(
            f"compiling the planning kernels once, about {FIRST_COMPILE_S} s for each "
            "planner (numba; later runs load them from its disk cache)"
        )

    def on_end(self, event: Any) -> None:
        pass


_announcers: list[_Announcer] = []


def announce_compilation(say: Callable[[str], None]) -> None:
    """From now on, say once per process that the kernels are being compiled, when
    they are (a first run, or after hdplan's kernel sources changed)."""
    if _announcers:
        _announcers[0].say = say
        return
    listener = _Announcer(say)
    numba_event.register("numba:compile", listener)
    _announcers.append(listener)
