"""numba's disk cache for hdplan's compiled kernels, valid for exactly this source.

numba keys a cached function on the content of its own file only. hdplan's kernels
inline functions and freeze constants from other modules (the lazy search inlines
:func:`hdplan.native_checks.check_cells` and the known-grid heap of
``planners/_grid_kernels.py``; HD-I's kernel the tree's and the store's probes), so
an edit of one of those would leave the others' cached machine code stale: after a
``git pull`` that changed only ``native_checks.py``, the searches would still run
the old checks, silently. Here every hdplan kernel's cache entry is stamped with one
hash of all the sources that are compiled into kernels (:data:`KERNEL_SOURCES`), so
a change to any of them recompiles them all (20-40 s each, once) and nothing stale
is ever loaded.

Every module that defines cached kernels calls :func:`install` before them (it is
idempotent). Functions outside hdplan keep numba's own locators.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path
from typing import Any

from numba.core import caching

PACKAGE = Path(__file__).resolve().parent

# The modules whose code or constants end up inside hdplan's compiled kernels: those
# that define them, and those whose module-level constants they read (numba freezes
# a global's value into the machine code). tests/test_kernel_cache.py keeps it whole.
KERNEL_SOURCES = (
    "batching.py",
    "cellstore.py",
    "grid.py",
    "jointgrid.py",
    "kernel_cache.py",
    "native_checks.py",
    "result.py",
    "tree.py",
    "planners/_dstar_kernel.py",
    "planners/_grid_kernels.py",
    "planners/_hdi_kernel.py",
    "planners/_lazy_kernels.py",
    "planners/_refine_kernel.py",
    "planners/_select_kernel.py",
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
