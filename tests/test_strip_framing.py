"""Fig. 11 strip framing: the free camera fitted to the volume the arm sweeps along the path.

Measured on real segmentation renders: the union of the arm's pixels over the
trajectory's samples must span at least 60 % of the frame's width or height and
touch no edge of the frame (nothing cut off).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hdplan
import hdplan.render as hr
from conftest import MODELS
from hdplan.render.renderer import FreeCamera
from hdplan.render.strip import strip_camera
from hdplan.targets import load_target

SCENE = MODELS / "hd_arm" / "scene.xml"
W, H = 400, 300


def _arm_box(view: FreeCamera | None) -> tuple[tuple[int, int, int, int], FreeCamera]:
    """(x0, y0, x1, y1) of the arm's pixels over the path, and the camera the strip uses."""
    try:
        hr.select_backend()
    except hdplan.errors.RenderError as e:
        pytest.skip(f"no OpenGL back end: {e}")
    target = load_target(SCENE, resolution=5)
    result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
    assert result.success
    traj = hr.scene_trajectory(
        target.scene, result.path, resolution=5, joint_speed=math.radians(90), fps=10,
        q_start_rad=target.q_start_rad, q_goal_rad=target.q_goal_rad,
    )  # fmt: skip
    model, rows = hr.full_qpos(target.scene, traj)
    camera = strip_camera(model, rows, view, width=W, height=H)
    assert isinstance(camera, FreeCamera) and camera.distance is not None
    moving_geom = np.asarray(model.body_weldid)[model.geom_bodyid] != 0
    union = np.zeros((H, W), dtype=bool)
    with hr.ArmRenderer(model, width=W, height=H, camera=camera, quality=False) as r:
        for q in [*rows[:: max(1, len(rows) // 40)], rows[-1]]:
            ids = r.render_segmentation(np.asarray(q))
            union |= (ids >= 0) & moving_geom[np.maximum(ids, 0)]
    ys, xs = np.nonzero(union)
    return (int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())), camera


@pytest.mark.parametrize(
    "view", [None, FreeCamera(azimuth=-90.0, elevation=-25.0)], ids=["default", "side"]
)
def test_strip_camera_fills_the_frame_with_the_swept_arm(view: FreeCamera | None) -> None:
    """The swept poses span >= 60 % of the width or height; no arm pixel on the frame's edge."""
    (x0, y0, x1, y1), camera = _arm_box(view)
    if view is not None:
        assert (camera.azimuth, camera.elevation) == (view.azimuth, view.elevation)
    assert x0 > 0 and y0 > 0 and x1 < W - 1 and y1 < H - 1, f"cut off: box {(x0, y0, x1, y1)}"
    span = max((x1 - x0 + 1) / W, (y1 - y0 + 1) / H)
    assert span >= 0.6, f"the arm spans only {span:.0%} of the frame"


def test_strip_camera_keeps_a_camera_given_in_full() -> None:
    """A free camera with a distance, or a scene camera, is used exactly as given."""
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(SCENE))
    given = FreeCamera(distance=3.0)
    assert strip_camera(model, model.qpos0[None], given, width=W, height=H) is given
    assert strip_camera(model, model.qpos0[None], "top", width=W, height=H) == "top"
