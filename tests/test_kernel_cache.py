"""numba's disk cache for hdplan's kernels: one stamp over every source compiled in,
so that editing a helper module (a git pull) never leaves a stale kernel loaded."""

from __future__ import annotations

import ast
import importlib
import shutil
from pathlib import Path

import pytest
from numba.core.registry import CPUDispatcher

from hdplan.kernels import cache as kernel_cache

SRC = kernel_cache.PACKAGE  # src/hdplan
# Modules the kernels' modules import only for Python-side code (types, the planners'
# API), never compiled in.
PYTHON_SIDE = {
    "hdplan.problem",
    "hdplan.sensing",
    "hdplan.mujoco.collision",
    "hdplan.planners",
}


def _module_name(path: Path) -> str:
    return "hdplan." + ".".join(path.relative_to(SRC).with_suffix("").parts)


def _numba_modules() -> list[str]:
    out = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = (
                [a.name for a in node.names] if isinstance(node, ast.Import)
                else [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            )  # fmt: skip
            if any(n == "numba" or n.startswith("numba.") for n in names):
                out.append(_module_name(path))
                break
    return out


def _hdplan_imports(module: str) -> set[str]:
    """The hdplan modules a module imports from (a name that is a submodule: that one)."""
    path = SRC / (module.removeprefix("hdplan.").replace(".", "/") + ".py")
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("hdplan"):
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                is_module = (
                    SRC / (sub.removeprefix("hdplan.").replace(".", "/") + ".py")
                ).is_file()
                out.add(sub if is_module else str(node.module))
    return out - {"hdplan"}


def test_every_kernel_source_is_in_the_stamp() -> None:
    """The modules that use numba, and those they take code or constants from, are all
    hashed; a new kernel module, or a new import into one, must be added."""
    listed = {_module_name(SRC / name) for name in kernel_cache.KERNEL_SOURCES}
    numba_modules = set(_numba_modules())
    assert numba_modules <= listed, numba_modules - listed
    needed = set().union(*(_hdplan_imports(m) for m in numba_modules)) - PYTHON_SIDE
    assert needed <= listed, needed - listed


def test_every_cached_kernel_uses_the_stamped_locator() -> None:
    seen = 0
    for name in _numba_modules():
        module = importlib.import_module(name)
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher) and obj._cache is not None and obj._can_compile:
                impl = getattr(obj._cache, "_impl", None)
                if impl is None:  # a dispatcher without disk caching
                    continue
                assert isinstance(impl._locator, kernel_cache.LOCATORS), (name, obj)
                assert impl._locator.get_source_stamp() == kernel_cache.source_stamp()
                seen += 1
    assert seen >= 40  # the kernels of seven modules


def test_the_stamp_changes_with_any_kernel_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = tmp_path / "hdplan"
    for name in kernel_cache.KERNEL_SOURCES:
        (copy / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(SRC / name, copy / name)
    monkeypatch.setattr(kernel_cache, "PACKAGE", copy)
    kernel_cache.source_stamp.cache_clear()
    try:
        before = kernel_cache.source_stamp()
        assert len(before) == 64
        stamps = {before}
        for name in ("mujoco/native.py", "kernels/lazy.py"):
            with (copy / name).open("a") as f:
                f.write("\n# an edit\n")
            kernel_cache.source_stamp.cache_clear()
            stamps.add(kernel_cache.source_stamp())
        assert len(stamps) == 3
    finally:
        kernel_cache.source_stamp.cache_clear()


def test_functions_outside_hdplan_keep_numbas_locators(tmp_path: Path) -> None:
    other = tmp_path / "elsewhere.py"
    other.write_text("def f():\n    return 1\n")
    namespace: dict[str, object] = {}
    exec(compile(other.read_text(), str(other), "exec"), namespace)
    for cls in kernel_cache.LOCATORS:
        assert cls.from_function(namespace["f"], str(other)) is None
    classes = kernel_cache._numba("CacheImpl")._locator_classes
    assert classes[: len(kernel_cache.LOCATORS)] == list(kernel_cache.LOCATORS)


def test_a_cache_folder_is_probed_again_once_it_is_gone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """numba probes a cache folder (makes it, writes a file) per kernel; hdplan's locators
    probe each folder once, but again when it has gone."""
    from numba.core import config

    from hdplan.mujoco import native

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "numba"))
    py_func = native.check_cells.py_func
    first = kernel_cache.UserProvidedKernelLocator.from_function(py_func, native.__file__)
    assert first is not None
    folder = Path(first.get_cache_path())
    assert folder.is_dir()
    shutil.rmtree(folder)
    again = kernel_cache.UserProvidedKernelLocator.from_function(py_func, native.__file__)
    assert again is not None and folder.is_dir()


_BLAS_CHECK = """
import sys
import numpy as np
import numba
from hdplan.kernels import cache
cache.install()
assert "scipy.linalg" not in sys.modules
blas = sys.modules["scipy.linalg.cython_blas"]
from numba.np import arraymath  # numba's check for a BLAS
assert arraymath._HAVE_BLAS

@numba.njit(cache=False)
def dot(a, b):
    return np.dot(a, b)

rng = np.random.default_rng(5)
a, b = rng.random((7, 5)), rng.random((5, 3))
assert np.allclose(dot(a, b), a @ b, rtol=1e-12, atol=0)  # through SciPy's BLAS table
import scipy.linalg
import scipy.linalg.cython_blas
assert scipy.linalg.cython_blas is blas
from scipy.linalg import cython_blas
assert cython_blas is blas
x = scipy.linalg.solve(np.diag([2.0, 4.0]), np.array([1.0, 1.0]))
assert np.allclose(x, [0.5, 0.25])
print("ok")
"""


def test_the_blas_table_loads_without_scipy_linalg_and_serves_numba(tmp_path: Path) -> None:
    """:func:`hdplan.kernels.cache.load_blas_table`: numba's BLAS check and a compiled
    ``np.dot`` use the module it loaded; ``scipy.linalg``, imported later, has it as
    its attribute and works."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _BLAS_CHECK], cwd=tmp_path, capture_output=True, text=True,
        timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
