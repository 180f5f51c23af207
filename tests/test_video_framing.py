"""Videos framed like the strip, with a still first and last pose, a bounded length or
the one asked for (--duration), and 2-D pictures that say "1 pass"."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path

import numpy as np
import pytest

import hdplan
import hdplan.render as hr
from conftest import MODELS
from hdplan import cli
from hdplan.errors import InvalidOption
from hdplan.render.mapimage import passes
from hdplan.render.options import RenderOptions
from hdplan.render.outputs import VIDEO_BOUNDS_S, VIDEO_HOLD_S, render_outputs
from hdplan.render.strip import strip_camera
from hdplan.targets import load_target

SCENE = MODELS / "hd_arm" / "scene.xml"
FPS = 10.0


@pytest.fixture(scope="module")
def planned() -> tuple[object, object]:
    target = load_target(SCENE, resolution=4)
    result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
    assert result.success
    return target, result


def _frames(path: Path) -> list[np.ndarray]:
    import imageio.v2 as imageio

    with contextlib.closing(imageio.get_reader(path)) as reader:
        return [np.asarray(f, dtype=np.float64) for f in reader]


def _rms(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_a_short_motion_is_slowed_to_the_lower_bound_and_held(
    gl: str, planned: tuple, tmp_path: Path
) -> None:
    target, result = planned
    out = tmp_path / "v.mp4"
    opts = RenderOptions(width=96, height=72, fps=FPS, gl=gl, joint_speed_deg=900.0)
    render_outputs(target, result, opts, video=out)
    frames = _frames(out)
    hold = round(VIDEO_HOLD_S * FPS)

    def motion(speed_deg: float) -> hr.Trajectory:
        return hr.grid_trajectory(target.grid, list(result.path), fps=FPS,
                                  joint_speed=math.radians(speed_deg),
                                  q_start_rad=target.q_start_rad,
                                  q_goal_rad=target.q_goal_rad)  # fmt: skip

    natural = motion(900.0).duration
    assert natural < VIDEO_BOUNDS_S[0]  # too short at 900 deg/s: it lasts the lower bound
    slowed = motion(900.0 * natural / VIDEO_BOUNDS_S[0])
    assert slowed.duration == pytest.approx(VIDEO_BOUNDS_S[0])
    assert len(frames) == len(slowed) + 2 * hold
    # The first and last poses stand still for the hold; the motion then moves.
    assert max(_rms(frames[0], f) for f in frames[1:hold]) < 2.0
    assert max(_rms(frames[-1], f) for f in frames[-hold:-1]) < 2.0
    assert _rms(frames[0], frames[-1]) > 3.0


def test_duration_sets_the_motion_length(gl: str, planned: tuple, tmp_path: Path) -> None:
    target, result = planned
    out = tmp_path / "d.mp4"
    opts = RenderOptions(width=64, height=48, fps=FPS, gl=gl, duration=2.0)
    render_outputs(target, result, opts, video=out)
    hold = round(VIDEO_HOLD_S * FPS)
    assert len(_frames(out)) - 2 * hold in (21, 22)  # 2 s at 10 fps, both ends shown
    with pytest.raises(InvalidOption, match="--duration must be a number of seconds > 0"):
        render_outputs(target, result, RenderOptions(fps=FPS, duration=0.0), video=out)


def test_a_given_joint_speed_is_kept(gl: str, planned: tuple, tmp_path: Path) -> None:
    target, result = planned
    out = tmp_path / "s.mp4"
    opts = RenderOptions(width=64, height=48, fps=FPS, gl=gl, joint_speed_deg=90.0, bounds=False)
    render_outputs(target, result, opts, video=out)
    natural = hr.grid_trajectory(target.grid, list(result.path), joint_speed=math.radians(90),
                                 fps=FPS, q_start_rad=target.q_start_rad,
                                 q_goal_rad=target.q_goal_rad)  # fmt: skip
    assert len(_frames(out)) == len(natural) + 2 * round(VIDEO_HOLD_S * FPS)


def test_the_video_camera_is_the_strips(gl: str, planned: tuple, tmp_path: Path) -> None:
    """The video's first frame is the strip's framing of the same motion."""
    target, result = planned
    scene = target.scene
    traj = hr.grid_trajectory(
        target.grid,
        list(result.path),
        joint_speed=1.5,
        fps=FPS,
        q_start_rad=target.q_start_rad,
        q_goal_rad=target.q_goal_rad,
    )
    out = hr.render_motion_video(scene, traj, tmp_path / "m.mp4", width=120, height=90,
                                 progress=False, quality=False)  # fmt: skip
    _, rows = hr.full_qpos(scene, traj)
    camera = strip_camera(scene.model, rows, width=120, height=90)
    with hr.ArmRenderer(scene.model, width=120, height=90, camera=camera, quality=False) as r:
        fitted = r.render(rows[0]).astype(np.float64)
    with hr.ArmRenderer(scene.model, width=120, height=90, quality=False, frame_qpos=rows) as r:
        wide = r.render(rows[0]).astype(np.float64)
    first = _frames(out)[0]
    near, far = _rms(first, fitted), _rms(first, wide)
    assert 2 * near < far, (near, far)  # MP4 blurs both a little


def test_the_cli_takes_duration(gl: str, tmp_path: Path) -> None:
    out = tmp_path / "c.mp4"
    code = cli.main(["plan", str(SCENE), "-l", "4", f"--video={out}", "--duration", "1",
                     "--fps", "10", "--width", "64", "--height", "48"])  # fmt: skip
    assert code == 0
    assert len(_frames(out)) - 2 * round(VIDEO_HOLD_S * 10) in (11, 12)
    assert cli.main(["plan", str(SCENE), "-l", "4", "--duration", "1"]) == 2  # no --video


def test_the_plural_of_pass() -> None:
    assert passes(1) == "1 pass" and passes(2) == "2 passes"


# -- 2-D pictures: axis labels and seam crossings ------------------------------------------


def test_pictures_get_axis_labels() -> None:
    from hdplan.render.mapimage import LABEL_MARGIN, map_picture

    occ = np.zeros((20, 30), dtype=bool)
    plain = map_picture(occ, [(2, 2), (3, 3)], [], scale=2)
    labelled = map_picture(occ, [(2, 2), (3, 3)], [], scale=2, axis_labels=("row", "column"))
    assert labelled.shape == (plain.shape[0] + LABEL_MARGIN, plain.shape[1] + LABEL_MARGIN, 3)
    assert np.array_equal(labelled[: plain.shape[0], LABEL_MARGIN:], plain)
    left, below = labelled[:, :LABEL_MARGIN], labelled[plain.shape[0] :, LABEL_MARGIN:]
    assert (left < 128).any() and (below < 128).any()  # text in both margins


def test_a_seam_crossing_is_drawn_as_one_crossing() -> None:
    from hdplan.render.mapimage import MapColors, map_picture, seam_crossings

    occ = np.zeros((10, 12), dtype=bool)
    path = [(4, 2), (4, 1), (4, 0), (4, 11), (4, 10)]  # across the columns' seam
    cells = np.asarray(path)
    assert [
        (tuple(a), tuple(b), ax) for a, b, ax in seam_crossings(cells, (10, 12), (False, True))
    ] == [((4, 0), (4, 11), 1)]
    assert seam_crossings(cells, (10, 12), (False, False)) == []
    s = 8
    image = map_picture(occ, path, [], scale=s, periodic=(False, True), marker_radius=2)
    red = np.all(image == MapColors().path, axis=2)
    row = slice(4 * s, 5 * s)
    assert red[row, 0].any() and red[row, -1].any()  # the path reaches both edges
    above = red[4 * s - s // 2 : 4 * s, :]  # just above the path's row of cells
    assert above[:, :s].any() and above[:, -s:].any()  # the triangles on both edges
    flat = map_picture(occ, path, [], scale=s, marker_radius=2)
    assert not np.all(flat == MapColors().path, axis=2)[4 * s - s // 2 : 4 * s].any()


def test_the_cli_picture_of_a_two_joint_scene_is_labelled(tmp_path: Path) -> None:
    from PIL import Image

    xml = tmp_path / "two.xml"
    xml.write_text(
        '<mujoco><compiler angle="radian"/><worldbody>'
        '<geom name="wall" type="box" size="0.05 0.3 0.3" pos="0.45 0 0.3"/>'
        '<body name="b1" pos="0 0 0.3"><joint name="yaw" axis="0 0 1"/>'
        '<geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>'
        '<body name="b2" pos="0.3 0 0"><joint name="yaw2" axis="0 0 1" range="-2.5 2.5"/>'
        '<geom type="capsule" fromto="0.04 0 0 0.25 0 0" size="0.03"/></body></body>'
        '</worldbody><keyframe><key name="start" qpos="2.5 0"/>'
        '<key name="goal" qpos="-2.5 0.3"/></keyframe></mujoco>'
    )
    out = tmp_path / "p.png"
    assert cli.main(["plan", str(xml), "--joints", "yaw,yaw2", "-l", "5", f"--picture={out}"]) == 0
    from hdplan.render.mapimage import LABEL_MARGIN, LEGEND_HEIGHT
    from hdplan.render.outputs import _picture_scale

    image = np.asarray(Image.open(out).convert("RGB"))
    side = 32 * _picture_scale((32, 32))
    assert image.shape == (side + LEGEND_HEIGHT + LABEL_MARGIN, side + LABEL_MARGIN, 3)
