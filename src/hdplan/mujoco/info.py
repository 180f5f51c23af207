"""``hdplan scenes FILE``: what a scene file offers to plan in, for people.

Lists the model's joints with their ranges (hinges in degrees or "continuous",
slides in metres), which of them would be planned and which held with the given
choice of joints and hold keyframe, a warning for a held joint outside its range,
the keyframes with the planning joints' values in degrees, and what MuJoCo's
collision check will and will not see: the arm's geoms that are drawn, the pairs
of collision geoms it never tests (excluded, in one body, filtered as parent and
child) and the pairs in contact at the hold pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from hdplan.mujoco.joints import format_joint_range, hinge_ids, wrap_deg
from hdplan.mujoco.scene import Scene
from hdplan.mujoco.visual import arm_geom_groups


def describe_scene(
    path: Path,
    *,
    joints: Sequence[str] | str | None = None,
    hold: str | None = None,
    wrap: Sequence[str] = (),
) -> str:
    """A few lines describing a scene's joints, keyframes and collision pairs.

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
    held = scene.held_joints()
    others = (
        f"the others held at {hold_label}"
        if held
        else f"none held (every joint is planned; the pose starts from {hold_label})"
    )
    lines = [
        f"{path}: {m.njnt} joint(s), {len(hinge_ids(m))} hinge(s); planning "
        f"{scene.ndim} joint(s), {others}",
    ]
    rows = [("joint", "type", "range", "role")]
    for j in range(m.njnt):
        name = str(m.joint(j).name) or f"joint{j}"
        kind_id = int(m.jnt_type[j])
        kind = _joint_kind(kind_id)
        if name in planned:
            i = planned[name]
            lo, hi = scene.ranges[i]
            rng = (
                "continuous (circle)" if scene.periodic[i] else format_joint_range(kind_id, lo, hi)
            )
            if not scene.periodic[i] and np.degrees(hi - lo) > 360.0 + 1e-6:
                rng += " line"
            role = f"planned (axis {i + 1})"
        else:
            if kind == "hinge" and not m.jnt_limited[j]:
                rng = "continuous (circle)"
            elif m.jnt_limited[j] and kind in ("hinge", "slide"):
                rng = format_joint_range(kind_id, *m.jnt_range[j])
            else:
                rng = "unlimited"
            role = "held"
        rows.append((name, kind, rng, role))
    lines += _table(rows)
    lines += [f"  warning: {w}" for w in scene.held_out_of_range()]
    keys = scene.keyframe_names
    lines.append(f"  keyframes: {', '.join(keys) if keys else '(none)'}")
    width = max((len(k) for k in keys), default=0)
    for k in keys:
        q = scene.keyframe(k)
        shown = np.where(scene.periodic, wrap_deg(np.degrees(q)), np.degrees(q))
        deg = ", ".join(f"{v:.1f}" for v in shown)
        differ = scene.held_differences(k) if k != scene.hold else ()
        note = f"; held joints differ from the hold pose: {', '.join(differ)}" if differ else ""
        lines.append(f"    {k:<{width}}  planned joints [deg]: {deg}{note}")
    lines += _drawn(m)
    lines += _collision_lines(scene, hold_label)
    return "\n".join(lines)


def _table(rows: Sequence[tuple[str, ...]]) -> list[str]:
    """Rows as columns as wide as their widest cell (any name length)."""
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    return [
        "  " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]


def _drawn(m: mujoco.MjModel) -> list[str]:
    """Which of the arm's geoms the pictures draw (see :func:`arm_geom_groups`)."""
    groups, shown, fallback = arm_geom_groups(m)
    if not shown:
        return []
    if fallback:
        return [
            f"  drawn: no geom of the arm is in the rendered groups 0-2; the pictures draw "
            f"its {shown} collision geom(s) of group(s) {_groups(groups)} instead"
        ]
    return [f"  drawn: {shown} geom(s) of the arm in group(s) {_groups(groups)}"]


def _groups(groups: Sequence[int]) -> str:
    return ", ".join(str(g) for g in groups)


def _collision_lines(scene: Scene, hold_label: str) -> list[str]:
    """The collision geom pairs MuJoCo never tests, and those in contact at the hold pose."""
    m = scene.collision_model
    never = never_tested_pairs(m)
    out = []
    if never:
        out.append(f"  never tested by MuJoCo ({sum(len(v) for v in never.values())} pair(s) "
                   "of collision geoms on the arm):")  # fmt: skip
        for reason, pairs in never.items():
            shown = ", ".join(f"{a}-{b}" for a, b in pairs[:8])
            more = f", and {len(pairs) - 8} more" if len(pairs) > 8 else ""
            out.append(f"    {reason}: {shown}{more}")
    else:
        out.append("  never tested by MuJoCo: none (every pair of collision geoms is checked)")
    contacts = contacts_at_hold(scene)
    if contacts:
        listing = ", ".join(f"{a}-{b}" for a, b in contacts)
        out.append(f"  in contact at the hold pose ({hold_label}): {listing}")
    else:
        out.append(f"  in contact at the hold pose ({hold_label}): none")
    return out


def _geom_label(m: mujoco.MjModel, g: int) -> str:
    name = m.geom(g).name
    return str(name) if name else f"{m.body(int(m.geom_bodyid[g])).name}/geom{g}"


def never_tested_pairs(m: mujoco.MjModel) -> dict[str, list[tuple[str, str]]]:
    """Pairs of collision geoms (contype/conaffinity that would touch), at least one on a
    moving body, that MuJoCo's collision pass never tests, by reason:

    - "excluded": an ``<exclude>`` of their two bodies;
    - "same body": their bodies are welded together (the same weld body);
    - "parent-filtered": one's weld body is the other's weld parent, neither the
      world (MuJoCo exempts the world body, so a link on a base welded to the world
      is tested against that base), unless the model disables the filter.

    An explicit ``<pair>`` of two geoms is always tested and is left out.
    """
    from hdplan.mujoco.certify import EXCLUDED, PARENT, SAME_BODY, pair_filter

    reasons = {
        EXCLUDED: "excluded (<exclude>)",
        SAME_BODY: "same body (welded together)",
        PARENT: "parent-filtered (parent and child)",
    }
    weld = np.asarray(m.body_weldid)[np.asarray(m.geom_bodyid)]
    explicit = {
        (min(int(a), int(b)), max(int(a), int(b)))
        for a, b in zip(m.pair_geom1, m.pair_geom2, strict=True)
    }
    collide = np.flatnonzero((np.asarray(m.geom_contype) != 0) | (m.geom_conaffinity != 0))
    out: dict[str, list[tuple[str, str]]] = {}
    for i, g1 in enumerate(collide):
        later = collide[i + 1 :]
        for g2, why in zip(later, pair_filter(m, int(g1), later), strict=True):
            if weld[g1] == 0 and weld[g2] == 0:
                continue  # the world's own geoms: they never move against each other
            if why not in reasons or (int(g1), int(g2)) in explicit:
                continue  # tested, or bitmasks that never touch, or an explicit <pair>
            out.setdefault(reasons[why], []).append(
                (_geom_label(m, int(g1)), _geom_label(m, int(g2)))
            )
    return out


def contacts_at_hold(scene: Scene) -> list[tuple[str, str]]:
    """Geom pairs in contact with every joint at the hold pose (MuJoCo's own check)."""
    m = scene.collision_model
    d = mujoco.MjData(m)
    d.qpos[:] = scene.hold_qpos
    mujoco.mj_kinematics(m, d)
    mujoco.mj_collision(m, d)
    pairs: list[tuple[str, str]] = []
    for g1, g2 in d.contact.geom[: d.ncon]:
        pair = (_geom_label(m, int(g1)), _geom_label(m, int(g2)))
        if pair not in pairs:
            pairs.append(pair)
    return pairs


def _joint_kind(t: int) -> str:
    return str(mujoco.mjtJoint(t).name.removeprefix("mjJNT_").lower())


__all__ = ["contacts_at_hold", "describe_scene", "never_tested_pairs"]
