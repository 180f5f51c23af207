"""Which of a model's geoms the pictures draw: the arm's visual groups, or its collision ones.

MuJoCo draws geom groups 0, 1 and 2 by default (:data:`RENDERED_GROUPS`);
Menagerie robots put their visual meshes in group 2 and collision geoms in group 3.
A robot whose visual meshes were stripped has only group-3 geoms left: the
pictures then draw those (:func:`arm_geom_groups` says so, ``fallback``), and
``hdplan scenes FILE`` and the targets report it. These functions read the model's
arrays only: importing this module does not import ``mujoco``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import mujoco

__all__ = ["RENDERED_GROUPS", "arm_geom_groups", "drawn_geoms", "moving_bodies"]


def moving_bodies(model: mujoco.MjModel) -> npt.NDArray[np.bool_]:
    """(nbody,) bool: bodies that move relative to the world (not welded to it)."""
    return np.asarray(model.body_weldid != 0)


#: The geom groups MuJoCo draws by default (``MjvOption.geomgroup``): 0, 1 and 2.
#: Menagerie robots put their visual meshes in group 2 and collision geoms in group 3.
RENDERED_GROUPS = (0, 1, 2)


def arm_geom_groups(model: mujoco.MjModel) -> tuple[tuple[int, ...], int, bool]:
    """Which groups of the arm's geoms (on moving bodies, not transparent) are drawn.

    Returns:
      (groups, count, fallback): the groups drawn and how many of the arm's geoms
      they hold. Where the arm has a geom in :data:`RENDERED_GROUPS`, those groups
      (fallback False); where it has none there (a robot whose visual meshes were
      stripped: only its group-3 collision geoms are left), the groups its geoms
      are in, which the renderer then turns on (fallback True). ((), 0, False)
      for a model with no moving geom.
    """
    moving = moving_bodies(model)[np.asarray(model.geom_bodyid)]
    arm = moving & (np.asarray(model.geom_rgba)[:, 3] > 0)
    group = np.asarray(model.geom_group)
    shown = arm & np.isin(group, RENDERED_GROUPS)
    if shown.any():
        return tuple(sorted({int(g) for g in group[shown]})), int(shown.sum()), False
    if not arm.any():
        return (), 0, False
    return tuple(sorted({int(g) for g in group[arm]})), int(arm.sum()), True


def drawn_geoms(model: mujoco.MjModel) -> npt.NDArray[np.bool_]:
    """(ngeom,) bool: the geoms a picture shows (the rendered groups, and the arm's
    collision groups where it has nothing else: :func:`arm_geom_groups`), not
    transparent ones."""
    groups, _, fallback = arm_geom_groups(model)
    drawn = set(RENDERED_GROUPS) | (set(groups) if fallback else set())
    group = np.asarray(model.geom_group)
    return np.asarray(np.isin(group, sorted(drawn)) & (np.asarray(model.geom_rgba)[:, 3] > 0))
