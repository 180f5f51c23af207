"""JointGrid, the world protocols, the two kinds of target, and the result reader.

The grid is checked against an independent cut of each range (``np.linspace`` edges
and ``np.searchsorted``), and every user of the cell-centre formula (the scene, its
world, the renderer, the targets) against the grid, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import hdplan
import hdplan.render as hr
from conftest import MODELS
from hdplan.errors import InvalidOption, InvalidProblem, TimeLimitReached
from hdplan.jointgrid import MAX_RESOLUTION, JointGrid, check_resolution
from hdplan.mujoco.scene import Scene
from hdplan.mujoco.world import MujocoWorld
from hdplan.render.document import load_result, result_document, write_json
from hdplan.sensing import Sensor
from hdplan.targets import MapTarget, SceneTarget, load_target
from hdplan.world import ArrayWorld, GridWorld, TimedGridWorld, World

SCENE = MODELS / "hd_arm" / "scene.xml"
TWO_PI = 2 * math.pi


def test_cells_match_an_independent_cut_of_each_range() -> None:
    """cell(q) is the interval of linspace edges that holds q; the centre is its middle."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        m = int(rng.integers(2, 5))
        lo = rng.uniform(-3, 1, m)
        ranges = np.stack([lo, lo + rng.uniform(0.1, 3, m)], axis=1)
        grid = JointGrid(ranges, int(rng.integers(1, 7)))
        n = grid.cells_per_axis
        edges = [np.linspace(a, b, n + 1) for a, b in ranges]
        q = ranges[:, 0] + rng.random((50, m)) * (ranges[:, 1] - ranges[:, 0])
        for row in q:
            want = [
                int(np.searchsorted(e, v, side="right")) - 1
                for e, v in zip(edges, row, strict=True)
            ]
            near_edge = any(np.min(np.abs(e - v)) < 1e-12 for e, v in zip(edges, row, strict=True))
            if not near_edge:
                assert grid.cell(row) == tuple(want)
        cells = rng.integers(0, n, (30, m))
        centres = grid.centres(cells)
        for c, x in zip(cells, centres, strict=True):
            mid = [(e[k] + e[k + 1]) / 2 for e, k in zip(edges, c, strict=True)]
            np.testing.assert_allclose(x, mid, rtol=0, atol=1e-12)
            assert grid.cell(x) == tuple(int(k) for k in c)
        assert grid.cell(ranges[:, 0]) == (0,) * m  # lower limit: first cell
        assert grid.cell(ranges[:, 1]) == (n - 1,) * m  # upper limit: last cell


def test_circular_axes_wrap_and_line_axes_refuse_values_outside() -> None:
    grid = JointGrid([(-math.pi, math.pi), (0.0, 1.0)], 3, (True, False))
    assert grid.cell([-math.pi + 0.01, 0.5]) == grid.cell([math.pi + 0.01, 0.5]) == (0, 4)
    assert grid.cell([3 * math.pi - 0.01, 0.5]) == (7, 4)
    np.testing.assert_allclose(grid.wrap([math.pi + 0.25, 9.0]), [-math.pi + 0.25, 9.0])
    assert grid.cell([0.0, 1.0 + 1e-7]) == (4, 7)  # within RANGE_TOL: on the limit
    with pytest.raises(InvalidProblem, match="outside the grid's ranges"):
        grid.cell([0.0, 1.1])
    with pytest.raises(InvalidProblem, match=r"\(2,\) finite"):
        grid.cell([0.0, math.nan])
    with pytest.raises(ValueError, match="in the grid"):
        grid.centres([[8, 0]])
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        grid.centres([[1, 2, 3]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"resolution": 0}, r"in \[1, 30\]"),
        ({"resolution": MAX_RESOLUTION + 1}, r"in \[1, 30\]"),
        ({"resolution": True}, "must be an int"),
        ({"resolution": 2.0}, "must be an int"),
        ({"ranges_rad": [(1.0, 1.0)]}, "low < high"),
        ({"ranges_rad": [(0.0, math.inf)]}, "finite"),
        ({"ranges_rad": [0.0, 1.0]}, r"\(m, 2\)"),
        ({"periodic": (True, False)}, "one flag per axis"),
    ],
)
def test_bad_grids_are_refused_with_the_fix(kwargs: dict, match: str) -> None:
    args = {"ranges_rad": [(0.0, 1.0)], "resolution": 3, **kwargs}
    with pytest.raises(InvalidOption, match=match):
        JointGrid(**args)


def test_a_grid_is_a_value() -> None:
    a = JointGrid(np.array([[0.0, 1.0], [-1.0, 2.0]]), 4)
    b = JointGrid(((0, 1), (-1, 2)), np.int64(4), (False, False))
    assert a == b and hash(a) == hash(b) and a.periodic == (False, False)
    assert a != JointGrid(((0, 1), (-1, 2)), 5)
    assert a.shape == (16, 16) and a.ndim == 2 and check_resolution(np.int32(4)) == 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.resolution = 5  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        a.cell_size[0] = 1.0
    assert JointGrid(((0, 1), (0, 1)), MAX_RESOLUTION).cells_per_axis == 1 << MAX_RESOLUTION


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene.from_file(SCENE)


def test_scene_world_renderer_and_target_share_the_grid_bit_for_bit(scene: Scene) -> None:
    grid = scene.grid(5)
    assert grid is scene.grid(5) and grid == JointGrid(scene.ranges, 5, scene.periodic)
    rng = np.random.default_rng(3)
    cells = rng.integers(0, 32, (200, scene.ndim))
    want = grid.centres(cells)
    assert np.array_equal(scene.configs(cells, 5), want)
    assert np.array_equal(np.stack([scene.config(c, 5) for c in cells]), want)
    assert np.array_equal(hr.cell_centers(cells, ranges_rad=scene.ranges, resolution=5), want)
    world = scene.world(5)
    assert world.grid is grid and np.array_equal(world.config(tuple(cells[0])), want[0])
    assert all(
        scene.cell(q, 5) == grid.cell(q) == tuple(c) for q, c in zip(want, cells, strict=True)
    )
    path = [tuple(int(k) for k in c) for c in cells[:5]]
    a = hr.grid_trajectory(grid, path, joint_speed=1.0, fps=20)
    b = hr.scene_trajectory(scene, path, resolution=5, joint_speed=1.0, fps=20)
    assert np.array_equal(a.q_rad, b.q_rad) and np.array_equal(a.times, b.times)
    model, rows = hr.full_qpos(scene, a)
    assert model is scene.model
    assert np.array_equal(rows, np.stack([scene.qpos(q) for q in a.q_rad]))


def test_a_world_takes_only_its_scenes_grid(scene: Scene) -> None:
    other = JointGrid(scene.ranges * 0.5, 4, scene.periodic)
    with pytest.raises(InvalidOption, match=r"scene.grid\(l\)"):
        MujocoWorld(scene, other)
    with pytest.raises(InvalidOption, match=r"scene.grid\(l\)"):
        MujocoWorld(scene, 4)  # type: ignore[arg-type]


class _CountingWorld(ArrayWorld):
    def __init__(self, occupancy: np.ndarray) -> None:
        super().__init__(occupancy)
        self.asked = 0

    def is_obs_many(self, cells: np.ndarray) -> np.ndarray:
        self.asked += len(cells)
        return super().is_obs_many(cells)


class _TimedWorld(_CountingWorld):
    def __init__(self, occupancy: np.ndarray) -> None:
        super().__init__(occupancy)
        self.deadlines: list[float | None] = []

    def occupancy_by(self, deadline: float | None) -> np.ndarray:
        self.deadlines.append(deadline)
        if deadline is not None:
            raise TimeLimitReached("test deadline")
        return self.occupancy()


def test_eager_sensors_ask_worlds_by_capability(scene: Scene) -> None:
    occ = np.zeros((6, 7), dtype=bool)
    occ[2, 1:6] = True
    plain = _CountingWorld(occ)
    assert isinstance(plain, GridWorld) and not isinstance(plain, TimedGridWorld)
    sensor = Sensor(plain, eager=True)
    assert plain.asked == 0 and np.array_equal(sensor.occupancy, occ)
    with pytest.raises(ValueError, match="read-only"):
        plain.occupancy()[0, 0] = True
    timed = _TimedWorld(occ)
    Sensor(timed, eager=True)
    with pytest.raises(TimeLimitReached):
        Sensor(timed, eager=True, deadline=1.0)
    assert timed.deadlines == [None, 1.0] and timed.asked == 0
    world = scene.world(3)
    assert isinstance(world, TimedGridWorld) and isinstance(world, World)


def test_load_target_gives_a_scene_or_a_map_target(tmp_path: Path) -> None:
    m = tmp_path / "tiny.map"
    m.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")
    t = load_target(m, start="0,0", goal="2,3")
    assert isinstance(t, MapTarget) and t.kind == "map" and not hasattr(t, "scene")
    assert t.occupancy.shape == (3, 4) and t.grid_info() == {"shape": [3, 4], "kind": "map"}
    assert t.path_q_rad([(0, 0)]) == []
    s = load_target(SCENE, resolution=4)
    assert isinstance(s, SceneTarget) and s.kind == "scene" and s.resolution == 4
    assert s.grid == s.scene.grid(4) and s.world.grid is s.grid
    assert s.path_q_rad([s.start]) == [s.grid.centre(s.start).tolist()]


def test_load_result_reads_what_result_document_wrote(tmp_path: Path) -> None:
    m = tmp_path / "tiny.map"
    m.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")
    t = load_target(m, start="0,0", goal="2,3")
    r = hdplan.plan(t.world, t.start, t.goal, planner="hdi")
    out = tmp_path / "out" / "r.json"
    out.parent.mkdir()
    write_json(out, result_document(t, r, relative_to=out.parent))
    saved = load_result(out)
    assert isinstance(saved.target, MapTarget) and saved.warnings == ()
    assert saved.result.path == r.path and saved.result.motion == r.motion
    assert saved.result.N == r.N and saved.result.P == r.P
    with pytest.raises(InvalidOption, match="planned on a map: view needs an arm"):
        load_result(out, scene_only="view needs an arm")
    m.write_text(m.read_text() + "\n")  # the source changed since
    assert "changed since" in load_result(out).warnings[0]
