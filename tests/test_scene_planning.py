"""Planning on the shipped MuJoCo scenes, every path re-checked by a fresh MuJoCo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hdplan
from conftest import DEFAULT_SCENE, MODELS, NO_PATH_SCENE, fresh_contacts
from hdplan.mujoco.scene import Scene


def recheck(path: Path, scene: Scene, cells: tuple[tuple[int, ...], ...], resolution: int) -> list:
    """Cells of a path whose centre collides, by a plain MuJoCo loop on a fresh model."""
    hits = fresh_contacts(path, scene.joint_names, [scene.config(c, resolution) for c in cells])
    return [c for c, hit in zip(cells, hits, strict=True) if hit]


@pytest.mark.parametrize("planner", ["hdi", "astar", "bf"])
def test_default_scene_plans_collision_free(planner: str) -> None:
    resolution = 6
    scene = Scene.from_file(DEFAULT_SCENE)
    world = scene.world(resolution)  # lazy: cells are checked as the planner senses them
    start = scene.cell(scene.keyframe("start"), resolution)
    goal = scene.cell(scene.keyframe("goal"), resolution)
    result = hdplan.plan(world, start, goal, planner=planner)
    assert result.success, result.summary()
    assert result.path[0] == start and result.path[-1] == goal
    for a, b in zip(result.path, result.path[1:], strict=False):
        assert max(abs(x - y) for x, y in zip(a, b, strict=True)) == 1
    assert recheck(DEFAULT_SCENE, scene, result.path, resolution) == []
    assert 0 < result.checks < world.ncells
    # each sensed cell cost one MuJoCo check, never two
    assert world.classified == result.checks
    if planner == "hdi":
        assert result.hits >= 2


def test_default_scene_is_hard_for_astar_at_resolution_7(tmp_path: Path) -> None:
    """The paper's setting (128^3): A* expands tens of thousands of nodes, HD-I few."""
    resolution = 7
    scene = Scene.from_file(DEFAULT_SCENE)
    world = scene.world(resolution, lazy=False, cache_dir=tmp_path, progress=False)
    start = scene.cell(scene.keyframe("start"), resolution)
    goal = scene.cell(scene.keyframe("goal"), resolution)
    astar = hdplan.plan(world, start, goal, planner="astar")
    hdi = hdplan.plan(world, start, goal, planner="hdi")
    assert astar.success and hdi.success
    assert astar.N > 20_000
    assert hdi.hits > 1
    assert hdi.N < astar.N
    assert astar.P <= hdi.P + 1e-9


def test_no_path_scene_reports_no_path() -> None:
    resolution = 4
    scene = Scene.from_file(NO_PATH_SCENE)
    world = scene.world(resolution)
    start = scene.cell(scene.keyframe("start"), resolution)
    goal = scene.cell(scene.keyframe("goal"), resolution)
    for planner in ("hdi", "astar"):
        result = hdplan.plan(world, start, goal, planner=planner)
        assert result.status is hdplan.Status.NO_PATH, result.summary()
        assert result.path == ()


def test_mesh_scene_plans_collision_free() -> None:
    resolution = 5
    path = MODELS / "hd_arm" / "scene_mesh.xml"
    scene = Scene.from_file(path)
    world = scene.world(resolution)
    start = scene.cell(scene.keyframe("start"), resolution)
    goal = scene.cell(scene.keyframe("goal"), resolution)
    result = hdplan.plan(world, start, goal, planner="hdi")
    assert result.success, result.summary()
    assert result.hits >= 1
    assert recheck(path, scene, result.path, resolution) == []
    assert np.all(np.asarray(result.path) < 2**resolution)
