"""How much of the Fig. 11 strip's frame the arm fills: the old framing against the fitted camera.

    python scripts/strip_framing.py            # scene and scene_mesh, HD-I at 128^3

For each shipped scene: plan with HD-I, then render segmentation images (800x600,
as the strip) of the arm along the path with each camera and print the share of
the frame's width and height the arm's pixels span over the path, and whether
they touch the frame's edge (cut off).
"""

from __future__ import annotations

import math
import sys

import numpy as np

import hdplan
import hdplan.render as hr
from hdplan.render.renderer import default_camera
from hdplan.render.strip import strip_camera
from hdplan.targets import load_target

W, H = 800, 600


def main() -> int:
    hr.select_backend()
    for name in ("scene", "scene_mesh"):
        target = load_target(name, resolution=7)
        result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
        traj = hr.scene_trajectory(
            target.scene, result.path, resolution=7, joint_speed=math.radians(90), fps=10,
            q_start_rad=target.q_start_rad, q_goal_rad=target.q_goal_rad,
        )  # fmt: skip
        model, rows = hr.full_qpos(target.scene, traj)
        moving = np.asarray(model.body_weldid)[model.geom_bodyid] != 0
        cameras = {
            "old (default_camera)": default_camera(model, frame_qpos=rows),
            "fitted (strip_camera)": strip_camera(model, rows, None, width=W, height=H),
        }
        for label, camera in cameras.items():
            union = np.zeros((H, W), dtype=bool)
            with hr.ArmRenderer(model, width=W, height=H, camera=camera, quality=False) as r:
                for q in rows[:: max(1, len(rows) // 40)]:
                    ids = r.render_segmentation(q)
                    union |= (ids >= 0) & moving[np.maximum(ids, 0)]
            ys, xs = np.nonzero(union)
            edge = xs.min() == 0 or ys.min() == 0 or xs.max() == W - 1 or ys.max() == H - 1
            print(
                f"{name:<11} {label:<22} width {(xs.max() - xs.min() + 1) / W:4.0%}  "
                f"height {(ys.max() - ys.min() + 1) / H:4.0%}  {'cut off' if edge else 'inside'}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
