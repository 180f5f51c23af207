"""A scene's collision facts as one value: the model whose contacts mean "collides".

A :class:`CollisionModel` holds what every collision check needs and nothing of the
grid: the private copy of the model with hdplan's margin, the planning joints' ids
and qpos addresses, the hold pose, and one MjData on which it checks. Its checks
take configurations [rad] that the caller has checked already ((m,) or (n, m)
float64 inside the ranges): :class:`hdplan.Scene` checks them at its door and hands
over; the certificate (:mod:`hdplan.mujoco.certify`) and the compiled checker
(:mod:`hdplan.mujoco.native`) read the same facts from it.

What counts as a collision
--------------------------
A configuration collides when MuJoCo's collision detection (``mj_collision``, after
``mj_kinematics`` has placed the geoms) reports at least one contact, after its own
filtering: contype/conaffinity, ``<exclude>`` pairs, geoms of the same weld body
(both welded to the world, say), and the parent filter (``filterparent``), which
skips a weld body and its weld parent's weld body, unless one of them is the world:
a link mounted on a base that is welded to the world collides with the base unless
an ``<exclude>`` says otherwise (:meth:`hdplan.Scene.check_free` suggests it). Contacts are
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

A CollisionModel owns MuJoCo state and is not thread-safe.
"""

from __future__ import annotations

import copy

import mujoco
import mujoco.batch
import numpy as np
import numpy.typing as npt

from hdplan.batching import BATCH_SIZE, BATCH_THRESHOLD, MIN_BATCH, usable_cpus
from hdplan.errors import SceneError
from hdplan.mujoco.mjb import model_bytes_without_paths

__all__ = ["CollisionModel"]

RealArray = npt.NDArray[np.float64]


class CollisionModel:
    """What "the arm collides at q" means for one scene, and the checks that answer it.

    Args:
      model: The scene's compiled model. It is not modified: the checks run on a
        private copy with the margin applied (see the module docstring).
      name: The scene's name (messages, cache file names).
      where: The scene as messages name it (``"scene 'arm' (path)"``).
      joint_ids: (m,) the planning joints' ids in the model.
      joint_names: (m,) their names.
      ranges: (m, 2) float, their ranges [rad] (:meth:`touching_everywhere` samples them).
      hold_key: The hold keyframe's id, or -1 for qpos0.
      hold_qpos: (nq,) float, the full qpos every configuration starts from.
      margin: Clearance margin [m] >= 0, checked by the caller.

    Attributes:
      model: The private collision model (margins applied); read only.
      name, joint_ids, joint_names, ranges, hold_key, hold_qpos, margin: As given.
      qpos_adr: (m,) the planning joints' addresses in qpos.

    Raises:
      SceneError: The model disables contacts, so nothing could collide.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        name: str,
        where: str,
        joint_ids: npt.NDArray[np.intp],
        joint_names: tuple[str, ...],
        ranges: RealArray,
        hold_key: int,
        hold_qpos: RealArray,
        margin: float,
    ) -> None:
        self.name = name
        self.joint_ids = joint_ids
        self.joint_names = joint_names
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in joint_ids], dtype=np.intp)
        self.ranges = ranges
        self.hold_key = hold_key
        self.hold_qpos = hold_qpos
        self.margin = margin
        self.model = _collision_copy(model, margin, where)
        self._data = mujoco.MjData(self.model)
        # Every check starts from the hold pose; only the planning joints change.
        if hold_key >= 0:
            mujoco.mj_resetDataKeyframe(self.model, self._data, hold_key)
        else:
            mujoco.mj_resetData(self.model, self._data)
        self._batch: mujoco.batch.Batch | None = None
        self._batch_qpos: RealArray | None = None
        self._batch_ncon: npt.NDArray[np.int32] | None = None
        self._batch_ids = np.arange(BATCH_SIZE, dtype=np.int32)

    @property
    def ndim(self) -> int:
        """Number of planning joints m."""
        return len(self.joint_names)

    @property
    def collision_model(self) -> mujoco.MjModel:
        """:attr:`model`, under the name :class:`hdplan.Scene` gives it (the certificate
        and the compiled checker read it so, from a scene or from this value)."""
        return self.model

    # -- checks (configurations the caller has checked) ------------------------------

    def collides(self, q: RealArray) -> bool:
        """Whether the arm collides at q, (m,) float64 [rad]."""
        m, d = self.model, self._data
        d.qpos[self.qpos_adr] = q
        # A collision check needs only the geoms' poses (mj_kinematics) and the
        # contacts between them (mj_collision): no dynamics, no constraints.
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        return bool(d.ncon > 0)

    def in_collision_unchecked(self, q: RealArray) -> npt.NDArray[np.bool_]:
        """Whether the arm collides at each of n configurations, (n, m) float64 [rad]
        that the caller has checked (:meth:`hdplan.Scene.in_collision_many` checks its
        input and comes here; so does :meth:`hdplan.MujocoWorld.is_obs_unchecked`).

        More than :data:`hdplan.batching.BATCH_THRESHOLD` configurations are
        classified with ``mujoco.batch.Batch`` on all cores; fewer in a plain loop.

        Returns:
          (n,) bool, True where it collides.
        """
        n = len(q)
        out = np.empty(n, dtype=bool)
        if n <= BATCH_THRESHOLD:
            collides = self.collides
            for i in range(n):
                out[i] = collides(q[i])
            return out
        batch, qpos, ncon = self._batch_arrays(n)
        size = len(qpos)
        for lo in range(0, n, size):
            hi = min(n, lo + size)
            k = hi - lo
            qpos[:k] = self.hold_qpos
            qpos[:k, self.qpos_adr] = q[lo:hi]
            # Stage POS is the batch's cheapest stage that runs mj_collision (it also
            # computes what the position stage needs for dynamics, which is cheap next
            # to collision for a few bodies); ncon is counted after MuJoCo's filtering.
            batch.forward(
                ids=None if k == size else self._batch_ids[:k],
                stage=mujoco.mjtStage.mjSTAGE_POS,
            )
            out[lo:hi] = ncon[:k] > 0
        return out

    def colliding_geoms(self, q: RealArray) -> list[tuple[str, str]]:
        """The pairs of geoms in contact at a configuration.

        Args:
          q: (m,) float64 [rad], checked by the caller.

        Returns:
          (geom1, geom2) names, one pair per contact (unnamed geoms as
          ``"<body>/geom<id>"``); empty when the configuration is free.
        """
        self.collides(q)
        d = self._data
        pairs = []
        for g1, g2 in d.contact.geom[: d.ncon]:
            pair = (self.geom_name(int(g1)), self.geom_name(int(g2)))
            if pair not in pairs:
                pairs.append(pair)
        return pairs

    def contacts(self, q: RealArray) -> list[tuple[str, str, float]]:
        """Every contact at a configuration: (geom1, geom2, distance [m]), distance < 0
        when they penetrate (< margin counts as a collision).

        Args:
          q: (m,) float64 [rad], checked by the caller.
        """
        self.collides(q)
        d = self._data
        return [
            (self.geom_name(int(g1)), self.geom_name(int(g2)), float(dist))
            for (g1, g2), dist in zip(d.contact.geom[: d.ncon], d.contact.dist[: d.ncon],
                                      strict=True)
        ]  # fmt: skip

    def always_colliding(self, q: RealArray) -> list[tuple[int, int]]:
        """The geom pairs in contact at q that are in contact at every configuration
        tried (:meth:`touching_everywhere`), one per body pair."""
        self.collides(q)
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
        self.collides(q)
        return out

    def touching_everywhere(self, geom1: int, geom2: int, *, samples: int = 32) -> bool:
        """Whether two geoms are within the margin (touching) at every configuration
        tried: the hold pose and ``samples`` seeded ones over the planning joints'
        ranges. Such a pair (a link and the body it is mounted on) is never collision
        free and can never be certified apart: it wants an ``<exclude>``."""
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[:] = self.hold_qpos
        rng = np.random.default_rng(0)
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        rows = [self.hold_qpos[self.qpos_adr], *rng.uniform(lo, hi, size=(samples, len(lo)))]
        reach = self.margin + 1e-6
        for q in rows:
            d.qpos[self.qpos_adr] = q
            mujoco.mj_kinematics(m, d)
            if mujoco.mj_geomDistance(m, d, geom1, geom2, reach + 1.0, None) > reach:
                return False
        return True

    def keyframe_collides(self, key: int) -> bool:
        """Whether keyframe ``key``'s own full pose (every joint at its values) collides."""
        d = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, d, key)
        mujoco.mj_kinematics(self.model, d)  # poses, then contacts only
        mujoco.mj_collision(self.model, d)
        return bool(d.ncon > 0)

    # -- names ---------------------------------------------------------------------------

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

    def filter_note(self, g1: int, g2: int) -> str:
        """Why MuJoCo's parent-child filter lets two geoms' bodies collide."""
        m = self.model
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        w1, w2 = int(m.body_weldid[b1]), int(m.body_weldid[b2])
        if 0 in (w1, w2):
            welded = self.model.body(b1 if w1 == 0 else b2).name or "world"
            return (
                f"{welded!r} is welded to the world, and the filter exempts the world, so its "
                "children collide with it"
            )
        return "the filter compares weld parents, and these bodies are not weld parent and child"

    # -- the model's bytes and copies ----------------------------------------------------

    def model_bytes(self) -> bytes:
        """The collision model as MJB bytes, its asset paths left out
        (:func:`hdplan.mujoco.mjb.model_bytes_without_paths`; see
        :meth:`hdplan.Scene.collision_model_bytes`)."""
        return model_bytes_without_paths(self.model)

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
            batch = mujoco.batch.Batch(self.model, size, nthread=usable_cpus())
            self._batch_qpos = batch.bind("qpos")
            self._batch_ncon = batch.bind("ncon")
            # The hold pose: qpos, and mocap bodies, from the keyframe (or defaults).
            batch.reset(keyframe=self.hold_key, stage=mujoco.mjtStage.mjSTAGE_NONE)
            self._batch = batch
        assert self._batch_qpos is not None and self._batch_ncon is not None
        return self._batch, self._batch_qpos, self._batch_ncon


def _collision_copy(model: mujoco.MjModel, margin: float, where: str) -> mujoco.MjModel:
    """A private copy of the model whose contacts mean exactly "collides"."""
    m = model
    if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT:
        raise SceneError(
            f'{where} disables contacts (<option><flag contact="disable"/>), '
            "so nothing can collide; remove that flag"
        )
    c = copy.copy(m)  # MjModel copies are deep: the caller's model is untouched
    c.geom_margin[:] = margin
    c.geom_gap[:] = 0.0
    c.pair_margin[:] = margin
    c.pair_gap[:] = 0.0
    # mj_collision does nothing while constraints are disabled.
    c.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    return c
