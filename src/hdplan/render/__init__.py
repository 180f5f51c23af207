"""Replay and headless rendering: motion videos, Fig. 11 pose strips, Fig. 10 C-space views.

Importing this package does not import ``mujoco``. MuJoCo fixes its OpenGL back
end (``MUJOCO_GL``) when it is first imported, so call :func:`select_backend`
before anything imports mujoco (``hdplan.Scene`` does) if you want to choose it;
:class:`ArmRenderer` calls it itself otherwise::

    import hdplan.render as hr
    hr.select_backend()                      # "egl", else "osmesa"; honours MUJOCO_GL
    scene = hdplan.Scene.from_file("models/hd_arm/scene.xml")
    traj = hr.grid_trajectory(scene.grid(7), result.path, joint_speed=1.0, fps=30)
    arm = dict(qpos_adr=scene.qpos_adr, hold_qpos=scene.hold_qpos)
    hr.render_motion_video(scene.model, traj, "hdi.mp4", **arm)
    hr.render_strip(scene.model, traj, "fig11.png", **arm)
    hr.render_cspace(occupancy, "fig10.png", path_cells=result.path,
                     visited_cells=result.visited, ranges_rad=scene.ranges)

The functions take arrays (a model, joint values, qpos rows, occupancy grids) and
a :class:`hdplan.jointgrid.JointGrid`; they never read a scene or a result.
"""

from __future__ import annotations

from hdplan.render.backend import (
    AUTO_ORDER,
    INSTALL_HINTS,
    ProbeResult,
    active_backend,
    probe_backend,
    select_backend,
)
from hdplan.render.cspace import obstacle_surface, render_cspace
from hdplan.render.mapimage import MapColors, heat_width, map_picture, save_map_picture
from hdplan.render.motion import PosedModel, full_qpos, render_frames, render_motion_video
from hdplan.render.renderer import (
    ArmRenderer,
    CameraSpec,
    FreeCamera,
    check_camera_reach,
    default_camera,
)
from hdplan.render.replay import (
    Trajectory,
    cell_centers,
    grid_trajectory,
    qpos_from_q,
    scene_trajectory,
    trajectory_from_cells,
    trajectory_from_waypoints,
)
from hdplan.render.strip import end_effector_positions, pick_poses, render_strip
from hdplan.render.video import write_video

__all__ = [
    "AUTO_ORDER",
    "INSTALL_HINTS",
    "ArmRenderer",
    "CameraSpec",
    "FreeCamera",
    "MapColors",
    "PosedModel",
    "ProbeResult",
    "Trajectory",
    "active_backend",
    "cell_centers",
    "check_camera_reach",
    "default_camera",
    "end_effector_positions",
    "full_qpos",
    "grid_trajectory",
    "heat_width",
    "map_picture",
    "obstacle_surface",
    "pick_poses",
    "probe_backend",
    "qpos_from_q",
    "render_cspace",
    "render_frames",
    "render_motion_video",
    "render_strip",
    "save_map_picture",
    "scene_trajectory",
    "select_backend",
    "trajectory_from_cells",
    "trajectory_from_waypoints",
    "write_video",
]
