"""numba's disk cache for hdplan's compiled kernels, valid for exactly this source.

numba keys a cached function on the content of its own file only. hdplan's kernels
inline functions and freeze constants from other modules (the lazy A*/BF loop inlines
:func:`hdplan.mujoco.native.check_cells`, the A*/BF loops the heap of
``kernels/heap.py`` and the metric of ``kernels/metric.py``; HD-I's kernel the tree's
and the store's probes), so
an edit of one of those would leave the others' cached machine code stale: after a
``git pull`` that changed only ``mujoco/native.py``, the searches would still run
the old checks, silently. Here every hdplan kernel's cache entry is stamped with one
hash of all the sources that are compiled into kernels (:data:`KERNEL_SOURCES`), so
a change to any of them recompiles them all (7-10 s a planner, once) and
nothing stale is ever loaded.

Every module that defines cached kernels calls :func:`install` before them (it is
idempotent). Functions outside hdplan keep numba's own locators.

Start-up (issue 28; docs/design.md section 12, "The compiled twins"): importing the
kernels' modules loads none of them (numba loads a kernel on its first call, so a run
loads only those it uses); a cache folder is probed for writing once per process, not
once per kernel; and SciPy's BLAS table, which numba looks for when it loads its first
kernel, is loaded without the rest of ``scipy.linalg`` (:func:`load_blas_table`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import sys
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
    "kernels/heap.py",
    "kernels/lazy.py",
    "kernels/metric.py",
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


@functools.cache
def _in_package(py_file: str) -> bool:
    try:
        return Path(py_file).resolve().is_relative_to(PACKAGE)
    except OSError:
        return False


# Cache folders found writable in this process. numba probes a folder for each kernel it
# decorates (a temporary file made and removed: ~60 probes at ``import hdplan``); one
# probe a folder is enough, as long as the folder is still there.
_WRITABLE: set[str] = set()


class _Stamped:
    """A numba cache locator for hdplan's files, stamped with :func:`source_stamp`."""

    def get_source_stamp(self) -> str:
        return source_stamp()

    def ensure_cache_path(self) -> None:
        path = self.get_cache_path()  # type: ignore[attr-defined]
        if path in _WRITABLE and os.path.isdir(path):
            return
        super().ensure_cache_path()  # type: ignore[misc]
        _WRITABLE.add(path)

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
    """Put hdplan's locators first in numba's list, in numba's own order of preference
    (and load SciPy's BLAS table the short way, :func:`load_blas_table`)."""
    classes = _numba("CacheImpl")._locator_classes
    for cls in reversed(LOCATORS):
        if cls not in classes:
            classes.insert(0, cls)
    load_blas_table()


# -- SciPy's BLAS table, without scipy.linalg --------------------------------------------

BLAS_MODULE = "scipy.linalg.cython_blas"


def load_blas_table() -> None:
    """Load ``scipy.linalg.cython_blas`` without running ``scipy.linalg``'s package.

    The first kernel a process loads from numba's disk cache makes numba import all of
    its implementations; one of them (``numba.np.arraymath``) checks that a BLAS is
    there by importing ``scipy.linalg.cython_blas``, which first runs ``scipy.linalg``'s
    ``__init__`` (0.15-0.4 s of a warm ``hdplan plan``: SciPy's array API layer, its
    decompositions), none of which hdplan's kernels use. Here the extension module is
    loaded from the file that ``import`` would load, under its own name, before numba
    asks: numba then finds it in ``sys.modules`` and takes from it exactly what it took
    before (its function table, when a kernel calls ``np.dot``). Should
    ``scipy.linalg`` be imported later, it gets the module as its attribute, as after
    an ordinary import (:class:`_AttachBlas`). Nothing is done where ``scipy.linalg``
    is imported already or the module is not a plain extension file (numba then
    imports it its own way).
    """
    if "scipy.linalg" in sys.modules or BLAS_MODULE in sys.modules:
        return
    try:
        package = importlib.util.find_spec("scipy.linalg")
        where = None if package is None else package.submodule_search_locations
        spec = (
            None
            if where is None
            else importlib.machinery.PathFinder.find_spec(BLAS_MODULE, list(where))
        )
        if spec is None or not isinstance(spec.loader, importlib.machinery.ExtensionFileLoader):
            return
        module = importlib.util.module_from_spec(spec)
        sys.modules[BLAS_MODULE] = module
        spec.loader.exec_module(module)
    except Exception:  # an unusual SciPy (or none): numba's own import decides
        sys.modules.pop(BLAS_MODULE, None)
        return
    sys.meta_path.insert(0, _AttachBlas(module))


class _AttachBlas:
    """An import hook that sets ``scipy.linalg.cython_blas`` on ``scipy.linalg`` when
    that package is imported after :func:`load_blas_table` (Python sets a submodule's
    attribute only when it imports the submodule itself). It finds nothing itself:
    the package's own spec is returned, its loader of the same class."""

    def __init__(self, blas: Any) -> None:
        self.blas = blas
        self.done = False

    def find_spec(self, name: str, path: Any, target: Any = None) -> Any:
        if name != "scipy.linalg" or self.done:
            return None
        self.done = True
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        plain = importlib.machinery.SourceFileLoader | importlib.machinery.SourcelessFileLoader
        if spec is None or not isinstance(spec.loader, plain):
            return spec
        loader = spec.loader
        blas = self.blas

        class Loader(type(loader)):  # type: ignore[misc]
            def exec_module(self, module: Any) -> None:
                super().exec_module(module)
                if not hasattr(module, "cython_blas"):
                    module.cython_blas = blas

        spec.loader = Loader(loader.name, loader.path)
        return spec


# -- startup: compiling the kernels or loading them, apart from planning ---------------

#: What compiling one planner's kernels takes on a first run: seconds numba spent
#: compiling, with an empty numba cache (``python scripts/bench_startup.py --cold -n 1
#: -- plan --planner P``, each in a fresh cache, on the 2-core machine at load 1:
#: HD-I 8.9-9.3 s, A* 8.3 s, BF 8.6 s, D* Lite 6.5 s). On a loaded machine the wall
#: time stretches with the load.
FIRST_COMPILE_S = "7-10"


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
