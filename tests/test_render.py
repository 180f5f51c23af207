"""Replay and rendering: trajectories, frames, videos, Fig. 10 / Fig. 11 pictures, 2-D maps.

Frames are real MuJoCo renders (no mocks) of a tiny inline 3-R arm, at small sizes
to keep the suite fast. The per-back-end checks (EGL, OSMesa) need one process per
back end and live in test_render_backends.py.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import hdplan.render as hr
from hdplan.errors import RenderError, UnknownName
from hdplan.render.mapimage import LEGEND_HEIGHT

# MUJOCO_GL must be set before mujoco is first imported: choose it now, at collection.
try:
    BACKEND: str | None = hr.select_backend()
    BACKEND_ERROR = ""
except RenderError as err:  # reported by the `gl` fixture, with the reason
    BACKEND, BACKEND_ERROR = None, str(err)

import mujoco  # after select_backend, on purpose

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SCENE = ROOT / "models" / "hd_arm" / "scene.xml"

# Pixel tolerances on 0..255 images.
RMS_SAME = 1.0  # the same configuration rendered twice
RMS_DIFFERENT = 3.0  # two clearly different configurations differ by more
MIN_STD = 5.0  # a frame with content, not a blank one

ARM_XML = """
<mujoco model="tiny_arm">
  <visual><global azimuth="120" elevation="-20"/></visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".3 .3 .35" rgb2=".2 .2 .25"
             width="32" height="32"/>
    <material name="grid" texture="grid" texrepeat="4 4"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 .05" material="grid"/>
    <geom name="box" type="box" size=".1 .3 .2" pos=".6 0 .2" rgba=".2 .5 .9 1"/>
    <camera name="side" pos="0 -2.5 .8" xyaxes="1 0 0 0 .3 1"/>
    <body name="base" pos="0 0 .1">
      <joint name="yaw" axis="0 0 1" range="-3.14 3.14"/>
      <geom type="cylinder" size=".08 .05" rgba=".4 .4 .4 1"/>
      <body name="upper" pos="0 0 .1">
        <joint name="shoulder" axis="0 1 0" range="-2 2"/>
        <geom type="capsule" size=".04" fromto="0 0 0 0 0 .45" rgba=".95 .5 .1 1"/>
        <body name="fore" pos="0 0 .45">
          <joint name="elbow" axis="0 1 0" range="-2.5 2.5"/>
          <geom type="capsule" size=".03" fromto="0 0 0 0 0 .4" rgba=".95 .5 .1 1"/>
          <site name="tip" pos="0 0 .42" size=".01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

RANGES = np.array([[-3.14, 3.14], [-2.0, 2.0], [-2.5, 2.5]])
CAMERA = hr.FreeCamera(azimuth=120.0, elevation=-20.0, distance=2.6, lookat=(0.1, 0.0, 0.45))


@pytest.fixture(scope="module")
def gl() -> str:
    """The in-process back end; skip (or fail, when CI requires one) if none works."""
    if BACKEND is None:
        if os.environ.get("HDPLAN_REQUIRE_BACKENDS"):
            pytest.fail(f"no rendering back end works: {BACKEND_ERROR}")
        pytest.skip(f"no rendering back end works here: {BACKEND_ERROR}")
    return BACKEND


@pytest.fixture(scope="module")
def arm() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(ARM_XML)


def rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)))


def default_scene():  # -> hdplan.Scene
    if not DEFAULT_SCENE.is_file():
        pytest.skip(f"{DEFAULT_SCENE} not written yet (issue 3)")
    import hdplan

    try:
        return hdplan.Scene.from_file(DEFAULT_SCENE)
    except (ImportError, AttributeError) as err:  # hdplan.mujoco.scene still being written
        pytest.skip(f"hdplan.Scene is not usable yet: {err}")


# -- replay -----------------------------------------------------------------------------


def test_cell_centers_formula() -> None:
    cells = np.array([[0, 0, 0], [7, 3, 5]])
    got = hr.cell_centers(cells, ranges_rad=RANGES, resolution=3)
    delta = (RANGES[:, 1] - RANGES[:, 0]) / 8
    np.testing.assert_allclose(got, RANGES[:, 0] + (cells + 0.5) * delta, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="out of the grid"):
        hr.cell_centers([[8, 0, 0]], ranges_rad=RANGES, resolution=3)


def test_cell_centers_match_scene() -> None:
    scene = default_scene()
    rng = np.random.default_rng(0)
    cells = rng.integers(0, 32, size=(20, scene.ndim))
    got = hr.cell_centers(cells, ranges_rad=scene.ranges, resolution=5)
    want = np.stack([scene.config(tuple(c), 5) for c in cells])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_trajectory_max_joint_timing() -> None:
    # Segment 1: joint 0 moves 1 rad (slowest), joint 1 0.5 rad -> 0.5 s at 2 rad/s.
    # A repeated waypoint is no segment. Segment 2 back: 0.5 s. Total 1.0 s, 11 frames.
    wp = [[0.0, 0.0], [1.0, 0.5], [1.0, 0.5], [0.0, 0.0]]
    traj = hr.trajectory_from_waypoints(wp, joint_speed=2.0, fps=10)
    assert len(traj) == 11
    assert traj.duration == pytest.approx(1.0)
    np.testing.assert_allclose(traj.times, np.arange(11) / 10, atol=1e-12)
    np.testing.assert_allclose(traj.q_rad[5], [1.0, 0.5], atol=1e-12)  # the turn, at 0.5 s
    np.testing.assert_allclose(traj.q_rad[2], [0.4, 0.2], atol=1e-12)  # linear in between
    step = np.abs(np.diff(traj.q_rad, axis=0)).max()
    assert step <= 2.0 / 10 + 1e-12  # no joint faster than its speed


def test_trajectory_per_joint_speed_and_partial_last_frame() -> None:
    # Joint 1 is the slow one here: 0.5 rad at 0.5 rad/s -> 1 s; 0.25 s more back at ...
    traj = hr.trajectory_from_waypoints([[0, 0], [1, 0.5]], joint_speed=[4.0, 0.5], fps=4)
    assert traj.duration == pytest.approx(1.0)
    traj = hr.trajectory_from_waypoints([[0.0], [0.25]], joint_speed=1.0, fps=10)
    np.testing.assert_allclose(traj.times, [0.0, 0.1, 0.2, 0.25], atol=1e-12)
    assert traj.q_rad[-1, 0] == 0.25


def test_trajectory_from_cells_exact_ends() -> None:
    path = [(0, 1, 2), (1, 2, 2), (2, 3, 3), (3, 3, 4)]
    q_start = np.array([-2.9, -1.3, -0.9])
    q_goal = np.array([-1.1, 0.05, 0.4])
    traj = hr.trajectory_from_cells(
        path, ranges_rad=RANGES, resolution=3, joint_speed=1.5, fps=25,
        q_start_rad=q_start, q_goal_rad=q_goal,
    )  # fmt: skip
    assert np.array_equal(traj.q_rad[0], q_start)
    assert np.array_equal(traj.q_rad[-1], q_goal)
    centres = hr.cell_centers(path, ranges_rad=RANGES, resolution=3)
    np.testing.assert_allclose(traj.waypoints_rad[1:-1], centres[1:-1])
    # One cell with both ends given: a move from start to goal.
    one = hr.trajectory_from_cells(
        [(0, 0, 0)], ranges_rad=RANGES, resolution=3, joint_speed=1.0, fps=10,
        q_start_rad=q_start, q_goal_rad=q_goal,
    )  # fmt: skip
    assert one.duration == pytest.approx(np.abs(q_goal - q_start).max())
    # Backtracking motion replays as given (there and back).
    motion = [(0, 0, 0), (1, 0, 0), (0, 0, 0)]
    back = hr.trajectory_from_cells(motion, ranges_rad=RANGES, resolution=3, joint_speed=1, fps=30)
    np.testing.assert_allclose(back.q_rad[0], back.q_rad[-1])
    assert back.duration == pytest.approx(2 * (RANGES[0, 1] - RANGES[0, 0]) / 8)


def test_replay_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="joint_speed"):
        hr.trajectory_from_waypoints([[0.0], [1.0]], joint_speed=0.0, fps=10)
    with pytest.raises(ValueError, match="fps"):
        hr.trajectory_from_waypoints([[0.0], [1.0]], joint_speed=1.0, fps=0)
    with pytest.raises(ValueError, match="q_goal_rad"):
        hr.trajectory_from_cells(
            [(0, 0, 0)], ranges_rad=RANGES, resolution=2, joint_speed=1, fps=1, q_goal_rad=[0, 0]
        )
    with pytest.raises(ValueError, match=r"\(K, 3\)"):
        hr.cell_centers([(0, 0)], ranges_rad=RANGES, resolution=2)


def test_qpos_from_q_holds_other_coordinates() -> None:
    hold = np.array([9.0, 8.0, 7.0, 6.0])
    out = hr.qpos_from_q([[1.0, 2.0], [3.0, 4.0]], hold_qpos=hold, qpos_adr=[3, 1])
    np.testing.assert_array_equal(out, [[9, 2, 7, 1], [9, 4, 7, 3]])
    np.testing.assert_array_equal(
        hr.qpos_from_q([5.0, 6.0], hold_qpos=hold, qpos_adr=[0, 2]), [5, 8, 6, 6]
    )
    with pytest.raises(ValueError, match="out of range"):
        hr.qpos_from_q([1.0], hold_qpos=hold, qpos_adr=[4])


# -- frames -----------------------------------------------------------------------------


@pytest.mark.parametrize(("width", "height"), [(160, 120), (1024, 768)])
def test_frame_size_and_content(gl: str, arm: mujoco.MjModel, width: int, height: int) -> None:
    assert arm.vis.global_.offwidth == 640  # 1024x768 is above the default buffer
    with hr.ArmRenderer(arm, width=width, height=height, quality=False) as r:
        frame = r.render(np.array([0.3, 0.7, -1.0]))
    assert frame.shape == (height, width, 3)
    assert frame.dtype == np.uint8
    assert frame.std() > MIN_STD
    assert arm.vis.global_.offwidth == 640  # the caller's model is not changed


def test_trajectory_frame_equals_direct_render(gl: str, arm: mujoco.MjModel) -> None:
    traj = hr.trajectory_from_waypoints(
        [[0.0, 0.0, 0.0], [1.2, 0.8, -1.2], [-0.5, 0.3, 1.0]], joint_speed=2.0, fps=10
    )
    frames = list(hr.render_frames(arm, traj.q_rad, width=160, height=120, camera=CAMERA))
    assert len(frames) == len(traj)
    k = len(traj) // 2
    with hr.ArmRenderer(arm, width=160, height=120, camera=CAMERA) as r:
        direct = r.render(traj.q_rad[k])
    assert rms(frames[k], direct) < RMS_SAME
    assert rms(frames[0], direct) > RMS_DIFFERENT  # the comparison can fail


def test_fast_and_quality_modes(gl: str, arm: mujoco.MjModel) -> None:
    q = np.array([0.3, 0.7, -1.0])
    with hr.ArmRenderer(arm, width=160, height=120, camera=CAMERA, quality=False) as r:
        assert r.model.vis.quality.shadowsize == 0 and r.model.vis.quality.offsamples == 0
        assert not r.quality
        fast = r.render(q)
    with hr.ArmRenderer(arm, width=160, height=120, camera=CAMERA, quality=True) as r:
        assert r.model.vis.quality.shadowsize == arm.vis.quality.shadowsize
        slow = r.render(q)
    assert fast.std() > MIN_STD and slow.std() > MIN_STD
    assert rms(fast, slow) > 0.5  # shadows and anti-aliasing show


def test_cameras(gl: str, arm: mujoco.MjModel) -> None:
    q = np.zeros(3)
    with hr.ArmRenderer(arm, width=160, height=120, camera="side") as r:
        side = r.render(q)
    with hr.ArmRenderer(arm, width=160, height=120) as r:  # default framing
        free = r.render(q)
        assert r.camera.distance > 0
    assert side.std() > MIN_STD and free.std() > MIN_STD
    assert rms(side, free) > RMS_DIFFERENT
    with pytest.raises(UnknownName, match="'side'"):
        hr.ArmRenderer(arm, width=16, height=16, camera="top")


def test_closed_renderer_and_bad_qpos(gl: str, arm: mujoco.MjModel) -> None:
    r = hr.ArmRenderer(arm, width=32, height=24)
    with pytest.raises(ValueError, match=r"\(nq,\) = \(3,\)"):
        r.render(np.zeros(2))
    r.close()
    r.close()
    with pytest.raises(RenderError, match="closed"):
        r.render(np.zeros(3))


# -- videos -----------------------------------------------------------------------------


def _frames(arm: mujoco.MjModel, n: int, width: int, height: int) -> list[np.ndarray]:
    q = np.stack([np.linspace(-1.0, 1.0, n), np.linspace(0.0, 1.0, n), np.zeros(n)], axis=1)
    return list(hr.render_frames(arm, q, width=width, height=height, camera=CAMERA))


def test_mp4_and_gif_read_back(gl: str, arm: mujoco.MjModel, tmp_path: Path) -> None:
    import imageio.v2 as imageio
    import imageio.v3 as iio

    frames = _frames(arm, 12, 160, 120)
    mp4, gif = tmp_path / "m.mp4", tmp_path / "m.gif"
    assert hr.write_video(iter(frames), mp4, fps=12, progress=False) == 12
    assert hr.write_video(frames, gif, fps=12, progress=False) == 12
    with imageio.get_reader(mp4, format="FFMPEG") as reader:  # type: ignore[arg-type]
        assert reader.count_frames() == 12
        first = reader.get_data(0)
        assert reader.get_meta_data()["fps"] == pytest.approx(12)
    assert first.shape == (120, 160, 3)
    assert rms(first, frames[0]) < 12.0  # lossy H.264 of the same picture
    back = iio.imread(gif, index=None)
    assert back.shape[:3] == (12, 120, 160)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.gif", "m.mp4"]  # no temporaries


def test_mp4_odd_size_is_padded_to_even(gl: str, arm: mujoco.MjModel, tmp_path: Path) -> None:
    import imageio.v2 as imageio

    out = tmp_path / "odd.mp4"
    hr.write_video(_frames(arm, 3, 161, 121), out, fps=5, progress=False)
    with imageio.get_reader(out, format="FFMPEG") as reader:  # type: ignore[arg-type]
        assert reader.get_data(0).shape == (122, 162, 3)


def test_failed_write_leaves_no_file(tmp_path: Path) -> None:
    frame = np.full((16, 16, 3), 128, dtype=np.uint8)

    def broken():
        yield frame
        yield frame
        raise RuntimeError("renderer died")

    for name in ("v.mp4", "v.gif"):
        with pytest.raises(RuntimeError, match="renderer died"):
            hr.write_video(broken(), tmp_path / name, fps=5, progress=False)
    old = tmp_path / "old.mp4"
    old.write_bytes(b"previous video")
    with pytest.raises(ValueError, match="frame 1"):
        hr.write_video([frame, frame[:8]], old, fps=5, progress=False)
    assert old.read_bytes() == b"previous video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.mp4"]
    with pytest.raises(ValueError, match="unknown video format"):
        hr.write_video([frame], tmp_path / "v.avi", fps=5)


def test_render_motion_video(gl: str, arm: mujoco.MjModel, tmp_path: Path) -> None:
    import imageio.v2 as imageio

    traj = hr.trajectory_from_cells(
        [(1, 2, 3), (2, 3, 3), (3, 3, 4)], ranges_rad=RANGES, resolution=3, joint_speed=2.0, fps=8
    )
    out = hr.render_motion_video(
        arm, traj, tmp_path / "arm.mp4", width=96, height=64, progress=False
    )
    with imageio.get_reader(out, format="FFMPEG") as reader:  # type: ignore[arg-type]
        assert reader.count_frames() == len(traj)
    with pytest.raises(ValueError, match="qpos_adr"):
        hr.render_motion_video(arm, traj.q_rad[:, :2], tmp_path / "x.mp4", fps=8)


# -- Fig. 11 strip ----------------------------------------------------------------------


def test_strip_inline(gl: str, arm: mujoco.MjModel, tmp_path: Path) -> None:
    from PIL import Image

    traj = hr.trajectory_from_waypoints(
        [[-1.0, 0.2, -0.5], [0.0, 0.9, -1.3], [1.0, 0.4, 0.6]], joint_speed=2.0, fps=15
    )
    out = tmp_path / "strip.png"
    image = hr.render_strip(
        arm, traj, out, n_poses=5, width=200, height=150, camera=CAMERA, trace_rgba=(0, 0, 1, 1)
    )
    assert out.is_file()
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), image)
    assert image.shape == (150, 200, 3) and image.std() > MIN_STD
    with hr.ArmRenderer(arm, width=200, height=150, camera=CAMERA, quality=True) as r:
        last_only = r.render(traj.q_rad[-1])
    assert rms(image, last_only) > RMS_DIFFERENT  # ghosts and trace are drawn
    blue = (image[..., 2] > 150) & (image[..., 0] < 60) & (image[..., 1] < 60)
    assert blue.sum() > 20  # the pure-blue trace
    tip = hr.end_effector_positions(arm, traj.q_rad)
    assert tip.shape == (len(traj), 3)
    assert np.linalg.norm(tip[0] - tip[-1]) > 0.1
    np.testing.assert_array_equal(hr.pick_poses(traj.q_rad, 5)[[0, -1]], [0, len(traj) - 1])


def test_strip_and_video_default_scene(gl: str, tmp_path: Path) -> None:
    scene = default_scene()
    q_start, q_goal = scene.keyframe("start"), scene.keyframe("goal")
    path = [scene.cell(q_start, 4), scene.cell(q_goal, 4)]
    traj = hr.scene_trajectory(
        scene, path, resolution=4, joint_speed=2.0, fps=10, q_start_rad=q_start, q_goal_rad=q_goal
    )
    image = hr.render_strip(scene, traj, tmp_path / "fig11.png", width=240, height=180)
    assert (tmp_path / "fig11.png").is_file() and image.std() > MIN_STD
    out = hr.render_motion_video(
        scene, traj, tmp_path / "m.gif", width=80, height=60, progress=False
    )
    assert out.stat().st_size > 0


# -- Fig. 10 C-space view ---------------------------------------------------------------


def _ball_map(n: int = 16) -> np.ndarray:
    idx = np.indices((n, n, n)).transpose(1, 2, 3, 0)
    return np.linalg.norm(idx - (n - 1) / 2, axis=-1) < n / 4


def test_obstacle_surface() -> None:
    occ = _ball_map(16)
    verts, faces = hr.obstacle_surface(occ, max_faces=400)
    assert 0 < len(faces) <= 400
    assert verts.min() >= -1 and verts.max() <= 16
    centre = np.linalg.norm(verts - 7.5, axis=1)
    assert abs(float(np.median(centre)) - 4.0) < 1.0  # the ball's radius, in cells
    assert len(hr.obstacle_surface(np.zeros((8, 8, 8), bool))[1]) == 0
    assert len(hr.obstacle_surface(np.ones((8, 8, 8), bool))[1]) == 0


def test_cspace_inline(tmp_path: Path) -> None:
    occ = _ball_map(16)
    path = [(1, 1, 1), (2, 2, 2), (3, 3, 3), (3, 4, 4)]
    visited = [(x, y, 2) for x in range(6) for y in range(6)]
    out = tmp_path / "fig10.png"
    image = hr.render_cspace(
        occ, out, path_cells=path, visited_cells=visited, ranges_rad=RANGES,
        joint_names=["yaw", "shoulder", "elbow"], title="test", figsize=(4, 3), dpi=50,
    )  # fmt: skip
    assert image.shape == (150, 200, 3)
    assert out.is_file() and out.stat().st_size > 1000
    red = (image[..., 0] > 150) & (image[..., 1] < 60) & (image[..., 2] < 60)
    assert red.sum() > 10  # the path
    with pytest.raises(ValueError, match="save_map_picture"):
        hr.render_cspace(np.zeros((4, 4), bool))


def test_cspace_default_scene(tmp_path: Path) -> None:
    scene = default_scene()
    occ = scene.world(4).occupancy()
    image = hr.render_cspace(
        occ, tmp_path / "fig10.png", ranges_rad=scene.ranges, joint_names=scene.joint_names,
        path_cells=[scene.cell(scene.keyframe("start"), 4), scene.cell(scene.keyframe("goal"), 4)],
        figsize=(4, 3), dpi=50,
    )  # fmt: skip
    assert image.std() > MIN_STD


# -- 2-D map pictures -------------------------------------------------------------------


def test_map_picture_colours(tmp_path: Path) -> None:
    from PIL import Image

    occ = np.zeros((20, 30), dtype=bool)
    occ[5:8, 10:20] = True
    path = [(2, 2), (3, 3), (4, 4), (10, 25)]
    visited = [(15, 5), (15, 6), (3, 3)]
    colors = hr.MapColors()
    s = 4
    out = tmp_path / "map.png"
    image = hr.save_map_picture(occ, path, visited, out, scale=s, marker_radius=3)
    assert image.shape == (20 * s, 30 * s, 3)
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), image)

    def px(cell: tuple[int, int]) -> tuple[int, ...]:
        return tuple(int(v) for v in image[cell[0] * s + s // 2, cell[1] * s + s // 2])

    assert px((6, 15)) == colors.obs
    assert px((0, 29)) == colors.free
    assert px((15, 5)) == colors.visited
    assert px((3, 3)) == colors.path  # the path is drawn over visited cells
    assert px((2, 2)) == colors.start
    assert px((10, 25)) == colors.goal
    flipped = hr.map_picture(occ, path, visited, scale=1, origin="lower", marker_radius=0)
    assert tuple(flipped[20 - 1 - 15, 5]) == colors.visited
    assert tuple(flipped[20 - 1 - 6, 15]) == colors.obs


def test_map_picture_bad_input() -> None:
    occ = np.zeros((4, 4), dtype=bool)
    with pytest.raises(ValueError, match="outside"):
        hr.map_picture(occ, [(4, 0)], [])
    with pytest.raises(ValueError, match="bool"):
        hr.map_picture(np.zeros((4, 4)), [], [])


def test_map_picture_512_is_fast(tmp_path: Path) -> None:
    import time

    rng = np.random.default_rng(1)
    occ = rng.random((512, 512)) < 0.1
    visited = rng.integers(0, 512, size=(50_000, 2))
    path = np.stack([np.arange(512), np.arange(512)], axis=1)
    start = time.perf_counter()
    hr.save_map_picture(occ, path, visited, tmp_path / "big.png")
    assert time.perf_counter() - start < 2.0


def test_map_picture_heat_counts_the_passes_of_each_cell() -> None:
    """motion_heat: a cell passed once has heat_low, the most passed heat_high, one in
    between lies strictly between them on the log scale; a legend strip is added."""
    occ = np.zeros((10, 12), dtype=bool)
    occ[0, 11] = True
    # (2, 2) passed 4 times, (2, 3) twice, (3, 3) and (2, 4) once
    motion = [(2, 2), (2, 3), (2, 2), (2, 3), (2, 2), (3, 3), (2, 2), (2, 4)]
    passes = {c: motion.count(c) for c in set(motion)}
    assert passes[(2, 2)] == 4 and passes[(2, 4)] == 1
    colors = hr.MapColors()
    image = hr.map_picture(occ, [], [], motion_cells=motion, motion_heat=True)
    assert image.shape == (10 + LEGEND_HEIGHT, 12, 3)
    assert tuple(image[2, 2]) == colors.heat_high
    assert tuple(image[2, 4]) == colors.heat_low
    mid = image[2, 3].astype(int)
    lo, hi = np.asarray(colors.heat_low), np.asarray(colors.heat_high)
    t = np.log(2) / np.log(4)  # 2 passes of at most 4, log scale: halfway
    assert np.all(np.abs(mid - (lo + t * (hi - lo))) <= 1)
    assert tuple(image[5, 5]) == colors.free and tuple(image[0, 11]) == colors.obs
    # drawn 3 cells wide: Free neighbours take the most passes around them, Obs stays
    wide = hr.map_picture(occ, [], [], motion_cells=motion, motion_heat=True, heat_width=3)
    assert tuple(wide[1, 2]) == colors.heat_high and tuple(wide[5, 5]) == colors.free
    with pytest.raises(ValueError, match="odd"):
        hr.map_picture(occ, [], [], motion_cells=motion, motion_heat=True, heat_width=2)
