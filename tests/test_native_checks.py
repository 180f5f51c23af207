"""MuJoCo's collision check called from compiled code (hdplan.mujoco.native).

The compiled checker must answer exactly as :meth:`hdplan.Scene.in_collision` (the
same model with its margins, the hold pose, MuJoCo's contact filtering, ncon > 0),
and the lazy A*/BF loops that call it must give the results, the sensed cells in
order and the check counts of the path that asks the world through Python, and of
the plain Python loops. A checker that cannot be validated is not used.
"""

from __future__ import annotations

import ctypes
import pickle
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from conftest import result_fields
from hdplan.jointgrid import cell_centres
from hdplan.mujoco import native as native_checks
from hdplan.mujoco.scene import Scene
from hdplan.planners import astar, bf
from hdplan.planners.base import Problem
from hdplan.sensing import Sensor
from hdplan.targets import load_target
from hdplan.world import ArrayWorld

MODELS = Path(__file__).resolve().parents[1] / "models"
SCENES = [
    ("hd_arm/scene.xml", {}),
    ("hd_arm/scene_plate.xml", {}),
    ("hd_arm/scene_ring.xml", {}),
    ("hd_arm/scene_mesh.xml", {}),
    ("hd_arm/scene.xml", {"margin": 0.03}),
    ("arm6/scene.xml", {"joints": "all"}),
]


def _no_python_check(cells: Any) -> Any:
    raise AssertionError("the kernel asked the world through Python")


def test_ncon_offset_is_the_field_mjdata_ncon_reads() -> None:
    """The probed offset holds ncon: after mj_collision on configurations with
    different contact counts, the word there is MjData.ncon each time."""
    off = native_checks.ncon_offset()
    assert off is not None
    scene = Scene.from_file(MODELS / "hd_arm/scene.xml")
    data = mujoco.MjData(scene.collision_model)
    mujoco.mj_resetDataKeyframe(scene.collision_model, data, scene.hold_key)
    seen = set()
    for q in np.random.default_rng(3).uniform(scene.ranges[:, 0], scene.ranges[:, 1], (300, 3)):
        data.qpos[scene.qpos_adr] = q
        mujoco.mj_kinematics(scene.collision_model, data)
        mujoco.mj_collision(scene.collision_model, data)
        assert ctypes.c_int32.from_address(data._address + off).value == data.ncon
        seen.add(data.ncon)
    assert len(seen) >= 3  # free, and several different contact counts


@pytest.mark.parametrize(("path", "kw"), SCENES, ids=lambda x: str(x))
def test_compiled_checker_matches_scene_in_collision(path: str, kw: dict[str, Any]) -> None:
    """check_cells at 2,000 seeded cells (l = 7) of each shipped scene (and one with a
    margin) gives Scene.in_collision at the cells' centres, cell for cell."""
    scene = Scene.from_file(MODELS / path, **kw)
    grid = scene.grid(7)
    checker = native_checks.make_checker(scene, grid)
    assert checker is not None
    rng = np.random.default_rng(len(path) + scene.ndim)
    cells = rng.integers(0, grid.cells_per_axis, size=(2000, scene.ndim))
    out = np.full(len(cells), -1, dtype=np.int64)
    native_checks.check_cells(
        checker.ints, checker.floats, checker.qpos, checker.occ, cells, len(cells), out
    )
    q = cell_centres(grid.ranges[:, 0], grid.cell_size, cells)
    want = [scene.in_collision(x) for x in q]
    assert (out != 0).tolist() == want
    assert 0 < sum(want) < len(want)  # both answers occur


def test_checker_is_offered_only_where_it_holds(monkeypatch: pytest.MonkeyPatch) -> None:
    """A lazy centre-mode MujocoWorld offers a checker (one, kept; a pickled copy of
    the world makes its own); certified cells and an eager world do not; an array
    world offers a lookup in its array, to a lazy sensor only; a checker whose ncon
    word disagrees with MjData.ncon fails validation and is not made."""
    scene = Scene.from_file(MODELS / "hd_arm/scene.xml")
    world = scene.world(5)
    assert world.compiled_checker() is not None
    assert world.compiled_checker() is world.compiled_checker()
    assert Sensor(world).compiled_checker() is world.compiled_checker()
    assert scene.world(5, cells="certified").compiled_checker() is None
    array = ArrayWorld(np.zeros((4, 4), dtype=bool))
    assert Sensor(array).compiled_checker().ints[native_checks.ENABLED] == native_checks.ARRAY
    assert Sensor(array, eager=True).compiled_checker() is None
    eager = scene.world(4, lazy=False, progress=False)
    assert eager.compiled_checker() is None and Sensor(eager).compiled_checker() is None
    copied = pickle.loads(pickle.dumps(world))  # its own checker, on its own MjData
    assert copied.compiled_checker() is not None
    assert (
        copied.compiled_checker().ints[native_checks.DATA]
        != world.compiled_checker().ints[native_checks.DATA]
    )
    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(world.compiled_checker())
    off = native_checks.ncon_offset()
    assert off is not None
    monkeypatch.setattr(native_checks, "ncon_offset", lambda: off + 4)  # mjData.ne
    assert native_checks.make_checker(scene, scene.grid(5)) is None
    assert scene.world(5).compiled_checker() is None


@pytest.mark.parametrize("planner", ["astar", "bf"])
def test_lazy_kernel_checking_itself_matches_python_paths(
    planner: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Lazy A*/BF on the default scene (l = 5, both corner rules, an expansion limit):
    the kernel checking cells itself, the kernel asking the world through Python,
    and the plain Python loop give the same result, the same sensed cells in the
    same order and the same check counts (the sensor's and the world's)."""
    spec = astar.ASTAR if planner == "astar" else bf.BF
    target = load_target(None, resolution=5)
    problems = [
        Problem(target.world.shape, target.start, target.goal),
        Problem(target.world.shape, target.goal, target.start, corner_cutting=False),
        Problem(target.world.shape, target.start, target.goal, max_expansions=40),
    ]
    assert target.scene is not None
    for problem in problems:
        runs = []
        for path in ("compiled", "python world", "plain"):
            world = target.scene.world(5)
            with monkeypatch.context() as m:
                if path == "compiled":  # never back to Python for a check (26 cells at most)
                    m.setattr(world, "is_obs_unchecked", _no_python_check)
                    m.setattr(world, "is_obs_many", _no_python_check)
                else:
                    m.setattr(world, "compiled_checker", lambda: None)
                sensor = Sensor(world)
                result = spec.run(problem, sensor, compiled=path != "plain")
            assert (sensor.store is not None) == (path != "plain")
            runs.append((result_fields(result), sensor.sensed, sensor.checks, world.checks))
        assert runs[0] == runs[1] == runs[2], problem
        assert runs[0][2] == len(runs[0][1]) > 0


def test_hdi_kernel_checking_itself_matches_python_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    """HD-I on the default scene (l = 5 and 6; no corner cutting with another alpha and
    look-ahead; an expansion limit that stops it inside a run of kernel expansions; a
    generous time limit): the kernel checking cells itself
    and going on, the kernel asking the world through Python at each expansion, and
    the plain tuple loop give the same result, sensed cells in order and checks."""
    from hdplan.planners import hdi

    cases: list[tuple[int, dict[str, Any], dict[str, Any]]] = [
        (5, {}, {}),
        (6, {}, {}),
        (6, {"corner_cutting": False}, {"alpha": 0.2, "lookahead": 3}),
        (6, {"max_expansions": 37}, {}),
        (6, {"time_limit": 600.0}, {}),
    ]
    for lev, limits, options in cases:
        target = load_target(None, resolution=lev)
        assert target.scene is not None
        problem = Problem(target.world.shape, target.start, target.goal, **limits)
        runs = []
        for path in ("compiled", "python world", "plain"):
            world = target.scene.world(lev)
            with monkeypatch.context() as m:
                if path != "compiled":
                    m.setattr(world, "compiled_checker", lambda: None)
                sensor = Sensor(world)
                result = hdi.HDI.run(problem, sensor, compiled=path != "plain", **options)
            assert (sensor.store is not None) == (path != "plain")  # the flat path ran
            runs.append((result_fields(result), sensor.sensed, sensor.checks, world.checks))
        assert runs[0] == runs[1] == runs[2], (lev, limits)
        assert runs[0][0]["status"].name == (
            "EXPANSION_LIMIT" if limits.get("max_expansions") else "SUCCESS"
        )


def test_planners_do_not_import_mujoco() -> None:
    """The kernels import hdplan.mujoco.native; it must not import mujoco (a renderer
    chooses MUJOCO_GL before mujoco's first import)."""
    import subprocess
    import sys

    code = (
        "import sys, hdplan, hdplan.mujoco.native, hdplan.planners.astar, hdplan.planners.hdi;"
        "assert 'mujoco' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
