"""Compiled checks on every core (hdplan.mujoco.native: one MjData per thread).

A checker with several threads must answer cell for cell as the one-thread checker
and as plain MuJoCo through its Python API (``mj_forward``, ``ncon > 0``), below and
above :data:`hdplan.batching.THREADS_MIN_CELLS`; HD-I in six joints, whose
neighbourhoods are checked on the threads, must give the result, the sensed cells in
order and the check counts of the one-thread checker and of the world asked through
Python; and one thread (NUMBA_NUM_THREADS=1, or ``numba.set_num_threads(1)``) must
be the one-thread loop.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import mujoco
import numba
import numpy as np
import pytest

from conftest import result_fields
from hdplan.batching import THREADS_MIN_CELLS
from hdplan.jointgrid import cell_centres
from hdplan.mujoco import native
from hdplan.mujoco.scene import Scene
from hdplan.planners import hdi
from hdplan.planners.base import Problem
from hdplan.sensing import Sensor
from hdplan.targets import load_target

MODELS = Path(__file__).resolve().parents[1] / "models"
SCENES = [("hd_arm/scene.xml", {}), ("arm6/scene.xml", {"joints": "all"})]
# Batch sizes: one cell, just below and at the threshold, HD-I's 6-D neighbourhood,
# and a batch longer than any neighbourhood.
SIZES = [1, THREADS_MIN_CELLS - 1, THREADS_MIN_CELLS, 3**6 - 1, 2001]


def _python_mujoco(scene: Scene, q: np.ndarray) -> list[bool]:
    """Plain MuJoCo: a fresh MjData at the hold pose, mj_forward, ncon > 0."""
    model = scene.collision_model
    data = mujoco.MjData(model)
    out = []
    for x in q:
        mujoco.mj_resetDataKeyframe(model, data, scene.hold_key)
        data.qpos[scene.qpos_adr] = x
        mujoco.mj_forward(model, data)
        out.append(bool(data.ncon > 0))
    return out


def _check(checker: native.CompiledChecker, cells: np.ndarray) -> list[bool]:
    out = native.check_batch(checker, cells)
    assert out.dtype == np.bool_ and out.shape == (len(cells),)
    return out.tolist()


def _loop(checker: native.CompiledChecker, cells: np.ndarray) -> list[bool]:
    """check_cells, as the kernels call it: the first MjData, one cell after another."""
    out = np.zeros(len(cells), dtype=np.bool_)
    native.check_cells(
        checker.ints, checker.floats, checker.qpos, checker.occ, cells, len(cells), out
    )
    return out.tolist()


@pytest.mark.parametrize(("path", "kw"), SCENES, ids=lambda x: str(x))
def test_threaded_checks_match_one_thread_and_python_mujoco(path: str, kw: dict[str, Any]) -> None:
    """Seeded random cells (l = 7) in batches below and above the threshold: the
    checker on two threads (check_batch, and check_on_threads itself), the kernels'
    loop on its first MjData (check_cells), the checker on one thread, and plain
    MuJoCo give the same answer for every cell; a checker with threads sends the
    kernels' batches of the threshold or more back to Python (MAX_CELLS)."""
    scene = Scene.from_file(MODELS / path, **kw)
    grid = scene.grid(7)
    two = native.make_checker(scene, grid, threads=2)
    one = native.make_checker(scene, grid, threads=1)
    assert two is not None and one is not None
    assert two.ints[native.THREADS] == 2 and one.ints[native.THREADS] == 1
    assert two.ints[native.MAX_CELLS] == THREADS_MIN_CELLS - 1
    assert one.ints[native.MAX_CELLS] == np.iinfo(np.int64).max
    rng = np.random.default_rng(28 + scene.ndim)
    seen = 0
    for n in SIZES:
        cells = rng.integers(0, grid.cells_per_axis, size=(n, scene.ndim))
        want = _python_mujoco(scene, cell_centres(grid.ranges[:, 0], grid.cell_size, cells))
        assert _check(two, cells) == want, n
        assert _check(one, cells) == want, n
        assert _loop(two, cells) == want, n
        direct = np.zeros(n, dtype=np.bool_)
        native.check_on_threads(two.ints, two.floats, cells, n, direct, 2)
        assert direct.tolist() == want, n
        seen += sum(want)
    assert 0 < seen < sum(SIZES)  # both answers occur


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_threads_are_used_at_the_threshold_and_one_thread_is_the_loop() -> None:
    """The second MjData is written only by a batch at or above the threshold, and not
    at all under numba.set_num_threads(1): its qpos then holds the last cell of the
    second thread's share (cells 1, 3, 5, ...) or still the hold pose."""
    scene = Scene.from_file(MODELS / "arm6/scene.xml", joints="all")
    grid = scene.grid(7)
    checker = native.make_checker(scene, grid, threads=2)
    assert checker is not None
    second = checker.owner[2]
    assert isinstance(second, mujoco.MjData)
    hold = second.qpos.copy()
    rng = np.random.default_rng(5)
    lows, size = grid.ranges[:, 0], grid.cell_size

    small = rng.integers(0, grid.cells_per_axis, size=(THREADS_MIN_CELLS - 1, 6))
    _check(checker, small)
    assert np.array_equal(second.qpos, hold)
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        _check(checker, rng.integers(0, grid.cells_per_axis, size=(THREADS_MIN_CELLS, 6)))
    finally:
        numba.set_num_threads(saved)
    assert np.array_equal(second.qpos, hold)
    cells = rng.integers(0, grid.cells_per_axis, size=(THREADS_MIN_CELLS + 3, 6))
    _check(checker, cells)
    last = cell_centres(lows, size, cells[-1:] if len(cells) % 2 == 0 else cells[-2:-1])[0]
    assert np.array_equal(second.qpos[scene.qpos_adr], last)


@pytest.mark.parametrize("threads", [1, 2])
def test_numba_num_threads_sets_the_checkers_threads(threads: int) -> None:
    """Under NUMBA_NUM_THREADS=k a 6-joint world's checker holds k MjDatas (k = 1: the
    one-thread loop); a 3-joint one, whose 26 neighbours are below the threshold, one."""
    code = (
        "from hdplan.mujoco.scene import Scene; from hdplan.mujoco import native;"
        f"s = Scene.from_file({str(MODELS / 'arm6/scene.xml')!r}, joints='all');"
        f"t = Scene.from_file({str(MODELS / 'hd_arm/scene.xml')!r});"
        "c, d = s.world(4).compiled_checker(), t.world(5).compiled_checker();"
        "print(native.check_threads(), c.ints[native.THREADS], len(c.owner),"
        " d.ints[native.THREADS])"
    )
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == [str(threads), str(threads), str(threads + 1), "1"]


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has one thread here")
def test_six_joint_hdi_on_threads_matches_one_thread_and_python(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """HD-I on arm6 with all six joints, no corner cutting (l = 5; l = 6 from the goal,
    stopped by an expansion limit): the kernel sending each 728-cell neighbourhood
    back to the world, which checks it on the checker's threads (its second MjData
    is written), on one thread (numba.set_num_threads(1)), and the world asked
    through Python alone give the same result, sensed cells in order and check
    counts."""
    for lev, reverse, limit in [(5, False, None), (6, True, 40)]:
        target = load_target("arm6", resolution=lev, joints="all")
        assert target.scene is not None
        s, g = (target.goal, target.start) if reverse else (target.start, target.goal)
        problem = Problem(target.world.shape, s, g, corner_cutting=False, max_expansions=limit)
        runs = []
        for threads in (2, 1, 0):
            world = target.scene.world(lev)
            saved = numba.get_num_threads()
            with monkeypatch.context() as m:
                if threads:
                    checker = world.compiled_checker()
                    assert checker is not None and isinstance(checker.owner[2], mujoco.MjData)
                    hold = checker.owner[2].qpos.copy()
                    numba.set_num_threads(min(threads, saved))
                else:
                    m.setattr(world, "compiled_checker", lambda: None)
                sensor = Sensor(world)
                try:
                    result = hdi.HDI.run(problem, sensor)
                finally:
                    numba.set_num_threads(saved)
            if threads:  # the second MjData: written on two threads, not on one
                written = not np.array_equal(checker.owner[2].qpos, hold)
                assert written == (threads == 2 and saved > 1), (lev, threads)
            runs.append((result_fields(result), sensor.sensed, sensor.checks, world.checks))
        assert runs[0] == runs[1] == runs[2], lev
        assert runs[0][2] > 4 * 728  # several neighbourhoods went to the threads
        assert runs[0][0]["status"].name == ("EXPANSION_LIMIT" if limit else "SUCCESS")
