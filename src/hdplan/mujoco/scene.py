"""MuJoCo scenes as configuration spaces: planning joints, ranges, and collision checks.

A :class:`Scene` is an MJCF model plus a choice of m planning joints (hinges), their
ranges [rad], and a pose that holds every other joint. It hands out the grid over
those ranges (:meth:`Scene.grid`, a :class:`hdplan.jointgrid.JointGrid`: cells of
the digital map <-> joint values, docs/design.md section 1), and it answers "does
the arm collide here?".

What counts as a collision
--------------------------
A configuration collides when MuJoCo's collision detection (``mj_collision``, after
``mj_kinematics`` has placed the geoms) reports at least one contact, after its own
filtering: contype/conaffinity, ``<exclude>`` pairs, geoms of the same weld body
(both welded to the world, say), and the parent filter (``filterparent``), which
skips a weld body and its weld parent's weld body, unless one of them is the world:
a link mounted on a base that is welded to the world collides with the base unless
an ``<exclude>`` says otherwise (:meth:`Scene.check_free` suggests it). Contacts are
reported when the signed distance of two geoms is below the
contact margin. hdplan sets that margin itself, on a private copy of the model, so
the definition does not depend on ``margin``/``gap`` attributes in the MJCF:

- ``margin=0`` (default): a contact counts when the geoms touch or penetrate,
  distance <= 0 (exact touching has measure zero; MuJoCo's colliders decide it).
- ``margin=m > 0`` [m]: every geom's and every ``<pair>``'s margin is set to m and
  gap to 0, so a configuration also collides when two geoms come closer than m
  (distance < m): a clearance margin.

Meshes collide as their convex hulls, as everywhere in MuJoCo; build a non-convex
obstacle from several convex meshes. The private copy also clears the
``constraint`` disable flag (MuJoCo skips collision detection when constraints are
disabled); a model with contacts disabled is refused.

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

Degrees are for people (:mod:`hdplan.mujoco.units`, the CLI); every array here is radians.
A Scene owns MuJoCo state and is not thread-safe.
"""

from __future__ import annotations

import contextlib
import copy
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from xml.etree import ElementTree

import mujoco
import mujoco.batch
import numpy as np
import numpy.typing as npt

from hdplan.batching import BATCH_SIZE, BATCH_THRESHOLD, MIN_BATCH, usable_cpus
from hdplan.errors import InvalidOption, InvalidProblem, SceneError, UnknownName
from hdplan.files import regular_file_or_none
from hdplan.grid import Cell
from hdplan.jointgrid import (
    MAX_RESOLUTION,
    RANGE_TOL,
    JointGrid,
    check_resolution,
    wrap_periodic,
)
from hdplan.mujoco import units
from hdplan.mujoco.certify import Certifier, exclude_hint
from hdplan.mujoco.world import MujocoWorld, route_mujoco_log

__all__ = ["BATCH_SIZE", "BATCH_THRESHOLD", "DEFAULT_NUM_JOINTS", "Scene", "hinge_ids", "wrap_deg"]

# MuJoCo's warnings go to <cache>/MUJOCO_LOG.TXT, not to the current folder (a clone).
route_mujoco_log()

# Default number of planning joints: the first three hinges (the paper's 3-D arm).
DEFAULT_NUM_JOINTS = 3

# A range this close to 2 pi [rad] is one full turn (``wrap=`` accepts it).
TURN_TOL = 1e-3

# The farthest a planning hinge's range may reach from 0 [rad] (about 1,600 turns):
# beyond it a cell's centre has no meaningful angle.
MAX_HINGE_RAD = 1e4

# Start and goal in one cell (Scene.check_one_cell): their motion is sampled at most
# this far apart on every axis [rad], with at most this many samples.
ONE_CELL_STEP_RAD = math.radians(0.25)
MAX_ONE_CELL_SAMPLES = 1_000_000

RealArray = npt.NDArray[np.float64]


class Scene:
    """An MJCF model seen as an m-dimensional configuration space.

    Use :meth:`from_file` to load one; the constructor takes a compiled model.

    Args:
      model: The compiled model. It is not modified.
      name: A short name (the file stem for :meth:`from_file`), used in messages
        and cache file names.
      path: The MJCF file the model came from, if any.
      joints: The planning joints: hinge joint names in planning order, a number
        n for the model's first n hinge joints, or ``"all"`` for every hinge.
        Default: the first three hinges.
      hold: Keyframe that holds every joint that is not planned (and the mocap
        bodies). Default: the ``start`` keyframe if the model has one, else qpos0.
      ranges_rad: Overrides of the planning joints' ranges [rad]: a mapping from
        joint name to (low, high), or an (m, 2) array. Default: the MJCF ranges.
      margin: Clearance margin [m] >= 0; see the module docstring.
      wrap: Planning joints whose range is exactly one turn (2 pi) to treat as
        continuous (circular axes); unlimited hinges are continuous anyway.

    Attributes:
      name: The scene's name.
      path: Its MJCF file, or None.
      model: The compiled model, as given (collision checks use a private copy).
      joint_names: (m,) the planning joints, in order.
      ranges: (m, 2) float, [low, high] of each planning joint [rad].
      margin: Clearance margin [m].
      hold: Name of the hold keyframe, or None for qpos0.
      hold_qpos: (nq,) float, the full qpos every configuration starts from.
      periodic: (m,) bool, True for each continuous (circular) planning joint.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        name: str = "scene",
        path: str | os.PathLike[str] | None = None,
        joints: Sequence[str] | int | str | None = None,
        hold: str | None = None,
        ranges_rad: Mapping[str, tuple[float, float]] | npt.ArrayLike | None = None,
        margin: float = 0.0,
        wrap: Sequence[str] = (),
    ) -> None:
        self.name = name
        self.path: Path | None = None if path is None else Path(path)
        self.model = model
        self._where = f"scene {name!r}" + ("" if path is None else f" ({self.path})")
        # What MuJoCo warned about while compiling the file (see from_file).
        self.load_warnings: tuple[str, ...] = ()

        joint_ids = self._select_joints(joints)
        self.joint_names: tuple[str, ...] = tuple(_joint_name(model, j) for j in joint_ids)
        self._joint_ids = np.array(joint_ids, dtype=np.intp)
        self._qadr = np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp)
        self.ranges: RealArray = self._ranges(joint_ids, ranges_rad)
        self.ranges.flags.writeable = False
        self.periodic: tuple[bool, ...] = self._periodic(joint_ids, ranges_rad, wrap)

        if not (isinstance(margin, int | float) and math.isfinite(margin) and margin >= 0):
            raise InvalidOption(
                f"margin must be a finite distance >= 0 [m], got {margin!r}; "
                "use 0 to count only touching or penetrating geoms"
            )
        self.margin = float(margin)

        self.hold, self._hold_key = self._select_hold(hold)
        hold_qpos = (
            np.array(model.key_qpos[self._hold_key], dtype=np.float64)
            if self._hold_key >= 0
            else np.array(model.qpos0, dtype=np.float64)
        )
        self.hold_qpos: RealArray = hold_qpos
        self.hold_qpos.flags.writeable = False

        self._check_model = self._collision_model()
        self._data = mujoco.MjData(self._check_model)
        # Every check starts from the hold pose; only the planning joints change.
        if self._hold_key >= 0:
            mujoco.mj_resetDataKeyframe(self._check_model, self._data, self._hold_key)
        else:
            mujoco.mj_resetData(self._check_model, self._data)
        self._batch: mujoco.batch.Batch | None = None
        self._batch_qpos: RealArray | None = None
        self._batch_ncon: npt.NDArray[np.int32] | None = None
        self._batch_ids = np.arange(BATCH_SIZE, dtype=np.int32)
        self._certifier: Certifier | None = None
        self._grids: dict[int, JointGrid] = {}

    # -- construction ----------------------------------------------------------------

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        *,
        joints: Sequence[str] | int | str | None = None,
        hold: str | None = None,
        ranges_rad: Mapping[str, tuple[float, float]] | npt.ArrayLike | None = None,
        margin: float = 0.0,
        wrap: Sequence[str] = (),
    ) -> Scene:
        """Load an MJCF scene. Includes and mesh files resolve relative to the file.

        Args:
          path: The MJCF (.xml) file, e.g. ``models/hd_arm/scene.xml``.
          joints, hold, ranges_rad, margin, wrap: As for :class:`Scene`.

        Raises:
          SceneError: The file does not exist or MuJoCo cannot compile it.
        """
        # Absolute, so that the model (which records its asset paths) and hence the
        # cache key are the same from any working directory.
        p = Path(path).expanduser().resolve()
        kind = regular_file_or_none(p)
        if kind is not None and kind != "a folder":
            raise SceneError(
                f"scene file {str(p)!r} is {kind}, not a regular file: give an MJCF (.xml) file"
            )
        if not p.is_file():
            hint = (
                f"it is a directory; pass an MJCF file inside it, e.g. {p / 'scene.xml'}"
                if p.is_dir()
                else "check the path (relative paths start at the current directory "
                f"{Path.cwd()}), e.g. models/hd_arm/scene.xml"
            )
            raise SceneError(f"scene file {str(p)!r} does not exist: {hint}")
        check_mjcf_suffix(p)
        try:
            with _mujoco_warnings() as caught:
                model = mujoco.MjModel.from_xml_path(str(p))
        except ValueError as exc:
            raise SceneError(
                f"MuJoCo cannot load the MJCF file {str(p)!r}: {mujoco_message(exc)}; fix "
                "the XML there, or check that every included file and mesh exists relative "
                "to the scene file"
            ) from exc
        with _mujoco_warnings():  # the NaN warning again, for the spec
            _check_keyframe_sizes(p, model)
        scene = cls(
            model,
            name=p.stem,
            path=p,
            joints=joints,
            hold=hold,
            ranges_rad=ranges_rad,
            margin=margin,
            wrap=wrap,
        )
        scene.load_warnings = tuple(f"MuJoCo: {w.strip()}" for w in dict.fromkeys(caught))
        return scene

    def _select_joints(self, joints: Sequence[str] | int | str | None) -> list[int]:
        m = self.model
        hinges = hinge_ids(m)
        if _means_all(joints):
            if len(hinges) < 2:
                raise SceneError(f"{self._where} has {len(hinges)} hinge joint(s); plan at least 2")
            return hinges
        if joints is None or isinstance(joints, int):
            want = min(DEFAULT_NUM_JOINTS, len(hinges)) if joints is None else int(joints)
            listing = ", ".join(repr(_joint_name(m, j)) for j in hinges) or "none"
            if joints is None and want < 2:
                raise SceneError(
                    f"{self._where} has {len(hinges)} hinge joint(s) ({listing}); planning "
                    "needs at least 2: add hinge joints to the model"
                )
            if want < 2:
                raise SceneError(f"plan at least 2 joints, got {want}")
            if len(hinges) < want:
                raise SceneError(
                    f"{self._where} has {len(hinges)} hinge joint(s) ({listing}) but "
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
        known = [_joint_name(m, j) for j in range(m.njnt)]
        ids = []
        for n in names:  # names first: a misspelt one says which joints there are
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)
            if j < 0:
                raise UnknownName("joint", n, known)
            if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                kind = mujoco.mjtJoint(m.jnt_type[j]).name.removeprefix("mjJNT_").lower()
                hinge_names = ", ".join(repr(_joint_name(m, h)) for h in hinges) or "none"
                raise SceneError(
                    f"joint {n!r} of {self._where} is a {kind} joint; only hinge joints "
                    f"can be planned (hinges: {hinge_names})"
                )
            ids.append(j)
        if len(set(names)) != len(names):
            raise SceneError(f"--joints names a joint twice: {','.join(names)}")
        if len(names) < 2:
            hinge_names = ", ".join(repr(_joint_name(m, h)) for h in hinges) or "none"
            raise SceneError(
                f"plan at least 2 joints, got --joints {','.join(names)}; the hinges of "
                f"{self._where}: {hinge_names} (or --joints all)"
            )
        return ids

    def _ranges(
        self,
        joint_ids: list[int],
        override: Mapping[str, tuple[float, float]] | npt.ArrayLike | None,
    ) -> RealArray:
        m = self.model
        mdim = len(joint_ids)
        ranges = np.full((mdim, 2), np.nan)
        overridden = (
            set(override) if isinstance(override, Mapping)
            else set(self.joint_names) if override is not None else set()
        )  # fmt: skip
        for i, j in enumerate(joint_ids):
            if not m.jnt_limited[j] and self.joint_names[i] not in overridden:
                self._check_unlimited(j)
            # An unlimited hinge is continuous: one turn, [-pi, pi) (see _periodic).
            ranges[i] = m.jnt_range[j] if m.jnt_limited[j] else (-math.pi, math.pi)
        if isinstance(override, Mapping):
            for n, lohi in override.items():
                if n not in self.joint_names:
                    raise UnknownName("planning joint", n, self.joint_names)
                ranges[self.joint_names.index(n)] = np.asarray(lohi, dtype=np.float64)
        elif override is not None:
            arr = np.asarray(override, dtype=np.float64)
            if arr.shape != (mdim, 2):
                raise SceneError(
                    f"ranges_rad must be ({mdim}, 2) [rad], one (low, high) per planning "
                    f"joint {self.joint_names}, got shape {arr.shape}"
                )
            ranges = arr.copy()
        for i, n in enumerate(self.joint_names):
            lo, hi = ranges[i]
            if np.isnan(lo) or np.isnan(hi):
                raise SceneError(
                    f"planning joint {n!r} of {self._where} has no range (limited=false): "
                    f'add range="low high" to its <joint> in the MJCF, or pass '
                    f"ranges_rad={{{n!r}: (low, high)}} in Python"
                )
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise SceneError(
                    f"range of joint {n!r} of {self._where} must be finite with low < high "
                    f"[rad], got ({lo:g}, {hi:g}); fix range= on its <joint> in the MJCF"
                )
            if max(abs(lo), abs(hi)) > MAX_HINGE_RAD:
                raise SceneError(
                    f"range of joint {n!r} of {self._where} is ({lo:g}, {hi:g}) rad, beyond "
                    f"+-{MAX_HINGE_RAD:g} rad ({MAX_HINGE_RAD / (2 * math.pi):.0f} turns): no "
                    "hinge turns that far; fix range= on its <joint> in the MJCF (values are "
                    'degrees unless <compiler angle="radian"/>)'
                )
        return ranges

    def _check_unlimited(self, j: int) -> None:
        """Refuse a hinge that MuJoCo left unlimited only because its range is empty.

        MuJoCo's rule (``limited="auto"``, the default, with ``<compiler
        autolimits="true"/>``, also the default): a joint is limited when its range
        has low < high. A ``range`` of low >= high or with a NaN is then silently
        unlimited: the joint would turn freely. hdplan refuses it. A joint is
        continuous when the model says so: no range at all, or ``limited="false"``.
        """
        m = self.model
        lo, hi = (float(v) for v in m.jnt_range[j])
        name = _joint_name(m, j)
        declared = _declared_joint_attrs(self.path).get(name, {}) if self.path else {}
        explicit_false = _limited_false(self.path, name, declared)
        valid = math.isfinite(lo) and math.isfinite(hi) and lo < hi
        if (lo, hi) == (0.0, 0.0):
            bad = "range" in declared and not explicit_false  # range="0 0" written
        else:
            # A valid range on an unlimited joint: limited="false" was written.
            bad = not valid and not explicit_false
        if bad:
            text = declared.get("range", f"{lo:g} {hi:g}")
            raise SceneError(
                f'joint {name!r} of {self._where} has range="{text.strip()}", which is empty '
                "or not a number (MuJoCo then leaves the joint unlimited); give "
                'range="low high" with low < high, or limited="false" and no range for a '
                "continuous joint"
            )

    def _periodic(
        self,
        joint_ids: list[int],
        override: Mapping[str, tuple[float, float]] | npt.ArrayLike | None,
        wrap: Sequence[str],
    ) -> tuple[bool, ...]:
        """Which planning joints are circular: unlimited hinges, and those in wrap."""
        m = self.model
        if isinstance(wrap, str):
            raise SceneError(f"wrap must be a sequence of joint names, got the string {wrap!r}")
        overridden = set(override) if isinstance(override, Mapping) else set()
        if override is not None and not isinstance(override, Mapping):
            overridden = set(self.joint_names)
        out = [
            not m.jnt_limited[j] and n not in overridden
            for j, n in zip(joint_ids, self.joint_names, strict=True)
        ]
        for n in wrap:
            if n not in self.joint_names:
                raise UnknownName("planning joint", n, self.joint_names)
            i = self.joint_names.index(n)
            lo, hi = self.ranges[i]
            if abs((hi - lo) - 2 * math.pi) > TURN_TOL:
                raise SceneError(
                    f"--wrap {n}: joint {n!r} has range [{math.degrees(lo):.2f}, "
                    f"{math.degrees(hi):.2f}] deg, not one full turn (360 deg); only a "
                    "range of exactly 2 pi is continuous (a wider one cannot pass its "
                    "limits, so it stays a line)"
                )
            out[i] = True
        return tuple(bool(x) for x in out)

    def _select_hold(self, hold: str | None) -> tuple[str | None, int]:
        if hold is None:
            key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "start")
            return ("start", key) if key >= 0 else (None, -1)
        return hold, self._key_id(hold)

    def _key_id(self, name: str) -> int:
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, name)
        if key < 0:
            raise UnknownName("keyframe", name, self.keyframe_names)
        return int(key)

    def _collision_model(self) -> mujoco.MjModel:
        """A private copy of the model whose contacts mean exactly "collides"."""
        m = self.model
        if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
            raise SceneError(
                f'{self._where} disables contacts (<option><flag contact="disable"/>), '
                "so nothing can collide; remove that flag"
            )
        c = copy.copy(m)  # MjModel copies are deep: the caller's model is untouched
        c.geom_margin[:] = self.margin
        c.geom_gap[:] = 0.0
        c.pair_margin[:] = self.margin
        c.pair_gap[:] = 0.0
        # mj_collision does nothing while constraints are disabled.
        c.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        return c

    # -- names and keyframes ---------------------------------------------------------

    @property
    def ndim(self) -> int:
        """Number of planning joints m."""
        return len(self.joint_names)

    @property
    def keyframe_names(self) -> tuple[str, ...]:
        """Names of the model's keyframes, in model order."""
        return tuple(self.model.key(k).name for k in range(self.model.nkey))

    def keyframe(self, name: str) -> RealArray:
        """The planning joints' values in a keyframe.

        Args:
          name: Keyframe name.

        Returns:
          (m,) float [rad].

        Raises:
          UnknownName: No keyframe has that name (the message lists those that do).
        """
        return np.array(self.model.key_qpos[self._key_id(name)][self._qadr], dtype=np.float64)

    def held_joints(self) -> tuple[str, ...]:
        """Names of the joints that are not planned (held at the hold pose), model order."""
        planned = set(self.joint_names)
        return tuple(
            n for n in (_joint_name(self.model, j) for j in range(self.model.njnt))
            if n not in planned
        )  # fmt: skip

    def held_differences(self, keyframe: str) -> tuple[str, ...]:
        """Unplanned joints whose value in a keyframe differs from the hold pose.

        Planning moves only the planning joints; these keep their hold values, so a
        goal keyframe's values for them are not reached.
        """
        key = self.model.key_qpos[self._key_id(keyframe)]
        out = []
        planned = set(self.joint_names)
        for j in range(self.model.njnt):
            name = _joint_name(self.model, j)
            if name in planned:
                continue
            adr = int(self.model.jnt_qposadr[j])
            width = _QPOS_WIDTH[int(self.model.jnt_type[j])]
            if not np.allclose(key[adr : adr + width], self.hold_qpos[adr : adr + width],
                               atol=1e-9, rtol=0):  # fmt: skip
                out.append(name)
        return tuple(out)

    def held_out_of_range(self) -> tuple[str, ...]:
        """One line for each limited hinge or slide joint that is not planned and whose
        hold value lies outside its range (MuJoCo does not clamp a held joint: the
        arm is checked and drawn there), naming the joint, its value and its range."""
        m = self.model
        planned = set(self.joint_names)
        out = []
        for j in range(m.njnt):
            name = _joint_name(m, j)
            kind = int(m.jnt_type[j])
            if name in planned or not m.jnt_limited[j] or kind not in _SCALAR_JOINTS:
                continue
            v = float(self.hold_qpos[int(m.jnt_qposadr[j])])
            lo, hi = (float(x) for x in m.jnt_range[j])
            if lo - RANGE_TOL <= v <= hi + RANGE_TOL:
                continue
            out.append(
                f"joint {name!r} is held at {format_joint_value(kind, v)}, outside its range "
                f"{format_joint_range(kind, lo, hi)}"
            )
        return tuple(out)

    def keyframe_collides(self, keyframe: str) -> bool:
        """Whether a keyframe's own full pose (every joint at its values) collides."""
        d = mujoco.MjData(self._check_model)
        mujoco.mj_resetDataKeyframe(self._check_model, d, self._key_id(keyframe))
        mujoco.mj_kinematics(self._check_model, d)  # poses, then contacts only
        mujoco.mj_collision(self._check_model, d)
        return bool(d.ncon > 0)

    def qpos(self, q_rad: npt.ArrayLike) -> RealArray:
        """The full qpos: the hold pose with the planning joints set.

        Args:
          q_rad: (m,) float, planning joint values [rad].

        Returns:
          (nq,) float.
        """
        q = self._as_config(q_rad)
        out = self.hold_qpos.copy()
        out[self._qadr] = q
        return out

    # -- the digital map ---------------------------------------------------------------

    def grid(self, resolution: int) -> JointGrid:
        """The grid over the planning joints' ranges at a resolution (made once per l).

        Args:
          resolution: l; each axis has 2**l cells.

        Raises:
          InvalidOption: resolution is not an int in [1, MAX_RESOLUTION].
        """
        r = check_resolution(resolution)
        grid = self._grids.get(r)
        if grid is None:
            grid = JointGrid(tuple(map(tuple, self.ranges)), r, self.periodic)
            self._grids[r] = grid
        return grid

    # The four methods below are ``self.grid(resolution)``'s, kept for their callers.

    def cell_size(self, resolution: int) -> RealArray:
        """(m,) float, Δ of each axis at a resolution [rad] (``grid(l).cell_size``)."""
        return self.grid(resolution).cell_size

    def cell(self, q_rad: npt.ArrayLike, resolution: int, *, what: str = "configuration") -> Cell:
        """The cell that contains a configuration (``grid(l).cell``, range checked here).

        A value on the upper range limit belongs to the last cell.

        Args:
          q_rad: (m,) float, planning joint values [rad].
          resolution: l; each axis has 2**l cells.
          what: What the configuration is, for the error message.

        Raises:
          InvalidProblem: A value is outside its joint's range.
        """
        q = self._as_config(q_rad)
        self.check_range(self.wrap_config(q), what=what)
        return self.grid(resolution).cell(q)

    def config(self, cell: Sequence[int], resolution: int) -> RealArray:
        """The configuration at a cell's centre, (m,) float [rad] (``grid(l).centre``)."""
        return self.grid(resolution).centre(cell)

    def configs(self, cells: npt.ArrayLike, resolution: int) -> RealArray:
        """The configurations at cells' centres, (n, m) float [rad] (``grid(l).centres``)."""
        return self.grid(resolution).centres(cells)

    def wrap_config(self, q_rad: npt.ArrayLike) -> RealArray:
        """A configuration with each continuous joint's value brought into its range.

        Args:
          q_rad: (m,) float [rad].

        Returns:
          (m,) float [rad]: on circular axes lo + ((q - lo) mod 2 pi); others as given.
        """
        return wrap_periodic(self._as_config(q_rad), self.ranges[:, 0], self.periodic)

    def display_deg(self, q_rad: npt.ArrayLike) -> RealArray:
        """Joint values in degrees for people: continuous joints in (-180, 180].

        Args:
          q_rad: (..., m) float [rad].
        """
        deg = np.degrees(np.asarray(q_rad, dtype=np.float64))
        per = np.asarray(self.periodic, dtype=bool)
        if per.any():
            deg = deg.copy()
            deg[..., per] = wrap_deg(deg[..., per])
        return np.asarray(deg, dtype=np.float64)

    def check_range(self, q_rad: npt.ArrayLike, *, what: str = "configuration") -> None:
        """Raise unless every value is within its joint's range.

        Raises:
          InvalidProblem: Naming the joint, the value and the range, in degrees.
        """
        q = self._as_config(q_rad)
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        outside = (q < lo - RANGE_TOL) | (q > hi + RANGE_TOL)
        bad = np.flatnonzero(outside & ~np.asarray(self.periodic, dtype=bool))
        if bad.size:
            parts = [
                f"{self.joint_names[i]} = {math.degrees(q[i]):.2f} deg not in "
                f"[{math.degrees(lo[i]):.2f}, {math.degrees(hi[i]):.2f}] deg"
                for i in bad
            ]
            raise InvalidProblem(
                f"{what} is outside the joint range of {self._where}: "
                + "; ".join(parts)
                + ". Choose values inside the ranges, or widen them (range= in the MJCF)"
            )

    def parse_config(self, spec: str | Sequence[float], *, what: str = "start") -> RealArray:
        """A configuration from a keyframe name or joint values in DEGREES, in range [rad].

        The user's edge does this: see :func:`hdplan.mujoco.units.parse_config`.
        """
        return units.parse_config(self, spec, what=what)

    def parse_cell(
        self, spec: str | Sequence[float], resolution: int, *, what: str = "start"
    ) -> Cell:
        """The cell of a configuration given as for :meth:`parse_config`, checked Free.

        The configuration itself and its cell's centre (what the planners use) must
        both be collision free.

        Raises:
          UnknownName, InvalidProblem: As :meth:`parse_config` and :meth:`check_free`.
        """
        return self.free_cell(self.parse_config(spec, what=what), resolution, what=what)

    def free_cell(
        self, q_rad: npt.ArrayLike, grid: JointGrid | int, *, what: str = "start"
    ) -> Cell:
        """The cell of a configuration [rad], both it and the cell's centre checked Free.

        Args:
          q_rad: (m,) float [rad].
          grid: The grid (``self.grid(l)``), or its resolution l.
          what: What the configuration is, for error messages.

        Raises:
          InvalidProblem: Either collides (the message names the geoms).
        """
        if not isinstance(grid, JointGrid):
            grid = self.grid(grid)
        q = self._as_config(q_rad)
        self.check_free(q, what=what)
        cell = self.cell(q, grid.resolution, what=what)
        centre = grid.centre(cell)
        self.check_free(
            centre,
            what=f"the centre of the {what}'s cell {cell} at resolution {grid.resolution}",
            hint="choose another resolution or a configuration further from obstacles",
        )
        return cell

    def check_one_cell(
        self, q_start_rad: npt.ArrayLike, q_goal_rad: npt.ArrayLike, grid: JointGrid | int
    ) -> str | None:
        """When start and goal lie in one cell, check the motion no planner checks.

        A planner given one cell as start and goal succeeds at once (P = 0) without a
        single check. So the arm's own motion is checked here, with plain MuJoCo at
        dense samples (at most :data:`ONE_CELL_STEP_RAD` and a quarter cell apart on
        every axis): start -> goal, and start -> the cell's centre -> goal.

        Returns:
          None when the two lie in different cells; else a note for the user that
          the motion was checked (and is collision free).

        Raises:
          InvalidProblem: The motion collides, or it is too long to sample densely
            (more than :data:`MAX_ONE_CELL_SAMPLES` samples); the message names a
            finer resolution that puts the two in different cells.
        """
        from hdplan.planners.peers import dense_samples  # peers' imports are heavier than ours

        if not isinstance(grid, JointGrid):
            grid = self.grid(grid)
        qs, qg = self._as_config(q_start_rad), self._as_config(q_goal_rad)
        cell = grid.cell(qs)
        if cell != grid.cell(qg):
            return None
        res = grid.resolution
        finer = next(
            (k for k in range(res + 1, MAX_RESOLUTION + 1)
             if self.grid(k).cell(qs) != self.grid(k).cell(qg)),
            None,
        )  # fmt: skip
        fix = (
            f"choose a finer --resolution (-l {finer} puts them in different cells)"
            if finer is not None
            else "start and goal are the same configuration: choose another goal"
        )
        where = f"start and goal lie in one cell {cell} at resolution {res}"
        step = np.minimum(0.25 * grid.cell_size, ONE_CELL_STEP_RAD)
        span = np.abs(np.stack([qg - qs, grid.centre(cell) - qs, qg - grid.centre(cell)]))
        if float(np.max(span / step)) * 2 > MAX_ONE_CELL_SAMPLES:
            raise InvalidProblem(f"{where}, too far apart to check their motion densely; {fix}")
        paths = {
            "the arm's straight motion between them": [qs, qg],
            "the motion from the start through the cell's centre to the goal": [
                qs, grid.centre(cell), qg,
            ],
        }  # fmt: skip
        n = 0
        for what, path in paths.items():
            samples = dense_samples(path, step, self.periodic)
            n += len(samples)
            hits = self.in_collision_many(samples)
            if hits.any():
                pair = self.colliding_geoms(samples[int(np.argmax(hits))])
                geoms = f" ({pair[0][0]} and {pair[0][1]} touch)" if pair else ""
                raise InvalidProblem(f"{where}, and {what} collides{geoms}; {fix}")
        return (
            f"{where}: the planners have nothing to plan (P = 0); the arm's motion "
            f"between them was checked at {n} samples with MuJoCo and is "
            "collision free"
        )

    # -- collision ---------------------------------------------------------------------

    def in_collision(self, q_rad: npt.ArrayLike) -> bool:
        """Whether the arm collides at one configuration.

        Args:
          q_rad: (m,) float [rad].
        """
        q = self._as_config(q_rad)
        return self._collides(q)

    def in_collision_many(self, q_rad: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether the arm collides, at many configurations.

        More than :data:`BATCH_THRESHOLD` configurations are classified with
        ``mujoco.batch.Batch`` on all cores; fewer in a plain loop.

        Args:
          q_rad: (n, m) float [rad].

        Returns:
          (n,) bool, True where it collides.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != self.ndim:
            raise ValueError(f"q_rad must be (n, {self.ndim}) float, got shape {q.shape}")
        return self.in_collision_unchecked(q)

    def in_collision_unchecked(self, q: RealArray) -> npt.NDArray[np.bool_]:
        """:meth:`in_collision_many` for configurations the caller has checked: (n, m)
        float64 [rad] (the lean path of :meth:`hdplan.MujocoWorld.is_obs_unchecked`)."""
        n = len(q)
        out = np.empty(n, dtype=bool)
        if n <= BATCH_THRESHOLD:
            collides = self._collides
            for i in range(n):
                out[i] = collides(q[i])
            return out
        batch, qpos, ncon = self._batch_arrays(n)
        size = len(qpos)
        for lo in range(0, n, size):
            hi = min(n, lo + size)
            k = hi - lo
            qpos[:k] = self.hold_qpos
            qpos[:k, self._qadr] = q[lo:hi]
            # Stage POS is the batch's cheapest stage that runs mj_collision (it also
            # computes what the position stage needs for dynamics, which is cheap next
            # to collision for a few bodies); ncon is counted after MuJoCo's filtering.
            batch.forward(
                ids=None if k == size else self._batch_ids[:k],
                stage=mujoco.mjtStage.mjSTAGE_POS,
            )
            out[lo:hi] = ncon[:k] > 0
        return out

    def colliding_geoms(self, q_rad: npt.ArrayLike) -> list[tuple[str, str]]:
        """The pairs of geoms in contact at a configuration.

        Args:
          q_rad: (m,) float [rad].

        Returns:
          (geom1, geom2) names, one pair per contact (unnamed geoms as
          ``"<body>/geom<id>"``); empty when the configuration is free.
        """
        q = self._as_config(q_rad)
        self._collides(q)
        d = self._data
        pairs = []
        for g1, g2 in d.contact.geom[: d.ncon]:
            pair = (self.geom_name(int(g1)), self.geom_name(int(g2)))
            if pair not in pairs:
                pairs.append(pair)
        return pairs

    def contacts(self, q_rad: npt.ArrayLike) -> list[tuple[str, str, float]]:
        """Every contact at a configuration: (geom1, geom2, distance [m]), distance < 0
        when they penetrate (< margin counts as a collision).

        Args:
          q_rad: (m,) float [rad].
        """
        q = self._as_config(q_rad)
        self._collides(q)
        d = self._data
        return [
            (self.geom_name(int(g1)), self.geom_name(int(g2)), float(dist))
            for (g1, g2), dist in zip(d.contact.geom[: d.ncon], d.contact.dist[: d.ncon],
                                      strict=True)
        ]  # fmt: skip

    def check_free(
        self, q_rad: npt.ArrayLike, *, what: str = "start", hint: str | None = None
    ) -> None:
        """Raise unless a configuration is within range and collision free.

        Raises:
          InvalidProblem: Naming the colliding geoms (or the joint range in degrees).
        """
        q = self._as_config(q_rad)
        self.check_range(q, what=what)
        pairs = self.colliding_geoms(q)
        if pairs:
            listing = ", ".join(f"{a} with {b}" for a, b in pairs)
            deg = ", ".join(f"{v:.2f}" for v in np.rad2deg(q))
            always = self._always_colliding(q)
            fix = (
                " ".join(
                    f"{self.body_name(a)} and {self.body_name(b)} collide at every "
                    f"configuration tried (bodies that touch where they are joined, "
                    f"MuJoCo's parent filter does not apply: {_filter_note(self, a, b)}); "
                    f"add {exclude_hint(self.body_name(a), self.body_name(b))} to the MJCF."
                    for a, b in always
                )
                + " "
                if always
                else ""
            )
            raise InvalidProblem(
                f"{what} ({deg} deg) is in collision in {self._where}: {listing}. "
                + fix
                + (hint or "Choose a collision-free configuration or move the obstacle")
                + (f" (margin {self.margin} m)" if self.margin else "")
            )

    def _always_colliding(self, q: RealArray) -> list[tuple[int, int]]:
        """The geom pairs in contact at q that are in contact at every configuration
        tried (:meth:`touching_everywhere`), one per body pair."""
        self._collides(q)
        d = self._data
        seen: set[tuple[int, int]] = set()
        out: list[tuple[int, int]] = []
        for g1, g2 in d.contact.geom[: d.ncon].tolist():
            bodies = (int(self.model.geom_bodyid[g1]), int(self.model.geom_bodyid[g2]))
            if bodies in seen:
                continue
            seen.add(bodies)
            if self.touching_everywhere(int(g1), int(g2)):
                # the body nearer the root first (the one the other is mounted on)
                a, b = sorted((int(g1), int(g2)), key=lambda g: int(self.model.geom_bodyid[g]))
                out.append((a, b))
        self._collides(q)
        return out

    def touching_everywhere(self, geom1: int, geom2: int, *, samples: int = 32) -> bool:
        """Whether two geoms are within the margin (touching) at every configuration
        tried: the hold pose and ``samples`` seeded ones over the planning joints'
        ranges. Such a pair (a link and the body it is mounted on) is never collision
        free and can never be certified apart: it wants an ``<exclude>``."""
        m = self._check_model
        d = mujoco.MjData(m)
        d.qpos[:] = self.hold_qpos
        rng = np.random.default_rng(0)
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        rows = [self.hold_qpos[self._qadr], *rng.uniform(lo, hi, size=(samples, len(lo)))]
        reach = self.margin + 1e-6
        for q in rows:
            d.qpos[self._qadr] = q
            mujoco.mj_kinematics(m, d)
            if mujoco.mj_geomDistance(m, d, geom1, geom2, reach + 1.0, None) > reach:
                return False
        return True

    def _collides(self, q: RealArray) -> bool:
        m, d = self._check_model, self._data
        d.qpos[self._qadr] = q
        # A collision check needs only the geoms' poses (mj_kinematics) and the
        # contacts between them (mj_collision): no dynamics, no constraints.
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        return bool(d.ncon > 0)

    def __getstate__(self) -> dict[str, object]:
        # MuJoCo's batch cannot be pickled: a copy (a Dask worker's, a deepcopy) builds
        # its own on first use.
        state = self.__dict__.copy()
        state["_batch"] = state["_batch_qpos"] = state["_batch_ncon"] = None
        return state

    def _batch_arrays(
        self, n: int = BATCH_SIZE
    ) -> tuple[mujoco.batch.Batch, RealArray, npt.NDArray[np.int32]]:
        """The batch (built on first use, for at least min(n, BATCH_SIZE) configurations:
        a small call, under a time limit, does not pay for allocating a full batch)."""
        size = min(BATCH_SIZE, max(MIN_BATCH, 1 << max(0, n - 1).bit_length()))
        if self._batch is None or (self._batch_qpos is not None and len(self._batch_qpos) < size):
            batch = mujoco.batch.Batch(self._check_model, size, nthread=usable_cpus())
            self._batch_qpos = batch.bind("qpos")
            self._batch_ncon = batch.bind("ncon")
            # The hold pose: qpos, and mocap bodies, from the keyframe (or defaults).
            batch.reset(keyframe=self._hold_key, stage=mujoco.mjtStage.mjSTAGE_NONE)
            self._batch = batch
        assert self._batch_qpos is not None and self._batch_ncon is not None
        return self._batch, self._batch_qpos, self._batch_ncon

    def geom_name(self, g: int) -> str:
        """A geom's name; an unnamed one as ``<body>/geom<id>``."""
        name = self.model.geom(g).name
        if name:
            return str(name)
        return f"{self.body_name(g)}/geom{g}"

    def body_name(self, g: int) -> str:
        """The name of geom g's body (``world``, or ``body<id>`` when unnamed)."""
        b = int(self.model.geom_bodyid[g])
        return str(self.model.body(b).name) or ("world" if b == 0 else f"body{b}")

    def _as_config(self, q_rad: npt.ArrayLike) -> RealArray:
        try:
            q = np.asarray(q_rad, dtype=np.float64)
        except (TypeError, ValueError):
            q = None
        if q is None or q.shape != (self.ndim,):
            got = "a non-number" if q is None else f"shape {q.shape}"
            raise InvalidProblem(
                f"a configuration is ({self.ndim},) float [rad], one value per planning "
                f"joint {self.joint_names}, got {got}"
            )
        if not np.all(np.isfinite(q)):
            raise InvalidProblem(
                f"a configuration must be finite [rad], got {q.tolist()} (NaN or infinite "
                f"values for joints {self.joint_names})"
            )
        return q

    # -- worlds ------------------------------------------------------------------------

    def collision_model_bytes(self) -> bytes:
        """The collision model (margins applied) as MJB bytes: its exact content.

        The asset file paths MuJoCo records (absolute, for mesh scenes) are left out,
        so the bytes, and the cache keys and result hashes made from them, are the
        same wherever the checkout is; the assets' content is in the model itself.
        """
        return model_bytes_without_paths(self._check_model)

    # -- certified cells (hdplan.mujoco.certify) -----------------------------------------------

    @property
    def joint_ids(self) -> npt.NDArray[np.intp]:
        """(m,) the planning joints' ids in the model."""
        return self._joint_ids

    @property
    def qpos_adr(self) -> npt.NDArray[np.intp]:
        """(m,) the planning joints' addresses in qpos."""
        return self._qadr

    @property
    def hold_key(self) -> int:
        """The hold keyframe's id, or -1 for qpos0."""
        return self._hold_key

    @property
    def collision_model(self) -> mujoco.MjModel:
        """The private model whose contacts mean "collides" (margins applied); read only."""
        return self._check_model

    def certifier(self) -> Certifier:
        """This scene's :class:`hdplan.mujoco.certify.Certifier` (made once, on first use)."""
        if self._certifier is None:
            self._certifier = Certifier(
                self, batch_size=BATCH_SIZE, batch_threshold=BATCH_THRESHOLD
            )
        return self._certifier

    def world(
        self,
        resolution: int,
        *,
        lazy: bool = True,
        cache_dir: str | os.PathLike[str] | None = None,
        progress: bool | None = None,
        cells: str = "centre",
        certify_depth: int | None = None,
    ) -> MujocoWorld:
        """The digital map of this scene at a resolution, as a :class:`hdplan.World`.

        Args:
          resolution: l; each axis has 2**l cells.
          lazy: Classify cells when asked (True), or the whole grid now (False).
          cache_dir: Where eager grids are cached; default ``$HDPLAN_CACHE`` or
            ``~/.cache/hdplan``.
          progress: Show a progress bar while classifying the grid; default: only
            when stderr is a terminal.
          cells: ``"centre"`` (default): a cell is Free when the arm is collision free
            at its centre. ``"certified"``: Free only when the arm is collision free
            at every configuration in the closed cell, so that the straight motion
            between the centres of two neighbouring Free cells is collision free
            (a sound bound, checked at the centre; see :mod:`hdplan.mujoco.certify`).
          certify_depth: Certified cells: a cell that fails the certificate is split
            into its 2^m children, recursively, this many levels down; Free iff every
            leaf certifies (default :func:`hdplan.mujoco.cellmode.default_certify_depth`).

        Raises:
          InvalidOption: cells is neither mode, or the depth is not an int >= 0.
        """
        grid = self.grid(resolution)
        return MujocoWorld(
            self, grid, lazy=lazy, cache_dir=cache_dir, progress=progress, cells=cells,
            certify_depth=certify_depth,
        )  # fmt: skip

    def __repr__(self) -> str:
        deg = ", ".join(
            f"{n} continuous"
            if circular
            else f"{n} [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg"
            for n, (lo, hi), circular in zip(
                self.joint_names, self.ranges, self.periodic, strict=True
            )
        )
        return f"Scene({self.name!r}, joints: {deg})"


# qpos entries of each joint type: free, ball, slide, hinge.
_QPOS_WIDTH = {
    int(mujoco.mjtJoint.mjJNT_FREE): 7,
    int(mujoco.mjtJoint.mjJNT_BALL): 4,
    int(mujoco.mjtJoint.mjJNT_SLIDE): 1,
    int(mujoco.mjtJoint.mjJNT_HINGE): 1,
}


_SCALAR_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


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


def _filter_note(scene: Scene, g1: int, g2: int) -> str:
    """Why MuJoCo's parent-child filter lets two geoms' bodies collide."""
    m = scene.model
    b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
    w1, w2 = int(m.body_weldid[b1]), int(m.body_weldid[b2])
    if 0 in (w1, w2):
        welded = scene.model.body(b1 if w1 == 0 else b2).name or "world"
        return (
            f"{welded!r} is welded to the world, and the filter exempts the world, so its "
            "children collide with it"
        )
    return "the filter compares weld parents, and these bodies are not weld parent and child"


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


def _check_keyframe_sizes(path: Path, model: mujoco.MjModel) -> None:
    """Refuse keyframes that give fewer qpos values than the model has (MuJoCo pads
    them with zeros without a word, which would silently move the other joints)."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception:  # the model compiled; a spec that does not parse is not our check
        return
    for key in spec.keys:
        given = len(key.qpos)
        if 0 < given < model.nq:
            raise SceneError(
                f"keyframe {key.name!r} of {path.name} gives {given} qpos values, the model "
                f"has nq = {model.nq}: write all {model.nq} (MuJoCo would fill the rest "
                "with zeros)"
            )


def _limited_false(path: Path | None, name: str, declared: Mapping[str, str]) -> bool:
    """Whether joint ``name`` says limited="false", on itself or through its defaults
    (MjSpec resolves the default classes)."""
    if path is not None:
        try:
            with _mujoco_warnings():
                joint = mujoco.MjSpec.from_file(str(path)).joint(name)
        except Exception:  # the model compiled; a spec that does not parse is not our check
            joint = None
        if joint is not None:
            return bool(joint.limited == mujoco.mjtLimited.mjLIMITED_FALSE)
    return declared.get("limited", "").strip().lower() == "false"


@contextlib.contextmanager
def _mujoco_warnings() -> Iterator[list[str]]:
    """MuJoCo's warnings (printed on stderr by default) collected into a list instead."""
    caught: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    try:
        yield caught
    finally:
        mujoco.set_mju_user_warning(previous)


def _declared_joint_attrs(path: Path) -> dict[str, dict[str, str]]:
    """The ``range`` and ``limited`` attributes written on each named ``<joint>`` of an
    MJCF file and the files it includes (what the compiled model cannot tell apart:
    ``range="0 0"`` and no range). Unreadable files give what was read."""
    out: dict[str, dict[str, str]] = {}
    todo: list[Path] = [path]
    seen: set[Path] = set()
    while todo and len(seen) < 64:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        try:
            root = ElementTree.parse(f).getroot()
        except (OSError, ElementTree.ParseError):
            continue
        for el in root.iter():
            if el.tag == "joint" and el.get("name"):
                attrs = {k: v for k, v in el.attrib.items() if k in ("range", "limited")}
                out.setdefault(str(el.get("name")), attrs)
            elif el.tag == "include" and el.get("file"):
                for base in (f.parent, path.parent):
                    cand = base / str(el.get("file"))
                    if cand.is_file():
                        todo.append(cand)
                        break
    return out


# Suffixes of files that are no MJCF scene: images hdplan does not read as maps.
_NOT_MJCF = (".webp", ".svg", ".ico", ".heic", ".avif", ".jp2", ".psd", ".npy", ".npz", ".json")


def check_mjcf_suffix(path: Path) -> None:
    """Refuse a file that is neither a map hdplan reads nor, by its suffix, an MJCF scene."""
    from hdplan.maps import MAP_SUFFIXES

    if path.suffix.lower() in _NOT_MJCF:
        raise SceneError(
            f"{path.name}: {path.suffix} is no map format hdplan reads, nor an MJCF scene "
            f"(.xml); maps are {', '.join(MAP_SUFFIXES)} (convert the image to .png)"
        )


def mujoco_message(exc: BaseException) -> str:
    """MuJoCo's multi-line compile error in one line: the error, its element and line.

    ``"Error: unknown attribute\nElement 'joint', line 3\n"`` becomes
    ``"unknown attribute (element 'joint', line 3)"``.
    """
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    head = lines[0].removeprefix("Error:").strip()
    where = "; ".join(lines[1:])
    if where:
        where = where[0].lower() + where[1:]
    return f"{head} ({where})" if where else head


def _joint_name(model: mujoco.MjModel, j: int) -> str:
    return str(model.joint(j).name) or f"joint{j}"


# mj_saveModel's header: five int32 (file id, sizeof(mjtNum), the count of size fields,
# MuJoCo's version, one more), then the model's size fields (nq, nv, ...) as int64, in
# the order of MjModel._all_fields. The layout is checked before it is relied on.
_MJB_SIZES_AT = 20
_MJB_SIZE_BYTES = 8
_PATH_SIZE_FIELDS = ("npaths", "nbuffer")


def model_bytes_without_paths(model: mujoco.MjModel) -> bytes:
    """A model's MJB bytes with its recorded asset paths cut out.

    The paths buffer is removed, the size fields its length changes (``npaths``,
    ``nbuffer``) zeroed and the assets' addresses into it (``mesh_pathadr``, ...) set
    to -1 in a copy. The header layout is checked against the model's own size fields
    first; where it does not hold (a future MuJoCo), or the paths are not found
    exactly once, the MJB is returned with the paths in (still exact, but then a mesh
    scene's bytes depend on where its files are).
    Models that record no path get their plain MJB, byte for byte.
    """
    paths = bytes(model.paths)
    if not paths.strip(b"\0"):
        return _mjb(model)
    fields = list(model._all_fields)
    model = copy.copy(model)  # deep: the caller's model keeps its addresses
    for name in fields:
        if name.endswith("_pathadr"):
            getattr(model, name)[:] = -1
    raw = _mjb(model)
    # Size fields that the paths' length changes (nbuffer: the padded in-memory size).
    sizes = [fields.index(f) for f in _PATH_SIZE_FIELDS if f in fields]
    if len(sizes) != len(_PATH_SIZE_FIELDS) or raw.count(paths) != 1:
        return raw
    n = max(sizes) + 1
    header = np.frombuffer(raw, dtype="<i8", count=n, offset=_MJB_SIZES_AT)
    if any(int(header[i]) != int(getattr(model, fields[i])) for i in range(n)):
        return raw
    cut = raw.find(paths)
    out = bytearray(raw)
    del out[cut : cut + len(paths)]
    for i in sizes:  # before the cut, so their offsets still hold
        at = _MJB_SIZES_AT + _MJB_SIZE_BYTES * i
        out[at : at + _MJB_SIZE_BYTES] = bytes(_MJB_SIZE_BYTES)
    return bytes(out)


def _mjb(model: mujoco.MjModel) -> bytes:
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()
