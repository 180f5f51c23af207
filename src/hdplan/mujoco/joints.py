"""The planning joints of a MuJoCo model: which hinges, their ranges, which are circles.

:class:`hdplan.Scene` chooses its planning joints here (:func:`select_joints`), reads
their ranges [rad] (:func:`joint_ranges`), and which of them are continuous
(:func:`periodic_joints`); every message names the scene (``where``) and what to
fix in the MJCF.

Continuous joints
-----------------
A hinge without limits (``limited="false"``) is a continuous joint: its axis is
the circle [-pi, pi), whose last cell neighbours its first (``Scene.periodic``;
planners take it through ``Problem.periodic``, see :mod:`hdplan.grid`). A limited
hinge whose range is exactly one turn (2 pi) can be declared continuous with
``wrap=[name]``. A limited hinge whose range is wider than one turn (a UR5e's
+-2 pi) stays a line: both ends are the same pose, but the joint cannot pass its
limits, so going round is not a move. Values on a circular axis are taken modulo
2 pi and shown in (-180, 180] degrees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.errors import SceneError, UnknownName
from hdplan.mujoco.mjcf import declared_joint_attrs, limited_false

__all__ = [
    "DEFAULT_NUM_JOINTS",
    "MAX_HINGE_RAD",
    "QPOS_WIDTH",
    "SCALAR_JOINTS",
    "TURN_TOL",
    "format_joint_range",
    "format_joint_value",
    "hinge_ids",
    "joint_name",
    "joint_ranges",
    "periodic_joints",
    "select_joints",
    "wrap_deg",
]

# Default number of planning joints: the first three hinges (the paper's 3-D arm).
DEFAULT_NUM_JOINTS = 3

# A range this close to 2 pi [rad] is one full turn (``wrap=`` accepts it).
TURN_TOL = 1e-3

# The farthest a planning hinge's range may reach from 0 [rad] (about 1,600 turns):
# beyond it a cell's centre has no meaningful angle.
MAX_HINGE_RAD = 1e4

RealArray = npt.NDArray[np.float64]


def select_joints(
    model: mujoco.MjModel, joints: Sequence[str] | int | str | None, *, where: str
) -> list[int]:
    """The planning joints' ids: hinge names in planning order, a number n for the
    first n hinges, ``"all"`` (or ``["all"]``) for every hinge, or None for the
    first :data:`DEFAULT_NUM_JOINTS`.

    Raises:
      SceneError, UnknownName: Fewer than 2 hinges, a joint that is no hinge, a
        name twice (the message lists the hinges there are).
    """
    m = model
    hinges = hinge_ids(m)
    if _means_all(joints):
        if len(hinges) < 2:
            raise SceneError(f"{where} has {len(hinges)} hinge joint(s); plan at least 2")
        return hinges
    if joints is None or isinstance(joints, int):
        want = min(DEFAULT_NUM_JOINTS, len(hinges)) if joints is None else int(joints)
        listing = ", ".join(repr(joint_name(m, j)) for j in hinges) or "none"
        if joints is None and want < 2:
            raise SceneError(
                f"{where} has {len(hinges)} hinge joint(s) ({listing}); planning "
                "needs at least 2: add hinge joints to the model"
            )
        if want < 2:
            raise SceneError(f"plan at least 2 joints, got {want}")
        if len(hinges) < want:
            raise SceneError(
                f"{where} has {len(hinges)} hinge joint(s) ({listing}) but "
                f"{want} are asked for; add hinge joints to the model, or name 2 or "
                "more of its hinges to plan (--joints a,b)"
            )
        return hinges[:want]
    if isinstance(joints, str):
        raise SceneError(
            f"joints must be a sequence of joint names or 'all', got the string "
            f"{joints!r}; in Python write joints=[{joints!r}, ...] (CLI: --joints a,b)"
        )
    names = list(joints)
    known = [joint_name(m, j) for j in range(m.njnt)]
    ids = []
    for n in names:  # names first: a misspelt one says which joints there are
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
        if j < 0:
            raise UnknownName("joint", n, known)
        if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            kind = mujoco.mjtJoint(m.jnt_type[j]).name.removeprefix("mjJNT_").lower()
            hinge_names = ", ".join(repr(joint_name(m, h)) for h in hinges) or "none"
            raise SceneError(
                f"joint {n!r} of {where} is a {kind} joint; only hinge joints "
                f"can be planned (hinges: {hinge_names})"
            )
        ids.append(j)
    if len(set(names)) != len(names):
        raise SceneError(f"--joints names a joint twice: {','.join(names)}")
    if len(names) < 2:
        hinge_names = ", ".join(repr(joint_name(m, h)) for h in hinges) or "none"
        raise SceneError(
            f"plan at least 2 joints, got --joints {','.join(names)}; the hinges of "
            f"{where}: {hinge_names} (or --joints all)"
        )
    return ids


def joint_ranges(
    model: mujoco.MjModel,
    joint_ids: Sequence[int],
    joint_names: tuple[str, ...],
    override: Mapping[str, tuple[float, float]] | npt.ArrayLike | None,
    *,
    path: Path | None,
    where: str,
) -> RealArray:
    """(m, 2) float, [low, high] of each planning joint [rad]: the MJCF ranges, an
    unlimited hinge's one turn [-pi, pi), or the override (a mapping from joint name
    to (low, high), or an (m, 2) array).

    Raises:
      SceneError, UnknownName: A range that is missing, empty, not finite or beyond
        :data:`MAX_HINGE_RAD`; an override for a joint that is not planned.
    """
    m = model
    mdim = len(joint_ids)
    ranges = np.full((mdim, 2), np.nan)
    overridden = (
        set(override) if isinstance(override, Mapping)
        else set(joint_names) if override is not None else set()
    )  # fmt: skip
    for i, j in enumerate(joint_ids):
        if not m.jnt_limited[j] and joint_names[i] not in overridden:
            _check_unlimited(model, j, path=path, where=where)
        # An unlimited hinge is continuous: one turn, [-pi, pi) (see _periodic).
        ranges[i] = m.jnt_range[j] if m.jnt_limited[j] else (-math.pi, math.pi)
    if isinstance(override, Mapping):
        for n, lohi in override.items():
            if n not in joint_names:
                raise UnknownName("planning joint", n, joint_names)
            ranges[joint_names.index(n)] = np.asarray(lohi, dtype=np.float64)
    elif override is not None:
        arr = np.asarray(override, dtype=np.float64)
        if arr.shape != (mdim, 2):
            raise SceneError(
                f"ranges_rad must be ({mdim}, 2) [rad], one (low, high) per planning "
                f"joint {joint_names}, got shape {arr.shape}"
            )
        ranges = arr.copy()
    for i, n in enumerate(joint_names):
        lo, hi = ranges[i]
        if np.isnan(lo) or np.isnan(hi):
            raise SceneError(
                f"planning joint {n!r} of {where} has no range (limited=false): "
                f'add range="low high" to its <joint> in the MJCF, or pass '
                f"ranges_rad={{{n!r}: (low, high)}} in Python"
            )
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise SceneError(
                f"range of joint {n!r} of {where} must be finite with low < high "
                f"[rad], got ({lo:g}, {hi:g}); fix range= on its <joint> in the MJCF"
            )
        if max(abs(lo), abs(hi)) > MAX_HINGE_RAD:
            raise SceneError(
                f"range of joint {n!r} of {where} is ({lo:g}, {hi:g}) rad, beyond "
                f"+-{MAX_HINGE_RAD:g} rad ({MAX_HINGE_RAD / (2 * math.pi):.0f} turns): no "
                "hinge turns that far; fix range= on its <joint> in the MJCF (values are "
                'degrees unless <compiler angle="radian"/>)'
            )
    return ranges


def _check_unlimited(model: mujoco.MjModel, j: int, *, path: Path | None, where: str) -> None:
    """Refuse a hinge that MuJoCo left unlimited only because its range is empty.

    MuJoCo's rule (``limited="auto"``, the default, with ``<compiler
    autolimits="true"/>``, also the default): a joint is limited when its range
    has low < high. A ``range`` of low >= high or with a NaN is then silently
    unlimited: the joint would turn freely. hdplan refuses it. A joint is
    continuous when the model says so: no range at all, or ``limited="false"``.
    """
    m = model
    lo, hi = (float(v) for v in m.jnt_range[j])
    name = joint_name(m, j)
    declared = declared_joint_attrs(path).get(name, {}) if path else {}
    explicit_false = limited_false(path, name, declared)
    valid = math.isfinite(lo) and math.isfinite(hi) and lo < hi
    if (lo, hi) == (0.0, 0.0):
        bad = "range" in declared and not explicit_false  # range="0 0" written
    else:
        # A valid range on an unlimited joint: limited="false" was written.
        bad = not valid and not explicit_false
    if bad:
        text = declared.get("range", f"{lo:g} {hi:g}")
        raise SceneError(
            f'joint {name!r} of {where} has range="{text.strip()}", which is empty '
            "or not a number (MuJoCo then leaves the joint unlimited); give "
            'range="low high" with low < high, or limited="false" and no range for a '
            "continuous joint"
        )


def periodic_joints(
    model: mujoco.MjModel,
    joint_ids: Sequence[int],
    joint_names: tuple[str, ...],
    ranges: RealArray,
    override: Mapping[str, tuple[float, float]] | npt.ArrayLike | None,
    wrap: Sequence[str],
) -> tuple[bool, ...]:
    """Which planning joints are circular: unlimited hinges, and those in wrap."""
    m = model
    if isinstance(wrap, str):
        raise SceneError(f"wrap must be a sequence of joint names, got the string {wrap!r}")
    overridden = set(override) if isinstance(override, Mapping) else set()
    if override is not None and not isinstance(override, Mapping):
        overridden = set(joint_names)
    out = [
        not m.jnt_limited[j] and n not in overridden
        for j, n in zip(joint_ids, joint_names, strict=True)
    ]
    for n in wrap:
        if n not in joint_names:
            raise UnknownName("planning joint", n, joint_names)
        i = joint_names.index(n)
        lo, hi = ranges[i]
        if abs((hi - lo) - 2 * math.pi) > TURN_TOL:
            raise SceneError(
                f"--wrap {n}: joint {n!r} has range [{math.degrees(lo):.2f}, "
                f"{math.degrees(hi):.2f}] deg, not one full turn (360 deg); only a "
                "range of exactly 2 pi is continuous (a wider one cannot pass its "
                "limits, so it stays a line)"
            )
        out[i] = True
    return tuple(bool(x) for x in out)


# qpos entries of each joint type: free, ball, slide, hinge.
QPOS_WIDTH = {
    int(mujoco.mjtJoint.mjJNT_FREE): 7,
    int(mujoco.mjtJoint.mjJNT_BALL): 4,
    int(mujoco.mjtJoint.mjJNT_SLIDE): 1,
    int(mujoco.mjtJoint.mjJNT_HINGE): 1,
}


SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def format_joint_value(kind: int, value: float) -> str:
    """A hinge's value in degrees, a slide's in metres, with the digits it has."""
    if kind == int(mujoco.mjtJoint.mjJNT_SLIDE):
        return f"{value:.4g} m"
    return f"{math.degrees(value):.1f} deg"


def format_joint_range(kind: int, lo: float, hi: float) -> str:
    """``[-90.0, 90.0] deg`` or ``[0, 0.04] m``: a slide's metres with 4 significant
    digits, so a small range keeps its digits."""
    if kind == int(mujoco.mjtJoint.mjJNT_SLIDE):
        return f"[{lo:.4g}, {hi:.4g}] m"
    return f"[{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg"


def _means_all(joints: Sequence[str] | int | str | None) -> bool:
    """Whether a joints argument asks for every hinge: "all", or ["all"] (the CLI's)."""
    if isinstance(joints, str):
        return joints == "all"
    return joints is not None and not isinstance(joints, int) and list(joints) == ["all"]


def wrap_deg(deg: npt.ArrayLike) -> RealArray:
    """Angles [deg] brought into (-180, 180]."""
    d = np.asarray(deg, dtype=np.float64)
    return np.asarray(180.0 - np.mod(180.0 - d, 360.0), dtype=np.float64)


def hinge_ids(model: mujoco.MjModel) -> list[int]:
    """The model's hinge joints, in model order."""
    return [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


def joint_name(model: mujoco.MjModel, j: int) -> str:
    return str(model.joint(j).name) or f"joint{j}"
