"""The plant: the private copy of a scene that :mod:`hdplan.motion.simulate` runs.

The scene's own actuators drive its joints; a hinge without an actuator gets a
position servo on the copy (through ``MjSpec``) with gains from its own inertia
(kp = M_jj w^2, kv = 2 zeta M_jj w, w = 2 pi :data:`SERVO_HZ`, zeta =
:data:`SERVO_DAMPING`), and each joint's actuator is checked to be one whose force
the feed-forward can set (gain and affine bias). :func:`sim_model` builds it once
per target, with the actuators' torque limits.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.errors import SceneError
from hdplan.targets import SceneTarget

__all__ = [
    "SERVO_DAMPING",
    "SERVO_HZ",
    "SimModel",
    "model_copy",
    "sim_model",
    "torque_limits",
]

FloatArray = npt.NDArray[np.float64]

#: Added servos: natural frequency [Hz] and damping ratio of each joint's loop.
SERVO_HZ = 8.0
SERVO_DAMPING = 1.0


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
        model = model_copy(base)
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


def model_copy(model: mujoco.MjModel) -> mujoco.MjModel:
    """A deep copy of a model (the caller's is never changed)."""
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


def torque_limits(sm: SimModel) -> tuple[FloatArray, tuple[str, ...]]:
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
