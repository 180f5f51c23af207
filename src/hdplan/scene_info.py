"""``hdplan scenes FILE``: what a scene file offers to plan in, for people.

Lists the model's hinge joints with their ranges in degrees (or "continuous"),
which of them would be planned and which held with the given choice of joints and
hold keyframe, every other joint (held), and the keyframes with the planning
joints' values in degrees.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hdplan.scene import Scene, hinge_ids, wrap_deg


def describe_scene(
    path: Path,
    *,
    joints: Sequence[str] | str | None = None,
    hold: str | None = None,
    wrap: Sequence[str] = (),
) -> str:
    """A few lines describing a scene's joints and keyframes.

    Args:
      path: An MJCF scene file.
      joints, hold, wrap: As for :class:`hdplan.Scene` (the CLI's --joints, --hold,
        --wrap): decide which joints are planned, held, continuous.

    Raises:
      SceneError, UnknownName: As :meth:`hdplan.Scene.from_file`.
    """
    scene = Scene.from_file(path, joints=joints, hold=hold, wrap=list(wrap))
    m = scene.model
    planned = {n: i for i, n in enumerate(scene.joint_names)}
    hold_label = f"keyframe {scene.hold!r}" if scene.hold is not None else "qpos0"
    lines = [
        f"{path}: {m.njnt} joint(s), {len(hinge_ids(m))} hinge(s); planning "
        f"{scene.ndim} joint(s), the others held at {hold_label}",
        f"  {'joint':<18} {'type':<6} {'range [deg]':<22} role",
    ]
    for j in range(m.njnt):
        name = str(m.joint(j).name) or f"joint{j}"
        kind = _joint_kind(int(m.jnt_type[j]))
        if name in planned:
            i = planned[name]
            lo, hi = np.degrees(scene.ranges[i])
            rng = "continuous (circle)" if scene.periodic[i] else f"[{lo:.1f}, {hi:.1f}]"
            if not scene.periodic[i] and hi - lo > 360.0 + 1e-6:
                rng += " line"
            role = f"planned (axis {i + 1})"
        else:
            if kind == "hinge" and not m.jnt_limited[j]:
                rng = "continuous (circle)"
            elif m.jnt_limited[j]:
                lo, hi = np.degrees(m.jnt_range[j]) if kind == "hinge" else m.jnt_range[j]
                rng = f"[{lo:.1f}, {hi:.1f}]" + ("" if kind == "hinge" else " m")
            else:
                rng = "unlimited"
            role = "held"
        lines.append(f"  {name:<18} {kind:<6} {rng:<22} {role}")
    keys = scene.keyframe_names
    lines.append(f"  keyframes: {', '.join(keys) if keys else '(none)'}")
    for k in keys:
        q = scene.keyframe(k)
        shown = np.where(scene.periodic, wrap_deg(np.degrees(q)), np.degrees(q))
        deg = ", ".join(f"{v:.1f}" for v in shown)
        differ = scene.held_differences(k) if k != scene.hold else ()
        note = f"; held joints differ from the hold pose: {', '.join(differ)}" if differ else ""
        lines.append(f"    {k:<12} planned joints [deg]: {deg}{note}")
    return "\n".join(lines)


def _joint_kind(t: int) -> str:
    import mujoco

    return str(mujoco.mjtJoint(t).name.removeprefix("mjJNT_").lower())


__all__ = ["describe_scene"]
