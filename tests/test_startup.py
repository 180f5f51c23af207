"""What a command loads: ``import hdplan.cli``, ``hdplan --help`` and a plan import only
what they use (issue 28, "a CLI that answers at once"; docs/design.md section 12,
"The compiled twins"). Each case runs in a fresh interpreter and reads its ``sys.modules``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Heavy packages no plan, help or parser needs: each loads only in the command using it
# (sweeps: Dask; renders: trimesh, matplotlib; maps: scikit-image; view: MuJoCo Studio;
# --refine and simulations: TOPP-RA).
HEAVY = ("dask", "distributed", "matplotlib", "trimesh", "skimage", "mujoco.studio", "toppra")

_REPORT = "import json, sys\nprint(json.dumps(sorted(sys.modules)))\n"


def _modules(code: str, tmp_path: Path) -> set[str]:
    """The modules loaded after running ``code`` in a fresh interpreter (in tmp_path)."""
    env = {**os.environ, "HDPLAN_CACHE": str(tmp_path / "cache")}
    done = subprocess.run(
        [sys.executable, "-c", code + _REPORT],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


def _heavy(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY))


def test_import_cli_loads_no_heavy_package_and_not_mujoco(tmp_path: Path) -> None:
    modules = _modules("import hdplan.cli\n", tmp_path)
    assert "hdplan.cli" in modules
    assert _heavy(modules) == []
    assert "mujoco" not in modules  # MUJOCO_GL / --gl are read when mujoco loads
    assert not any(m.startswith("hdplan.sweeps") for m in modules)


@pytest.mark.parametrize("argv", [["--help"], ["plan", "--help"], ["sweep", "--help"]])
def test_help_loads_no_heavy_package(argv: list[str], tmp_path: Path) -> None:
    code = (
        "import contextlib, io\nfrom hdplan.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    try:\n        main({argv!r})\n    except SystemExit:\n        pass\n"
    )
    modules = _modules(code, tmp_path)
    assert _heavy(modules) == []
    assert "mujoco" not in modules


def test_a_plan_loads_only_what_it_uses(tmp_path: Path) -> None:
    """The default plan: no heavy package, no sweep module, and SciPy's linear algebra
    package not run (numba's BLAS check is served by the module alone,
    :func:`hdplan.kernels.cache.load_blas_table`)."""
    code = (
        "import contextlib, io\nfrom hdplan.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(['plan'])\n"
        "assert rc == 0, rc\n"
    )
    modules = _modules(code, tmp_path)
    assert "hdplan.mujoco.world" in modules  # it planned on the scene
    assert _heavy(modules) == []
    assert not any(m.startswith("hdplan.sweeps") for m in modules)
    assert "numba.np.arraymath" in modules  # numba's implementations were loaded ...
    assert "scipy.linalg.cython_blas" in modules  # ... and found their BLAS table
    assert "scipy.linalg" not in modules


_LOADED_KERNELS = """
import sys
import hdplan.cli
from numba.core.registry import CPUDispatcher
for name in ("hdplan.kernels.grid", "hdplan.kernels.lazy", "hdplan.kernels.hdi",
             "hdplan.kernels.dstar", "hdplan.kernels.refine", "hdplan.kernels.select",
             "hdplan.cellstore", "hdplan.tree", "hdplan.mujoco.native"):
    __import__(name)
kernels = [(m, k, v) for m, mod in list(sys.modules.items()) if m.startswith("hdplan")
           for k, v in vars(mod).items() if isinstance(v, CPUDispatcher)]
assert len(kernels) >= 40, len(kernels)
loaded = [(m, k) for m, k, v in kernels if v.overloads]
assert loaded == [], loaded
assert "numba.np.arraymath" not in sys.modules  # numba's implementations not loaded yet
"""


def test_importing_loads_and_compiles_no_kernel(tmp_path: Path) -> None:
    """Importing the CLI and every kernel module loads no kernel from numba's cache and
    compiles none: each is loaded on its first call, by the run that uses it."""
    _modules(_LOADED_KERNELS, tmp_path)


@pytest.mark.parametrize("planner", ["hdi", "astar"])
def test_a_centre_plan_leaves_the_certificate_kernel_unloaded(planner: str, tmp_path: Path) -> None:
    """The default (centre-mode) plan offers its few segments to the certificate in the
    Python passes (hdplan.mujoco.between.COMPILED_SEGMENTS): it neither compiles the
    compiled certificate on a first run nor loads it from numba's cache. A*'s path has
    segments that collide: the warning's depth at which start and goal certify takes
    the Python passes too."""
    code = (
        "import contextlib, io, sys\nfrom hdplan.cli import main\n"
        "err = io.StringIO()\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):\n"
        f"    rc = main(['plan', '--planner', {planner!r}])\n"
        "assert rc == 0, rc\n"
        f"assert ('segments between cells collide' in err.getvalue()) == {planner == 'astar'}\n"
        "from hdplan.mujoco import certkernel\n"
        "assert 'hdplan.mujoco.between' in sys.modules  # its segments were checked\n"
        "assert not certkernel.classify_cells.overloads, 'loaded'\n"
    )
    _modules(code, tmp_path)


def test_a_three_joint_plan_leaves_the_threaded_check_unloaded(tmp_path: Path) -> None:
    """No kernel links the threaded check (hdplan.mujoco.native, "Threads"): the default
    plan (3 joints, 26 neighbours, one thread) neither compiles it on a first run nor
    loads it, nor starts numba's threading layer; the kernels' check is loaded."""
    code = (
        "import contextlib, io, sys\nfrom hdplan.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    rc = main(['plan'])\n"
        "assert rc == 0, rc\n"
        "from hdplan.mujoco import native\n"
        "assert native.check_cells.overloads, 'the kernels check no cell'\n"
        "assert not native.check_on_threads.overloads, 'loaded'\n"
        "from numba.np.ufunc import parallel\n"
        "assert not parallel._is_initialized, 'the threading layer was started'\n"
    )
    _modules(code, tmp_path)
