"""MuJoCo scenes as configuration spaces: planning joints, ranges, and collision checks.

A :class:`Scene` is an MJCF model plus a choice of m planning joints (hinges), their
ranges [rad], and a pose that holds every other joint. It hands out the grid over
those ranges (:meth:`Scene.grid`, a :class:`hdplan.jointgrid.JointGrid`: cells of
the digital map <-> joint values, docs/design.md section 1), and it answers "does
the arm collide here?".

What counts as a collision is the scene's :class:`hdplan.mujoco.collision.CollisionModel`
(``Scene.collision``): MuJoCo's contacts on a private copy of the model with
hdplan's clearance margin. The planning joints, their ranges and which of them are
continuous (circular axes) are read in :mod:`hdplan.mujoco.joints`; MJCF files are
compiled in :mod:`hdplan.mujoco.mjcf`.

Degrees are for people (:mod:`hdplan.mujoco.units`, the CLI); every array here is radians.
A Scene owns MuJoCo state and is not thread-safe.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.batching import BATCH_SIZE, BATCH_THRESHOLD
from hdplan.errors import InvalidOption, UnknownName
from hdplan.grid import Cell
from hdplan.jointgrid import (
    RANGE_TOL,
    JointGrid,
)
from hdplan.mujoco import configs, units
from hdplan.mujoco.certify import Certifier
from hdplan.mujoco.collision import CollisionModel
from hdplan.mujoco.configs import JointSpace
from hdplan.mujoco.joints import (
    DEFAULT_NUM_JOINTS,
    QPOS_WIDTH,
    SCALAR_JOINTS,
    format_joint_range,
    format_joint_value,
    hinge_ids,
    joint_name,
    joint_ranges,
    periodic_joints,
    select_joints,
    wrap_deg,
)
from hdplan.mujoco.mjcf import compile_file, route_mujoco_log
from hdplan.mujoco.world import MujocoWorld

__all__ = ["BATCH_SIZE", "BATCH_THRESHOLD", "DEFAULT_NUM_JOINTS", "Scene", "hinge_ids", "wrap_deg"]

# MuJoCo's warnings go to <cache>/MUJOCO_LOG.TXT, not to the current folder (a clone).
route_mujoco_log()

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
      collision: The :class:`hdplan.mujoco.collision.CollisionModel`: the collision
        model, the planning joints' qpos addresses, the hold pose; its checks.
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

        joint_ids = select_joints(model, joints, where=self._where)
        self.joint_names: tuple[str, ...] = tuple(joint_name(model, j) for j in joint_ids)
        self._joint_ids = np.array(joint_ids, dtype=np.intp)
        self.ranges: RealArray = joint_ranges(
            model, joint_ids, self.joint_names, ranges_rad, path=self.path, where=self._where
        )
        self.ranges.flags.writeable = False
        self.periodic: tuple[bool, ...] = periodic_joints(
            model, joint_ids, self.joint_names, self.ranges, ranges_rad, wrap
        )
        self.space = JointSpace(self.joint_names, self.ranges, self.periodic, self._where)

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

        self.collision = CollisionModel(
            model,
            name=name,
            where=self._where,
            joint_ids=self._joint_ids,
            joint_names=self.joint_names,
            ranges=self.ranges,
            hold_key=self._hold_key,
            hold_qpos=self.hold_qpos,
            margin=self.margin,
        )
        self._qadr = self.collision.qpos_adr
        self._check_model = self.collision.model
        self._certifier: Certifier | None = None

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
        p, model, warnings = compile_file(path)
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
        scene.load_warnings = warnings
        return scene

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
            n for n in (joint_name(self.model, j) for j in range(self.model.njnt))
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
            name = joint_name(self.model, j)
            if name in planned:
                continue
            adr = int(self.model.jnt_qposadr[j])
            width = QPOS_WIDTH[int(self.model.jnt_type[j])]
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
            name = joint_name(m, j)
            kind = int(m.jnt_type[j])
            if name in planned or not m.jnt_limited[j] or kind not in SCALAR_JOINTS:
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
        return self.collision.keyframe_collides(self._key_id(keyframe))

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
        return self.space.grid(resolution)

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
        return self.space.cell(q_rad, resolution, what=what)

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
        return self.space.wrap_config(q_rad)

    def display_deg(self, q_rad: npt.ArrayLike) -> RealArray:
        """Joint values in degrees for people: continuous joints in (-180, 180].

        Args:
          q_rad: (..., m) float [rad].
        """
        return self.space.display_deg(q_rad)

    def check_range(self, q_rad: npt.ArrayLike, *, what: str = "configuration") -> None:
        """Raise unless every value is within its joint's range.

        Raises:
          InvalidProblem: Naming the joint, the value and the range, in degrees.
        """
        self.space.check_range(q_rad, what=what)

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
        return configs.free_cell(self.space, self.collision, q_rad, grid, what=what)

    def check_one_cell(
        self, q_start_rad: npt.ArrayLike, q_goal_rad: npt.ArrayLike, grid: JointGrid | int
    ) -> str | None:
        """When start and goal lie in one cell, check the motion no planner checks.

        A planner given one cell as start and goal succeeds at once (P = 0) without a
        single check. So the arm's own motion is checked here, with plain MuJoCo at
        dense samples (at most :data:`hdplan.mujoco.configs.ONE_CELL_STEP_RAD` and a
        quarter cell apart on every axis): start -> goal, and start -> the cell's
        centre -> goal.

        Returns:
          None when the two lie in different cells; else a note for the user that
          the motion was checked (and is collision free).

        Raises:
          InvalidProblem: The motion collides, or it is too long to sample densely
            (more than :data:`hdplan.mujoco.configs.MAX_ONE_CELL_SAMPLES` samples); the
            message names a finer resolution that puts the two in different cells.
        """
        return configs.check_one_cell(self.space, self.collision, q_start_rad, q_goal_rad, grid)

    # -- collision (the checks are self.collision's) -------------------------------------

    def in_collision(self, q_rad: npt.ArrayLike) -> bool:
        """Whether the arm collides at one configuration.

        Args:
          q_rad: (m,) float [rad].
        """
        q = self._as_config(q_rad)
        return self.collision.collides(q)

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
        return self.collision.in_collision_unchecked(q)

    def colliding_geoms(self, q_rad: npt.ArrayLike) -> list[tuple[str, str]]:
        """The pairs of geoms in contact at a configuration.

        Args:
          q_rad: (m,) float [rad].

        Returns:
          (geom1, geom2) names, one pair per contact (unnamed geoms as
          ``"<body>/geom<id>"``); empty when the configuration is free.
        """
        q = self._as_config(q_rad)
        return self.collision.colliding_geoms(q)

    def contacts(self, q_rad: npt.ArrayLike) -> list[tuple[str, str, float]]:
        """Every contact at a configuration: (geom1, geom2, distance [m]), distance < 0
        when they penetrate (< margin counts as a collision).

        Args:
          q_rad: (m,) float [rad].
        """
        q = self._as_config(q_rad)
        return self.collision.contacts(q)

    def check_free(
        self, q_rad: npt.ArrayLike, *, what: str = "start", hint: str | None = None
    ) -> None:
        """Raise unless a configuration is within range and collision free.

        Raises:
          InvalidProblem: Naming the colliding geoms (or the joint range in degrees).
        """
        configs.check_free(self.space, self.collision, q_rad, what=what, hint=hint)

    def touching_everywhere(self, geom1: int, geom2: int, *, samples: int = 32) -> bool:
        """Whether two geoms are within the margin (touching) at every configuration
        tried: the hold pose and ``samples`` seeded ones over the planning joints'
        ranges. Such a pair (a link and the body it is mounted on) is never collision
        free and can never be certified apart: it wants an ``<exclude>``."""
        return self.collision.touching_everywhere(geom1, geom2, samples=samples)

    def geom_name(self, g: int) -> str:
        """A geom's name; an unnamed one as ``<body>/geom<id>``."""
        return self.collision.geom_name(g)

    def body_name(self, g: int) -> str:
        """The name of geom g's body (``world``, or ``body<id>`` when unnamed)."""
        return self.collision.body_name(g)

    def _as_config(self, q_rad: npt.ArrayLike) -> RealArray:
        return self.space.as_config(q_rad)

    # -- worlds ------------------------------------------------------------------------

    def collision_model_bytes(self) -> bytes:
        """The collision model (margins applied) as MJB bytes: its exact content.

        The asset file paths MuJoCo records (absolute, for mesh scenes) are left out,
        so the bytes, and the cache keys and result hashes made from them, are the
        same wherever the checkout is; the assets' content is in the model itself.
        """
        return self.collision.model_bytes()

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
        return self.collision.model

    def certifier(self) -> Certifier:
        """This scene's :class:`hdplan.mujoco.certify.Certifier` (made once, on first use)."""
        if self._certifier is None:
            self._certifier = Certifier(
                self.collision, batch_size=BATCH_SIZE, batch_threshold=BATCH_THRESHOLD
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
