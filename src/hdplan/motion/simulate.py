"""A plan executed by MuJoCo's physics: the arm's actuators follow a timed trajectory.

:func:`simulate` turns a result into a trajectory (:mod:`hdplan.motion.trajectory`: the path
shortcut through the cells the planner knows Free, or the whole sensing motion, timed
with TOPP-RA under joint velocity, acceleration and torque limits) and runs it with
``mj_step`` on a private copy of the scene, gravity on:

- The scene's own actuators drive its joints (position servos where it has them).
  A hinge without an actuator gets a position servo on the private copy (through
  ``MjSpec``) with gains from its own inertia: kp = M_jj w^2, kv = 2 zeta M_jj w with
  w = 2 pi :data:`SERVO_HZ` and zeta = :data:`SERVO_DAMPING`, M_jj the joint-space
  inertia (armature included) at the start pose.
- Every step, the inverse dynamics of the reference (``mj_inverse`` at the reference
  position and velocity and the reference's mean acceleration over the step: gravity,
  Coriolis, joint damping and inertia, in discrete time, ``mjENBL_INVDISCRETE``)
  is the actuators' feed-forward, given through their own control input: for an
  actuator of force gain g and bias b0 + b1 l + b2 v (a position servo: g = kp,
  b1 = -kp, b2 = -kv), ctrl = (f - b0 - b1 l_ref - b2 v_ref) / g, so that the
  actuator's force is f at the reference and feedback (kp, kv) acts on the error.
  The actuator's force, its limits (forcerange, the joint's actuatorfrcrange) and
  its ctrlrange apply as the model says. Joints that are not planned are held at the
  hold pose by their actuators in the same way.
- The run stops with a status on the first penetrating contact (status
  ``contact``), on a tracking error over the tolerance (``tracking_error``), or on a
  non-finite state (``unstable``); after the trajectory the arm is held at its end
  for :data:`SETTLE_S` and must then be within the goal tolerance (``success``,
  else ``goal_not_reached``).

Recorded at every step: t, qpos, qvel, ctrl and actuator force of the planned
joints, the reference, and the full qpos (what the video and the viewer replay).
"""

from __future__ import annotations

import dataclasses
import enum
import io
import json
import math
import os
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, SceneError
from hdplan.files import atomic_output
from hdplan.motion.trajectory import (
    DEFAULT_AMAX_DEG_S2,
    DEFAULT_VMAX_DEG_S,
    Limits,
    Shortcut,
    TimedPath,
    check_limit_options,
    shortcut,
    time_parameterize,
)
from hdplan.result import PlanResult
from hdplan.targets import SceneTarget

__all__ = [
    "DEFAULT_TRACKING_TOL_DEG",
    "GOAL_TOL_DEG",
    "SETTLE_S",
    "SIM_FORMAT",
    "SimModel",
    "SimStatus",
    "Simulation",
    "check_simulation_output",
    "execute",
    "load_simulation_npz",
    "sim_model",
    "sim_path",
    "simulate",
    "write_simulation_npz",
]

FloatArray = npt.NDArray[np.float64]

#: The marker of a trajectory file hdplan wrote (``<stem>.sim.npz``).
SIM_FORMAT = "hdplan-sim/1"
#: Added servos: natural frequency [Hz] and damping ratio of each joint's loop.
SERVO_HZ = 8.0
SERVO_DAMPING = 1.0
#: Stop when a joint is farther than this from its reference [deg].
DEFAULT_TRACKING_TOL_DEG = 5.0
#: The end must be reached within this [deg] after settling.
GOAL_TOL_DEG = 1.0
#: Time held at the end of the trajectory before the goal is checked [s].
SETTLE_S = 0.3


class SimStatus(enum.Enum):
    """How a simulated execution ended."""

    SUCCESS = "success"
    CONTACT = "contact"
    TRACKING_ERROR = "tracking_error"
    GOAL_NOT_REACHED = "goal_not_reached"
    UNSTABLE = "unstable"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    SimStatus.SUCCESS: "the arm followed the trajectory and reached its end",
    SimStatus.CONTACT: "stopped: the arm touched an obstacle (a penetrating contact)",
    SimStatus.TRACKING_ERROR: "stopped: a joint left its reference by more than the tolerance",
    SimStatus.GOAL_NOT_REACHED: "the arm did not settle within the goal tolerance",
    SimStatus.UNSTABLE: "stopped: the simulation diverged (non-finite state)",
}


# -- the model that runs -----------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SimModel:
    """The private model a simulation steps, and how its joints are driven.

    Attributes:
      model: The private copy (servos added where the scene has none).
      joint_ids: (n,) every hinge driven (planned first, then held), model ids.
      actuator_ids: (n,) the actuator of each.
      added: (n,) True where hdplan added the servo.
      kp, kv: (n,) the servos' gains [N m/rad, N m s/rad] (scene servos: theirs;
        motors: 0).
      planned: Number of planned joints (the first entries).
    """

    model: mujoco.MjModel
    joint_ids: npt.NDArray[np.intp]
    actuator_ids: npt.NDArray[np.intp]
    added: npt.NDArray[np.bool_]
    kp: FloatArray
    kv: FloatArray
    planned: int

    @property
    def dof_ids(self) -> npt.NDArray[np.intp]:
        return np.asarray(self.model.jnt_dofadr[self.joint_ids], dtype=np.intp)

    @property
    def qpos_ids(self) -> npt.NDArray[np.intp]:
        return np.asarray(self.model.jnt_qposadr[self.joint_ids], dtype=np.intp)


def _joint_actuators(model: mujoco.MjModel) -> dict[int, int]:
    out: dict[int, int] = {}
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT):
            out.setdefault(int(model.actuator_trnid[a, 0]), a)
    return out


def sim_model(target: SceneTarget) -> SimModel:
    """The private model of a scene for simulation, servos added where it has none.

    Raises:
      SceneError: A driven joint's actuator is not one hdplan can feed forward
        (a fixed gain, an affine or no bias, no activation dynamics).
    """
    scene = target.scene
    base = scene.model
    planned = [int(j) for j in scene.joint_ids]
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    hinges = [j for j in range(base.njnt) if int(base.jnt_type[j]) == hinge]
    joints = planned + [j for j in hinges if j not in planned]
    acts = _joint_actuators(base)
    missing = [j for j in joints if j not in acts]
    model = base
    if missing:
        if scene.path is None:
            raise SceneError(
                f"joints {', '.join(base.joint(j).name for j in missing)} have no actuator "
                "and the scene has no MJCF file to add servos to; load it with Scene.from_file"
            )
        inertia = _joint_inertia(base, target)
        spec = mujoco.MjSpec.from_file(str(scene.path))
        w = 2 * math.pi * SERVO_HZ
        for j in missing:
            act = spec.add_actuator()
            act.name = f"hdplan_servo_{base.joint(j).name}"
            act.target = base.joint(j).name
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            mjj = inertia[int(base.jnt_dofadr[j])]
            act.set_to_position(kp=mjj * w * w, kv=2 * SERVO_DAMPING * mjj * w)
        model = spec.compile()
        if model.nq != base.nq or model.nv != base.nv:
            raise SceneError("adding servos changed the model's joints; report this as a bug")
        acts = _joint_actuators(model)
    else:
        model = _copy(base)
    # Inverse dynamics in discrete time: mj_inverse then inverts the integrator's own
    # step (implicit joint damping included), so the feed-forward lands on the reference.
    model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    ids = np.array([acts[j] for j in joints], dtype=np.intp)
    for j, a in zip(joints, ids, strict=True):
        _check_actuator(model, int(a), model.joint(j).name)
    kp = np.array([-model.actuator_biasprm[a, 1] for a in ids], dtype=np.float64)
    kv = np.array([-model.actuator_biasprm[a, 2] for a in ids], dtype=np.float64)
    added = np.array([j in missing for j in joints], dtype=bool)
    return SimModel(model, np.array(joints, dtype=np.intp), ids, added, kp, kv, len(planned))


def _copy(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.copy(model)  # MjModel copies are deep


def _joint_inertia(model: mujoco.MjModel, target: SceneTarget) -> FloatArray:
    """diag(M) at the start pose (hold pose, planned joints at the start) [kg m^2]."""
    d = mujoco.MjData(model)
    d.qpos[:] = target.scene.qpos(target.q_start_rad)
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, d, full)  # MuJoCo 4
    except TypeError:
        mujoco.mj_fullM(model, full, d.qM)  # MuJoCo 3
    return np.asarray(np.diag(full), dtype=np.float64)


_AFFINE_OR_NONE = (int(mujoco.mjtBias.mjBIAS_NONE), int(mujoco.mjtBias.mjBIAS_AFFINE))


def _check_actuator(model: mujoco.MjModel, a: int, joint: str) -> None:
    name = model.actuator(a).name or f"actuator{a}"
    ok = (
        int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE)
        and int(model.actuator_gaintype[a]) == int(mujoco.mjtGain.mjGAIN_FIXED)
        and int(model.actuator_biastype[a]) in _AFFINE_OR_NONE
        and model.actuator_gainprm[a, 0] != 0
    )
    if not ok:
        raise SceneError(
            f"actuator {name!r} of joint {joint!r} is not one hdplan can drive (it needs a "
            "fixed gain, an affine or no bias and no activation dynamics: a <position>, "
            "<motor> or such a <general>); give the joint such an actuator"
        )


def _torque_limits(sm: SimModel) -> tuple[FloatArray, tuple[str, ...]]:
    """(n, 2) generalized force limits of the driven joints [N m] and their sources."""
    m = sm.model
    out = np.tile([-np.inf, np.inf], (len(sm.joint_ids), 1))
    src = []
    for i, (j, a) in enumerate(zip(sm.joint_ids, sm.actuator_ids, strict=True)):
        where = []
        gear = abs(float(m.actuator_gear[a, 0]))
        if m.actuator_forcelimited[a]:
            lo, hi = sorted(m.actuator_forcerange[a] * gear)
            out[i] = [max(out[i, 0], lo), min(out[i, 1], hi)]
            where.append("forcerange")
        if (
            int(m.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
            and m.actuator_ctrllimited[a]
        ):
            lo, hi = sorted(m.actuator_ctrlrange[a] * m.actuator_gainprm[a, 0] * gear)
            out[i] = [max(out[i, 0], lo), min(out[i, 1], hi)]
            where.append("ctrlrange")
        if m.jnt_actfrclimited[j]:
            lo, hi = m.jnt_actfrcrange[j]
            out[i] = [max(out[i, 0], lo), min(out[i, 1], hi)]
            where.append("actuatorfrcrange")
        src.append("+".join(where))
    return out, tuple(src)


# -- the trajectory ------------------------------------------------------------------------


def sim_path(
    target: SceneTarget, result: PlanResult, *, show: str = "path"
) -> tuple[FloatArray, Shortcut | None]:
    """The polyline a simulation follows [rad]: the shortcut path, or the whole motion.

    Args:
      show: "path" (the selected path, shortcut through the cells the planner knows
        Free) or "motion" (everything the robot did, straight runs merged, its steps
        checked and repaired as the path's are, not shortcut: its back-and-forth is
        the point).

    Raises:
      InvalidOption: The result has no such cells.
    """
    if show not in ("path", "motion"):
        raise InvalidOption(f"the simulation follows the path or the motion, not {show!r}")
    cells = result.path if show == "path" else result.motion
    if not cells:
        hint = "; try --show motion" if show == "path" and result.motion else ""
        raise InvalidOption(
            f"the result has no {show} to simulate (status {result.status.value}){hint}"
        )
    goal = target.q_goal_rad if result.success else None
    if show == "path":
        known = list(result.motion) + list(result.visited)
        sc = shortcut(target, list(cells), known_free=known, q_start_rad=target.q_start_rad,
                      q_goal_rad=goal)  # fmt: skip
        return sc.waypoints_rad, sc
    reached = goal is not None and tuple(cells[-1]) == tuple(result.goal)
    sc = shortcut(target, list(cells), q_start_rad=target.q_start_rad,
                  q_goal_rad=goal if reached else None, shorten=False)  # fmt: skip
    return sc.waypoints_rad, sc


def limits_for(sm: SimModel, *, vmax_deg_s: float, amax_deg_s2: float) -> Limits:
    """The planned joints' limits: the options' speed and acceleration, the model's
    torque limits (actuator forcerange, a motor's ctrlrange, joint actuatorfrcrange)."""
    m = sm.planned
    torque, src = _torque_limits(sm)
    return Limits(
        vmax_rad_s=np.full(m, math.radians(vmax_deg_s)),
        amax_rad_s2=np.full(m, math.radians(amax_deg_s2)),
        torque_nm=torque[:m],
        sources=src[:m],
    )


def _timing_limits(sm: SimModel, limits: Limits) -> Limits:
    """The torque limits TOPP-RA gets: less the joint damping at the speed limit.

    TOPP-RA's torque model is A(q) qdd + qd' B(q) qd + C(q): a force linear in the
    velocity (joint damping) has no place in it. The inverse dynamics it calls leaves
    damping out (:func:`_inverse_dynamics`), and each limit is narrowed by the most
    damping can take, damping x vmax, instead (conservative).
    """
    if limits.torque_nm is None:
        return limits
    damp = np.asarray(sm.model.dof_damping[sm.dof_ids[: sm.planned]], dtype=np.float64)
    take = damp * limits.vmax_rad_s
    tau = limits.torque_nm.copy()
    tau[:, 0] = np.minimum(tau[:, 0] + take, 0.0)
    tau[:, 1] = np.maximum(tau[:, 1] - take, 0.0)
    return dataclasses.replace(limits, torque_nm=tau)


def _inverse_dynamics(sm: SimModel, hold_qpos: FloatArray) -> Any:
    """(q, qd, qdd) -> the planned joints' generalized forces [N m], joint damping
    left out (see :func:`_timing_limits`)."""
    m = _copy(sm.model)
    m.dof_damping[:] = 0.0
    d = mujoco.MjData(m)
    q_ids, dofs = sm.qpos_ids[: sm.planned], sm.dof_ids[: sm.planned]

    def inv(q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
        d.qpos[:] = hold_qpos
        d.qpos[q_ids] = q
        d.qvel[:] = 0.0
        d.qvel[dofs] = qd
        d.qacc[:] = 0.0
        d.qacc[dofs] = qdd
        mujoco.mj_inverse(m, d)
        return np.array(d.qfrc_inverse[dofs], dtype=np.float64)

    return inv


# -- the run ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Simulation:
    """A simulated execution: its summary and its record.

    Attributes:
      status: How it ended.
      joint_names: (m,) the planned joints.
      t: (T,) step times [s].
      qpos, qvel: (T, m) the planned joints' positions [rad] and velocities [rad/s].
      ctrl, force: (T, m) their actuators' control inputs and forces.
      qpos_ref, qvel_ref: (T, m) the reference.
      qpos_full: (T, nq) every joint (what the video and viewer replay).
      hold_error_deg: Largest distance of a held joint from the hold pose [deg].
      info: The JSON summary (:meth:`to_dict`), without the arrays.
    """

    status: SimStatus
    joint_names: tuple[str, ...]
    t: FloatArray
    qpos: FloatArray
    qvel: FloatArray
    ctrl: FloatArray
    force: FloatArray
    qpos_ref: FloatArray
    qvel_ref: FloatArray
    qpos_full: FloatArray
    hold_error_deg: float
    info: dict[str, Any]

    @property
    def success(self) -> bool:
        return self.status is SimStatus.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """The result JSON's ``simulation`` object."""
        return dict(self.info)

    def summary(self) -> str:
        """One line for humans."""
        i = self.info
        ratio = i["max_force_ratio"]
        force = "n/a" if ratio is None else f"{ratio:.2f}"
        return (
            f"simulation: {self.status.value} duration={i['duration_s']:.2f}s "
            f"tracking max={i['max_tracking_error_deg']:.3f} "
            f"rms={i['rms_tracking_error_deg']:.3f} deg, max speed "
            f"{i['max_speed_ratio']:.3f} of {i['vmax_deg_s']:g} deg/s, force ratio {force}, "
            f"contacts={i['contacts']} wall={i['wall_time_s']:.2f}s"
        )


def simulate(
    target: SceneTarget,
    result: PlanResult,
    *,
    show: str = "path",
    vmax_deg_s: float = DEFAULT_VMAX_DEG_S,
    amax_deg_s2: float = DEFAULT_AMAX_DEG_S2,
    tracking_tol_deg: float = DEFAULT_TRACKING_TOL_DEG,
) -> Simulation:
    """Execute a result's path (or motion) with the scene's physics; see the module.

    Args:
      target: The scene target the result was planned on.
      result: The result.
      show: "path" (shortcut) or "motion" (the whole sensing motion).
      vmax_deg_s, amax_deg_s2: Joint speed [deg/s] and acceleration [deg/s^2] limits.
      tracking_tol_deg: Stop when a joint leaves its reference by more [deg].
    """
    check_limit_options(vmax_deg_s, amax_deg_s2)
    t0 = time.perf_counter()
    wp, sc = sim_path(target, result, show=show)
    sm = sim_model(target)
    sim = execute(
        target, sm, wp, vmax_deg_s=vmax_deg_s, amax_deg_s2=amax_deg_s2,
        tracking_tol_deg=tracking_tol_deg,
    )  # fmt: skip
    info = dict(sim.info)
    size = np.asarray(target.grid.cell_size, dtype=np.float64)
    info.update(
        show=show,
        path_length_cells=float(result.P) if show == "path" else None,
        trajectory_length_cells=(sc.length_cells if sc is not None else _polyline_cells(wp, size)),
        unsafe_segments=0 if sc is None else sc.unsafe_segments,
        repaired_segments=0 if sc is None else sc.repaired_segments,
        cells_classified=0 if sc is None else sc.cells_classified,
        wall_time_s=time.perf_counter() - t0,
    )
    return dataclasses.replace(sim, info=info)


def _polyline_cells(wp: FloatArray, size: FloatArray) -> float:
    if len(wp) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(wp, axis=0) / size, axis=1).sum())


def execute(
    target: SceneTarget,
    sm: SimModel,
    waypoints_rad: npt.ArrayLike,
    *,
    vmax_deg_s: float = DEFAULT_VMAX_DEG_S,
    amax_deg_s2: float = DEFAULT_AMAX_DEG_S2,
    tracking_tol_deg: float = DEFAULT_TRACKING_TOL_DEG,
    goal_tol_deg: float = GOAL_TOL_DEG,
    settle_s: float = SETTLE_S,
) -> Simulation:
    """Time a polyline and run it with mj_step; the record and its summary.

    Args:
      waypoints_rad: (K, m) the planned joints' polyline [rad] (not checked for
        collisions here: a colliding one stops with status ``contact``).
    """
    t_wall = time.perf_counter()
    check_limit_options(vmax_deg_s, amax_deg_s2)
    wp = np.asarray(waypoints_rad, dtype=np.float64)
    scene = target.scene
    model = sm.model
    hold = np.asarray(scene.hold_qpos, dtype=np.float64)
    limits = limits_for(sm, vmax_deg_s=vmax_deg_s, amax_deg_s2=amax_deg_s2)
    timed: TimedPath = time_parameterize(
        wp,
        _timing_limits(sm, limits),
        inverse_dynamics=_inverse_dynamics(sm, hold) if limits.has_torque else None,
    )
    dt = float(model.opt.timestep)
    n_traj = math.ceil(timed.duration / dt - 1e-9)
    n_steps = n_traj + math.ceil(settle_s / dt)
    times = np.arange(n_steps + 1) * dt
    q_ref, qd_ref, _ = timed.sample(times)
    # The feed-forward acceleration of step k is the reference's mean acceleration
    # over it, (qd_ref[k+1] - qd_ref[k]) / dt: the integrator then lands on the
    # reference velocity (a sampled instantaneous value misses where it jumps).
    qdd_ref = np.vstack([np.diff(qd_ref, axis=0) / dt, np.zeros((1, qd_ref.shape[1]))])

    d = mujoco.MjData(model)
    if scene.hold_key >= 0:
        mujoco.mj_resetDataKeyframe(model, d, scene.hold_key)
    else:
        mujoco.mj_resetData(model, d)
    d.qpos[scene.qpos_adr] = wp[0]
    d.qvel[:] = 0.0
    ref = mujoco.MjData(model)
    ref.qpos[:] = d.qpos
    if model.nmocap:
        ref.mocap_pos[:], ref.mocap_quat[:] = d.mocap_pos, d.mocap_quat
    mujoco.mj_forward(model, d)

    mp = sm.planned
    qids, dofs, acts = sm.qpos_ids, sm.dof_ids, sm.actuator_ids
    gear = model.actuator_gear[acts, 0].copy()
    gain = model.actuator_gainprm[acts, 0].copy()
    bias = model.actuator_biasprm[acts, :3].copy()
    affine = model.actuator_biastype[acts] == int(mujoco.mjtBias.mjBIAS_AFFINE)
    bias[~affine] = 0.0
    lim = model.actuator_ctrllimited[acts].astype(bool)
    crange = model.actuator_ctrlrange[acts]
    held_q = hold[qids[mp:]]
    torque, _ = _torque_limits(sm)
    limit = np.maximum(np.abs(torque[:, 0]), np.abs(torque[:, 1]))

    rec_n = n_steps + 1
    rec = {k: np.zeros((rec_n, mp)) for k in ("qpos", "qvel", "ctrl", "force")}
    full = np.zeros((rec_n, model.nq))
    status = SimStatus.SUCCESS
    contacts = 0
    pairs: list[tuple[str, str]] = []
    max_pen = 0.0
    hold_err = 0.0
    max_ratio = 0.0
    tol = math.radians(tracking_tol_deg)
    last = 0
    for k in range(rec_n):
        # Record the state at t_k, then check it, then drive towards t_{k+1}.
        rec["qpos"][k] = d.qpos[qids[:mp]]
        rec["qvel"][k] = d.qvel[dofs[:mp]]
        full[k] = d.qpos
        last = k
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            status = SimStatus.UNSTABLE
            break
        pen = [i for i in range(d.ncon) if d.contact.dist[i] < 0]
        if pen:
            contacts = len(pen)
            max_pen = max(max_pen, float(-min(d.contact.dist[i] for i in pen)))
            pairs = _pairs(model, d, pen)
            status = SimStatus.CONTACT
            break
        err = np.abs(d.qpos[qids[:mp]] - q_ref[k])
        if held_q.size:
            hold_err = max(hold_err, float(np.max(np.abs(d.qpos[qids[mp:]] - held_q))))
        if float(err.max(initial=0.0)) > tol or hold_err > tol:
            status = SimStatus.TRACKING_ERROR
            break
        if k == rec_n - 1:
            break
        # Feed-forward: the inverse dynamics of the reference at t_k (the step from
        # t_k to t_k+1 applies the acceleration of the state at t_k).
        ref.qpos[scene.qpos_adr] = q_ref[k]
        ref.qvel[:] = 0.0
        ref.qvel[dofs[:mp]] = qd_ref[k]
        ref.qacc[:] = 0.0
        ref.qacc[dofs[:mp]] = qdd_ref[k]
        mujoco.mj_inverse(model, ref)
        f = ref.qfrc_inverse[dofs] / gear
        length = gear * ref.qpos[qids]
        vel = gear * ref.qvel[dofs]
        ctrl = (f - bias[:, 0] - bias[:, 1] * length - bias[:, 2] * vel) / gain
        ctrl = np.where(lim, np.clip(ctrl, crange[:, 0], crange[:, 1]), ctrl)
        d.ctrl[acts] = ctrl
        mujoco.mj_step(model, d)
        force = d.actuator_force[acts] * gear
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = np.where(np.isfinite(limit), np.abs(force) / limit, 0.0)
        max_ratio = max(max_ratio, float(ratios.max(initial=0.0)))
        rec["ctrl"][k] = ctrl[:mp]
        rec["force"][k] = force[:mp]
    end = last + 1
    t = np.asarray(times[:end], dtype=np.float64)
    rec = {key: v[:end] for key, v in rec.items()}
    rec["ctrl"][end - 1] = rec["ctrl"][max(end - 2, 0)]
    rec["force"][end - 1] = rec["force"][max(end - 2, 0)]
    err_deg = np.degrees(np.abs(rec["qpos"] - q_ref[:end]))
    final_deg = float(np.degrees(np.abs(rec["qpos"][-1] - wp[-1])).max(initial=0.0))
    if status is SimStatus.SUCCESS and final_deg > goal_tol_deg:
        status = SimStatus.GOAL_NOT_REACHED
    speed_ratio = float(np.max(np.abs(rec["qvel"]) / limits.vmax_rad_s, initial=0.0))
    acc = np.diff(rec["qvel"], axis=0) / dt if end > 1 else np.zeros((0, mp))
    acc_ratio = float(np.max(np.abs(acc) / limits.amax_rad_s2, initial=0.0))
    any_limit = bool(np.isfinite(limit).any())
    info: dict[str, Any] = {
        "status": status.value,
        "message": status.message,
        "duration_s": timed.duration,
        "dt": dt,
        "vmax_deg_s": float(vmax_deg_s),
        "amax_deg_s2": float(amax_deg_s2),
        "max_tracking_error_deg": float(err_deg.max(initial=0.0)),
        "rms_tracking_error_deg": float(np.sqrt(np.mean(err_deg**2))) if err_deg.size else 0.0,
        "max_force_ratio": max_ratio if any_limit else None,
        "contacts": contacts,
        "max_penetration_m": max_pen,
        "contact_pairs": [list(p) for p in pairs],
        "stopped_at_s": float(t[-1]) if status in _STOPS else None,
        "final_error_deg": final_deg,
        "max_hold_error_deg": math.degrees(hold_err),
        "max_speed_ratio": speed_ratio,
        "max_acceleration_ratio": acc_ratio,
        "tracking_tol_deg": float(tracking_tol_deg),
        "waypoints": len(wp),
        "torque_limits_nm": [
            None if not np.isfinite(lo_hi).any() else [float(x) for x in lo_hi]
            for lo_hi in torque[:mp]
        ],
        "torque_limit_sources": list(limits.sources),
        "max_force_nm": [float(x) for x in np.abs(rec["force"]).max(axis=0, initial=0.0)],
        "servos": [
            {
                "joint": model.joint(int(j)).name,
                "actuator": model.actuator(int(a)).name,
                "added": bool(ad),
                "kp": float(p),
                "kv": float(v),
            }
            for j, a, ad, p, v in zip(
                sm.joint_ids, sm.actuator_ids, sm.added, sm.kp, sm.kv, strict=True
            )
        ],
        "wall_time_s": time.perf_counter() - t_wall,
    }
    return Simulation(
        status=status,
        joint_names=tuple(scene.joint_names),
        t=t,
        qpos=rec["qpos"],
        qvel=rec["qvel"],
        ctrl=rec["ctrl"],
        force=rec["force"],
        qpos_ref=q_ref[:end],
        qvel_ref=qd_ref[:end],
        qpos_full=full[:end],
        hold_error_deg=math.degrees(hold_err),
        info=info,
    )


_STOPS = (SimStatus.CONTACT, SimStatus.TRACKING_ERROR, SimStatus.UNSTABLE)


def _pairs(model: mujoco.MjModel, d: mujoco.MjData, ids: Sequence[int]) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for i in ids:
        g1, g2 = (int(g) for g in d.contact.geom[i])
        pair = (_geom(model, g1), _geom(model, g2))
        if pair not in out:
            out.append(pair)
    return out


def _geom(model: mujoco.MjModel, g: int) -> str:
    name = model.geom(g).name
    if name:
        return str(name)
    return f"{model.body(int(model.geom_bodyid[g])).name or 'world'}/geom{g}"


# -- the trajectory file ----------------------------------------------------------------------


def npz_path_for(json_path: str | os.PathLike[str]) -> Path:
    """``<stem>.sim.npz`` beside a result JSON."""
    p = Path(json_path)
    return p.with_name(p.stem + ".sim.npz")


def check_simulation_output(path: str | os.PathLike[str]) -> None:
    """Raise InvalidOption unless ``path`` is free or a trajectory file hdplan wrote."""
    p = Path(path)
    if p.is_dir():
        raise InvalidOption(f"{p} is a folder; the trajectory file cannot be written there")
    if not p.exists() and not p.is_symlink():
        return
    if not p.is_file():
        raise InvalidOption(f"{p} exists and is not a regular file; refusing to replace it")
    if _sim_format(p) != SIM_FORMAT:
        raise InvalidOption(
            f"{p} exists and was not written by hdplan's simulation; refusing to replace "
            "it: move it away or write the result elsewhere (--json=PATH)"
        )


def _sim_format(p: Path) -> str | None:
    try:
        with zipfile.ZipFile(p) as z, z.open("format.npy") as f:
            return str(np.load(io.BytesIO(f.read()), allow_pickle=False))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def write_simulation_npz(path: str | os.PathLike[str], sim: Simulation) -> Path:
    """Write the trajectory file atomically (never over a file hdplan did not make).

    Arrays: ``t`` (T,) [s]; ``qpos``, ``qvel`` (T, m) the planned joints [rad, rad/s];
    ``ctrl``, ``force`` (T, m) their actuators' inputs and forces; ``qpos_ref``,
    ``qvel_ref`` (T, m) the reference; ``qpos_full`` (T, nq); ``joint_names`` (m,);
    ``format`` ("hdplan-sim/1"); ``info`` (the JSON summary, as a string).
    """
    p = Path(path)
    check_simulation_output(p)
    with atomic_output(p) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f, format=np.array(SIM_FORMAT), t=sim.t, qpos=sim.qpos, qvel=sim.qvel,
            ctrl=sim.ctrl, force=sim.force, qpos_ref=sim.qpos_ref, qvel_ref=sim.qvel_ref,
            qpos_full=sim.qpos_full, joint_names=np.array(sim.joint_names),
            info=np.array(json.dumps(sim.info)),
        )  # fmt: skip
    return p


def load_simulation_npz(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The arrays of a trajectory file (:func:`write_simulation_npz`).

    Raises:
      InvalidOption: Missing, or not a file hdplan's simulation wrote.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidOption(
            f"no simulated trajectory at {p}: simulate first ('hdplan simulate RESULT.json')"
        )
    if _sim_format(p) != SIM_FORMAT:
        raise InvalidOption(f"{p} is not a trajectory file written by hdplan's simulation")
    with np.load(p, allow_pickle=False) as z:
        out: dict[str, Any] = {k: z[k] for k in z.files}
    out["info"] = json.loads(str(out["info"]))
    return out


# -- pictures and replays -------------------------------------------------------------------


def frame_rows(qpos_full: FloatArray, t: FloatArray, fps: float) -> tuple[FloatArray, FloatArray]:
    """(F,) frame times 0, 1/fps, ... (real time; the record's end included) and the
    (F, nq) rows of a record at them."""
    if len(t) == 0:
        raise InvalidOption("the simulation recorded nothing to render")
    end = float(t[-1])
    times = np.arange(math.floor(end * fps + 1e-9) + 1) / fps
    if end - times[-1] > 1e-9:
        times = np.append(times, end)
    idx = np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)
    return times, np.asarray(qpos_full[idx], dtype=np.float64)


def playback_from_npz(data: dict[str, Any], *, fps: float = 60.0, dwell: float = 1.0) -> Any:
    """The viewer's :class:`hdplan.motion.playback.Playback` of a recorded rollout, at fps."""
    from hdplan.motion.playback import Playback

    t = np.asarray(data["t"], dtype=np.float64)
    times, rows = frame_rows(np.asarray(data["qpos_full"]), t, fps)
    return Playback(times=times, qpos=rows, dwell=dwell)


def plot_simulation(data: dict[str, Any], path: str | os.PathLike[str], *, title: str = "") -> Path:
    """Joint angles, velocities and tracking error against time (PNG/SVG/PDF), atomically.

    Args:
      data: A record: :func:`load_simulation_npz`'s dict or :func:`record_dict`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(data["t"])
    q = np.degrees(np.asarray(data["qpos"]))
    qr = np.degrees(np.asarray(data["qpos_ref"]))
    v = np.degrees(np.asarray(data["qvel"]))
    names = [str(n) for n in data["joint_names"]]
    info = data["info"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    for j, n in enumerate(names):
        (line,) = axes[0].plot(t, q[:, j], lw=1.2, label=n)
        axes[0].plot(t, qr[:, j], lw=0.8, ls="--", color=line.get_color())
        axes[1].plot(t, v[:, j], lw=1.0, color=line.get_color())
        axes[2].plot(t, np.abs(q[:, j] - qr[:, j]), lw=1.0, color=line.get_color())
    vmax = float(info["vmax_deg_s"])
    for s in (-1, 1):
        axes[1].axhline(s * vmax, color="0.4", lw=0.8, ls=":")
    axes[0].set_ylabel("joint angle [deg]\n(dashed: reference)")
    axes[1].set_ylabel("velocity [deg/s]\n(dotted: limit)")
    axes[2].set_ylabel("tracking error [deg]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize=8)
    head = f"{title}: " if title else ""
    axes[0].set_title(
        f"{head}{info['status']}, {info['duration_s']:.2f} s, max error "
        f"{info['max_tracking_error_deg']:.3f} deg (vmax {vmax:g} deg/s, amax "
        f"{float(info['amax_deg_s2']):g} deg/s^2)",
        fontsize=9,
    )
    p = Path(path)
    with atomic_output(p) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return p


def record_dict(sim: Simulation) -> dict[str, Any]:
    """The record as :func:`load_simulation_npz` returns it."""
    return {
        "t": sim.t, "qpos": sim.qpos, "qvel": sim.qvel, "ctrl": sim.ctrl, "force": sim.force,
        "qpos_ref": sim.qpos_ref, "qvel_ref": sim.qvel_ref, "qpos_full": sim.qpos_full,
        "joint_names": np.array(sim.joint_names), "info": sim.info,
    }  # fmt: skip


def record_simulation(
    target: SceneTarget,
    sim: Simulation,
    *,
    json_path: str | os.PathLike[str],
    doc: dict[str, Any],
) -> list[Path]:
    """Write ``<stem>.sim.npz`` beside the result JSON, then the JSON with its
    ``simulation`` object (both atomically); return the files written."""
    from hdplan.render.document import write_json

    npz = npz_path_for(json_path)
    info = {**sim.to_dict(), "trajectory_file": npz.name}
    written = [write_simulation_npz(npz, dataclasses.replace(sim, info=info))]
    doc["simulation"] = info
    written.append(write_json(json_path, doc))
    return written


def render_simulation(
    target: SceneTarget,
    sim: Simulation,
    *,
    video: str | os.PathLike[str] | None = None,
    plot: str | os.PathLike[str] | None = None,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    camera: Any = None,
    quality: bool | None = None,
    gl: str | None = None,
) -> list[Path]:
    """The rollout's video (real time at ``fps``) and its time plot; the files written."""
    written: list[Path] = []
    if video is not None:
        import hdplan.render as hr

        _, rows = frame_rows(sim.qpos_full, sim.t, fps)
        written.append(
            hr.render_motion_video(
                target.scene.model, rows, video, fps=fps, width=width, height=height,
                camera=camera, quality=quality, backend=gl,
            )
        )  # fmt: skip
    if plot is not None:
        written.append(plot_simulation(record_dict(sim), plot, title=target.name))
    return written


def plot_path_for(video: str | os.PathLike[str]) -> Path:
    """The time plot beside a video: ``<video stem>_plot.png``."""
    p = Path(video)
    return p.with_name(p.stem + "_plot.png")


def simulation_columns(target: SceneTarget, *, vmax_deg_s: float, amax_deg_s2: float) -> Any:
    """``compare``'s execution-time columns for a result: ``T_motion_s``, the simulated
    time of the robot's whole motion (the physical counterpart of S), and
    ``T_path_s``, of its shortcut path (None where there is none or it fails)."""

    def columns(result: PlanResult) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, show in (("T_motion_s", "motion"), ("T_path_s", "path")):
            cells = result.motion if show == "motion" else result.path
            if not cells:
                out[key] = None
                continue
            sim = simulate(target, result, show=show, vmax_deg_s=vmax_deg_s,
                           amax_deg_s2=amax_deg_s2)  # fmt: skip
            out[key] = round(sim.info["duration_s"], 3) if sim.success else None
        return out

    return columns
