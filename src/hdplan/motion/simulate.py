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
import math
import time
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption
from hdplan.motion.plant import (
    SERVO_DAMPING,
    SERVO_HZ,
    SimModel,
    model_copy,
    sim_model,
    torque_limits,
)
from hdplan.motion.record import (
    SIM_FORMAT,
    SimStatus,
    Simulation,
    check_simulation_output,
    frame_rows,
    load_simulation_npz,
    npz_path_for,
    playback_from_npz,
    plot_path_for,
    plot_simulation,
    record_dict,
    record_simulation,
    render_simulation,
    write_simulation_npz,
)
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
    "SERVO_DAMPING",
    "SERVO_HZ",
    "SETTLE_S",
    "SIM_FORMAT",
    "SimModel",
    "SimStatus",
    "Simulation",
    "check_simulation_output",
    "execute",
    "frame_rows",
    "limits_for",
    "load_simulation_npz",
    "npz_path_for",
    "playback_from_npz",
    "plot_path_for",
    "plot_simulation",
    "record_dict",
    "record_simulation",
    "render_simulation",
    "sim_model",
    "sim_path",
    "simulate",
    "simulation_columns",
    "write_simulation_npz",
]

FloatArray = npt.NDArray[np.float64]

#: Stop when a joint is farther than this from its reference [deg].
DEFAULT_TRACKING_TOL_DEG = 5.0
#: The end must be reached within this [deg] after settling.
GOAL_TOL_DEG = 1.0
#: Time held at the end of the trajectory before the goal is checked [s].
SETTLE_S = 0.3


# -- the model that runs -----------------------------------------------------------------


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
    torque, src = torque_limits(sm)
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
    m = model_copy(sm.model)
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
    torque, _ = torque_limits(sm)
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


# -- pictures and replays -------------------------------------------------------------------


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
