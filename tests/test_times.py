"""Honest times: planning apart from compiling or loading the kernels (startup), the
learned path's search apart from both, a first compilation announced once, and the
comparison table's legend."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import pytest

import hdplan
from conftest import MODELS
from hdplan import cli
from hdplan.kernels import cache as kernel_cache
from hdplan.planners import Problem, refine
from hdplan.result import PlanResult
from hdplan.sensing import Sensor
from hdplan.sweeps.compare import Entry, format_text, legend
from hdplan.world import ArrayWorld

SCENE = MODELS / "hd_arm" / "scene.xml"


def _fresh_function() -> object:
    # A new function each call: numba compiles it for real on its first call.
    @numba.njit(cache=False)
    def f(x: int) -> int:
        return x * 2 + 1

    return f


def test_the_startup_clock_counts_a_real_compilation() -> None:
    f = _fresh_function()
    with kernel_cache.startup_clock() as clock:
        t0 = time.perf_counter()
        assert f(3) == 7  # type: ignore[operator]
        outer = time.perf_counter() - t0
    assert 0.0 < clock.seconds <= outer + 1e-6
    with kernel_cache.startup_clock() as again:
        assert f(4) == 9  # type: ignore[operator]  # compiled already
    assert again.seconds == 0.0


def test_a_compilation_is_announced_once(monkeypatch: pytest.MonkeyPatch) -> None:
    said: list[str] = []
    monkeypatch.setattr(kernel_cache, "_announcers", [])
    kernel_cache.announce_compilation(said.append)
    try:
        _fresh_function()(1)  # type: ignore[operator]
        _fresh_function()(2)  # type: ignore[operator]
    finally:
        for listener in kernel_cache._announcers:
            numba.core.event.unregister("numba:compile", listener)
    assert said == [
        f"compiling the planning kernels once, about {kernel_cache.FIRST_COMPILE_S} s for "
        "each planner (numba; later runs load them from its disk cache)"
    ]


def test_a_fresh_process_reports_loading_the_kernels_as_startup(tmp_path: Path) -> None:
    """A new process loads the kernels from numba's cache: startup, not planning time."""
    code = (
        "import json, time, hdplan\n"
        "from hdplan.targets import load_target\n"
        f"t = load_target({str(SCENE)!r}, resolution=4)\n"
        "runs = []\n"
        "for _ in range(2):\n"
        "    t0 = time.perf_counter()\n"
        "    r = hdplan.plan(t.world, t.start, t.goal, planner='hdi', refine=True)\n"
        "    runs.append([time.perf_counter() - t0, r.wall_time, r.startup_time,\n"
        "                 r.refine_time, r.summary()])\n"
        "print(json.dumps(runs))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True, env=dict(os.environ)).stdout  # fmt: skip
    (first, second) = json.loads(out.splitlines()[-1])
    outer, wall, startup, refine_s, summary = first
    assert startup > 0.0 and refine_s is not None and refine_s >= 0.0
    assert wall + startup + refine_s <= outer + 1e-3
    assert f"startup={startup:.3f}s" in summary
    outer2, wall2, startup2, _, summary2 = second
    assert startup2 < startup  # loaded once per process
    assert wall2 <= outer2
    if startup2 < 0.0005:
        assert "startup=" not in summary2


def test_times_are_in_the_result_json() -> None:
    world = ArrayWorld(np.zeros((6, 6), dtype=bool))
    r = hdplan.plan(world, (0, 0), (5, 5), planner="hdi", refine=True)
    d = r.to_dict()
    assert d["startup_time"] == r.startup_time and d["refine_time"] == r.refine_time
    assert r.refine_time is not None and PlanResult.from_dict(d) == r
    plain = hdplan.plan(world, (0, 0), (5, 5), planner="hdi")
    assert plain.refine_time is None and plain.to_dict()["refine_time"] is None


def test_a_long_learned_path_search_shows_progress(monkeypatch: pytest.MonkeyPatch) -> None:
    occ = np.zeros((40, 40, 40), dtype=bool)
    occ[20] = True
    occ[20, 39, 39] = False  # a wall with one hole in a far corner: a long search
    problem = Problem(shape=occ.shape, start=(0, 0, 0), goal=(39, 0, 0))
    sensor = Sensor(ArrayWorld(occ), eager=True)
    lines: list[str] = []
    monkeypatch.setattr(refine, "PROGRESS_EVERY", 0.0)
    path = refine.refine_path(problem, sensor, progress=lines.append)
    assert path[0] == (0, 0, 0) and path[-1] == (39, 0, 0) and (20, 39, 39) in path
    assert lines and all(s.startswith("refining: ") for s in lines)
    assert f"of the {int((~occ).sum()):,} known Free cells searched" in lines[-1]


def test_plan_prints_the_refine_time_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["plan", str(SCENE), "-l", "4", "--refine"]) == 0
    out = capsys.readouterr().out.splitlines()
    (line,) = [s for s in out if s.startswith("  refine: ")]
    assert line.endswith("s (apart from planning)") and "P_refined=" in line


def test_the_legend_explains_dense_ok() -> None:
    world = ArrayWorld(np.zeros((6, 6), dtype=bool))
    r = hdplan.plan(world, (0, 0), (5, 5), planner="hdi")
    results = [(Entry("HD-I", "hdi"), r)]
    lines = legend(results)
    assert lines == [
        "time_s: planning alone (not compiling or loading the kernels: startup_s in JSON)"
    ]

    def peers_columns(_: PlanResult) -> dict[str, object]:
        return {"checks_simplify": None, "P_rad": 7.0, "dense_ok": False}

    assert "dense_ok" in format_text(results, extra=peers_columns)
    (dense,) = [s for s in legend(results, extra=peers_columns) if s.startswith("dense_ok")]
    assert "plain MuJoCo every 0.25 cell" in dense and "NO: a collision" in dense
