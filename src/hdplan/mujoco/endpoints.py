"""What a scene target says about its start and goal: why a cell is not certified Free
(and what would certify it), the hold pose's warnings, and a collision the hold
pose causes. :func:`hdplan.targets.load_target` raises or warns with these lines.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidProblem

if TYPE_CHECKING:
    from hdplan.grid import Cell
    from hdplan.jointgrid import JointGrid
    from hdplan.mujoco.scene import Scene


def not_certified(
    scene: Scene, grid: JointGrid, what: str, cell: Cell, q: npt.NDArray[np.float64], depth: int
) -> str:
    """Why a start or goal cell is not certified Free, and what would certify it.

    Names the geom pairs that block it at the cell's centre (the distance the
    certificate needs against the distance they have), the least refinement depth
    and the least finer resolution at which the configuration's cell certifies (as
    far as they are tried), and the ``<exclude>`` for a pair that touches everywhere.
    """
    from hdplan.jointgrid import MAX_RESOLUTION
    from hdplan.mujoco.certify import exclude_hint

    certifier = scene.certifier()
    half = grid.cell_size / 2
    centre = grid.centre(cell)
    blocking = certifier.blocking(centre, half)[:3]
    res = grid.resolution
    parts = [f"the {what}'s cell {cell} at resolution {res} is not certified Free "
             f"(refinement depth {depth})"]  # fmt: skip
    if blocking:
        parts.append(
            "; at its centre "
            + "; ".join(
                f"{b.describe()} (moved apart by {', '.join(b.joints) or 'no planned joint'})"
                for b in blocking
            )
        )
    hints = []
    rng = np.random.default_rng(0)
    inside = centre + rng.uniform(-1.0, 1.0, size=(2000, len(half))) * half
    collides = np.flatnonzero(scene.in_collision_many(inside))
    if collides.size:
        pairs = scene.colliding_geoms(inside[collides[0]])
        hints.append(
            "the cell is not collision free (sampled inside it: "
            + ", ".join(f"{a} with {b}" for a, b in pairs[:2])
            + "), so no depth certifies it"
        )
    deeper = None if collides.size else certifier.depth_needed(centre, half)
    if deeper is not None and deeper > depth:
        hints.append(f"it certifies at --certify-depth {deeper} (certify_depth={deeper})")
    for finer in range(res + 1, min(res + 3, MAX_RESOLUTION) + 1):
        fine = scene.grid(finer)
        c = fine.centre(fine.cell(q))
        if not certifier.classify(c[None], fine.cell_size / 2, depth=depth)[1][0]:
            hints.append(f"it certifies at resolution {finer} (-l {finer})")
            break
    for b in blocking:
        if b.ids[0] >= 0 and b.ids[1] >= 0 and scene.touching_everywhere(*b.ids):
            hints.append(
                f"{b.body1} and {b.body2} touch at every configuration tried: add "
                f"{exclude_hint(b.body1, b.body2)} to the MJCF"
            )
    hints.append(
        "or choose a configuration further from obstacles, or centre cells (--cells centre)"
    )
    text = "; ".join(hints)
    return "".join(parts) + ". " + text[:1].upper() + text[1:]


def hold_label(scene: Scene) -> str:
    return f"keyframe {scene.hold!r}" if scene.hold is not None else "qpos0 (no hold keyframe)"


def hold_warnings(scene: Scene, specs: dict[str, str]) -> list[str]:
    """A warning for each held joint outside its range, and for each keyframe endpoint
    whose unplanned joints differ from the hold pose."""
    out = [
        f"{line} in the hold pose ({hold_label(scene)}); hold it inside (another --hold "
        "keyframe, or fix the model's qpos0/keyframe)"
        for line in scene.held_out_of_range()
    ]
    for what, spec in specs.items():
        if spec not in scene.keyframe_names or spec == scene.hold:
            continue
        differ = scene.held_differences(spec)
        if differ:
            out.append(
                f"the {what} keyframe {spec!r} sets joint(s) {', '.join(differ)} that are not "
                f"planned: they stay at the hold pose ({hold_label(scene)}), so the arm will "
                f"not reach {spec!r} exactly; plan them too (--joints all) or hold them there "
                f"(--hold {spec})"
            )
    return out


def free_cell(scene: Scene, q: npt.NDArray[np.float64], spec: str, grid: JointGrid,
               what: str) -> Cell:  # fmt: skip
    """scene.free_cell, with a collision the hold pose causes said so."""
    try:
        return scene.free_cell(q, grid, what=what)
    except InvalidProblem as e:
        held = scene.held_joints()
        if not held or "in collision" not in str(e):
            raise
        note = (
            f" The joints that are not planned ({', '.join(held)}) are held at {hold_label(scene)}."
        )
        if spec in scene.keyframe_names and spec != scene.hold:
            differ = scene.held_differences(spec)
            if differ and not scene.keyframe_collides(spec):
                note += (
                    f" Keyframe {spec!r} itself is collision free: the collision comes from "
                    f"holding {', '.join(differ)} at the hold pose; plan them too "
                    f"(--joints all) or choose another --hold."
                )
        raise InvalidProblem(str(e) + note) from None
