"""Replay and headless rendering: motion videos, Fig. 11 pose strips, Fig. 10 C-space views.

Importing this package does not import ``mujoco``. MuJoCo fixes its OpenGL back
end (``MUJOCO_GL``) when it is first imported, so call :func:`select_backend`
before anything imports mujoco (``hdplan.Scene`` does) if you want to choose it;
:class:`ArmRenderer` calls it itself otherwise::

    import hdplan.render as hr
    hr.select_backend()                      # "egl", else "osmesa"; honours MUJOCO_GL
    scene = hdplan.Scene.from_file("models/hd_arm/scene.xml")
    traj = hr.scene_trajectory(scene, result.path, resolution=7,
                               joint_speed=1.0, fps=30)
    hr.render_motion_video(scene, traj, "hdi.mp4")
    hr.render_strip(scene, traj, "fig11.png")
    hr.render_cspace(occupancy, "fig10.png", path_cells=result.path,
                     visited_cells=result.visited, ranges_rad=scene.ranges)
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
from hdplan.render.motion import full_qpos, render_frames, render_motion_video
from hdplan.render.renderer import ArmRenderer, CameraSpec, FreeCamera, default_camera
from hdplan.render.replay import (
    Trajectory,
    cell_centers,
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
    "ProbeResult",
    "Trajectory",
    "active_backend",
    "cell_centers",
    "default_camera",
    "end_effector_positions",
    "full_qpos",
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
