"""Certified cells: Free only if the arm is collision free at EVERY configuration in the cell.

The centre mode (``cells="centre"``) calls a cell Free when the arm is collision free
at the cell's centre. The certified mode (``cells="certified"``) follows the paper's
definition, section 2: a cell is Free if and only if it does not intersect a
configuration-space obstacle. It decides that with collision checks at the centre,
each geom pair held apart by a sound bound on how far the two geoms can move
relative to each other while the configuration stays in the closed cell; a cell
that fails is split into its 2^m children, down to a depth (``certify_depth``).

Refinement
----------
A cell whose centre is collision free but whose certificate fails may still be
whole-cell Free: the bound is loose for wide cells. With ``depth`` K > 0 it is split
into its 2^m children (half the width on every axis; their closed union is the
closed cell), each classified the same way; a child that fails is split again,
down to K levels below the cell. The cell is Free if and only if every leaf
certifies; a child whose centre collides makes it Obs at once. The children of all
the cells that fail in one call are classified together (one batch per level); the
certifier counts them (:attr:`Certifier.extra_checks`).

How MuJoCo checks it
--------------------
MuJoCo reports a contact for a geom pair whose distance is below the pair's
margin, the larger of the two geoms' ``geom_margin`` (or a ``<pair>``'s own
margin). The certificate takes three passes, each over many cells at once:

1. the centre model at the centres (``mujoco.batch``, or a plain loop for few
   cells, with the same models and the same arithmetic, hence the same answers):
   the centre classification (Obs stays Obs), and the kinematics (geom frames, joint
   anchors and axes) that the bounds need;
2. arm against obstacles: a copy in which moving geoms get margin ``D_g + m`` and
   the others m, and in which contype/conaffinity are rewritten so that exactly the
   pairs of one moving and one still geom that the model would test are tested (the
   moving geoms' bits in the low 16, the still geoms' in the high 16, crosswise);
   ``<pair>`` elements get their pair's threshold. Where the model's bits do not
   fit in 16, moving pairs stay in this pass with the larger of the two margins (only
   more cautious);
3. arm against arm: for each pair of moving geoms that MuJoCo would test (the same
   filters as ``mj_collision``: contype/conaffinity, weld bodies, parent filter,
   ``<exclude>``) and that some planning joint moves relative to each other,
   ``mujoco.mj_geomDistance`` with ``distmax`` = the pair's threshold, on the
   centre's geom frames from pass 1 (a loop over one MjData: MuJoCo's own
   narrow-phase colliders; pairs whose bounding spheres are farther apart than the
   threshold are skipped first).

Pass 2 clears MuJoCo's margin override and disables the mid-phase (whose per-body
bounding margins are compile-time constants that per-cell geom margins would leave
stale); pass 2 runs only on cells pass 1 found Free, pass 3 only on cells pass 2
found Free.

The same passes run compiled, cell by cell (:mod:`hdplan.mujoco.certkernel`;
:attr:`Certifier.compiled`), with the same answers and counts. The bound itself is
:mod:`hdplan.mujoco.bound`; the pair filter and refusals, :mod:`hdplan.mujoco.pairs`.

The answer is as exact as MuJoCo's colliders (their distance tolerance is ~1e-6 m
or better for the shipped primitives); scripts/check_certified.py samples
configurations inside certified-Free cells densely and finds none that collides.
"""

from __future__ import annotations

import copy
import time
from typing import TYPE_CHECKING

import mujoco
import mujoco.batch
import numpy as np
import numpy.typing as npt

from hdplan.batching import usable_cpus
from hdplan.errors import SceneError, TimeLimitReached
from hdplan.mujoco import certkernel
from hdplan.mujoco.bound import CellBound, cell_levels, child_signs, sum_over_joints, worst_work
from hdplan.mujoco.cellmode import check_certify_depth  # the options, without MuJoCo
from hdplan.mujoco.pairs import (
    BITMASK,
    EXCLUDED,
    PARENT,
    SAME_BODY,
    TESTED,
    Blocking,
    exclude_hint,
    pair_filter,
    tested_pairs,
)

if TYPE_CHECKING:
    from hdplan.mujoco.collision import CollisionModel

__all__ = [
    "BITMASK",
    "EXCLUDED",
    "PARENT",
    "SAME_BODY",
    "TESTED",
    "WORK_PER_CALL",
    "Blocking",
    "CellBound",
    "Certifier",
    "exclude_hint",
    "pair_filter",
    "tested_pairs",
]

RealArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

#: Certificates one compiled call may take at most in the worst case (every child of
#: every cell classified), so that a deadline is looked at every few tens of ms.
WORK_PER_CALL = 4096


class Certifier:
    """Centre and certified classification of cells of one scene (see the module doc).

    Build it with :meth:`hdplan.Scene.certifier`. It owns its MuJoCo state (models,
    data, batches) and is not thread-safe.

    Attributes:
      pair_geoms: (P, 2) the arm-against-arm pairs of pass 3 (geom ids): pairs MuJoCo
        tests that some planning joint moves relative to each other.
      checks: Cell centres classified (children of refined cells included).
      extra_checks: Of those, the children that refinement classified.
      computed: Certificates computed: :attr:`checks` on the Python passes; fewer on
        the compiled ones, which stop a refined cell at its first child that decides
        it (the counts above are the Python passes' all the same).
      compiled: Whether :meth:`classify` runs the compiled certificate
        (:mod:`hdplan.mujoco.certkernel`; True where MuJoCo's library is found) or
        the Python passes over arrays (False: the reference it is tested against).
        Both give the same answers and counts.

    Raises:
      SceneError: A moving geom is a plane or height field (no bounding radius), or
        the model has flexes.
    """

    def __init__(
        self, scene: CollisionModel, *, batch_size: int, batch_threshold: int, core: str = "hull"
    ) -> None:
        self.scene = scene
        base = scene.collision_model
        self.batch_size = batch_size
        self.batch_threshold = batch_threshold
        self.bound = CellBound(base, scene.joint_ids, core=core)
        if base.nflex:
            raise SceneError(f"certified cells do not support flexes ({scene.name!r} has some)")
        unbounded = [
            g
            for g in np.flatnonzero(self.bound.moving)
            if int(base.geom_type[g])
            in (int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD))
        ]
        if unbounded:
            names = ", ".join(repr(base.geom(int(g)).name or f"geom{g}") for g in unbounded)
            raise SceneError(
                f"certified cells need a bounding radius for every moving geom; {names} "
                "is a plane or height field on a moving body: make it a box"
            )
        self.margin = scene.margin
        self.checks = 0
        self.extra_checks = 0
        # pass 3: the moving pairs MuJoCo tests, with a joint between them
        moving = self.bound.geoms
        pairs = [(int(a), int(b)) for a in moving for b in tested_pairs(base, int(a), moving)
                 if a < b]  # fmt: skip
        g1 = np.array([p[0] for p in pairs], dtype=np.intp)
        g2 = np.array([p[1] for p in pairs], dtype=np.intp)
        rel1, rel2 = self.bound.relative(g1, g2)
        keep = (rel1 | rel2).any(axis=1)
        self.pair_geoms = np.stack([g1[keep], g2[keep]], axis=1).reshape(-1, 2)
        self._rel = (rel1[keep], rel2[keep])
        self._has_self_pairs = bool(len(self.pair_geoms))
        self._rbound = np.asarray(base.geom_rbound, dtype=np.float64)
        # explicit <pair> elements: their own thresholds, in pass 2
        self._user_pairs = (np.asarray(base.pair_geom1, dtype=np.intp),
                            np.asarray(base.pair_geom2, dtype=np.intp))  # fmt: skip
        self._user_rel = self.bound.relative(*self._user_pairs)
        inflated, self.split_bits = self._arm_against_obstacles(base)
        self.models: list[mujoco.MjModel] = [base, inflated]
        self._datas = [mujoco.MjData(m) for m in self.models]
        self._scratch = mujoco.MjData(base)  # pass 3's geom frames
        self._batches: list[mujoco.batch.Batch] | None = None
        # The compiled certificate (hdplan.mujoco.certkernel), made on first use.
        self.compiled = certkernel.available()
        self._kernel: certkernel.Kernel | None = None
        self._kernel_data: mujoco.MjData | None = None
        self._levels: dict[tuple[bytes, int], tuple[RealArray, RealArray, RealArray, int]] = {}
        self.computed = 0
        self._depth_ok = -1  # the last depth checked

    # -- models ----------------------------------------------------------------------

    def _arm_against_obstacles(self, base: mujoco.MjModel) -> tuple[mujoco.MjModel, bool]:
        """Pass 2's model, and whether moving pairs were taken out of it (see module doc)."""
        c = copy.copy(base)
        c.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)
        # The mid-phase prunes with per-body margins fixed at compile time; with
        # per-cell geom margins it could prune a pair that is within its margin.
        c.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
        c.geom_gap[:] = 0.0
        c.pair_gap[:] = 0.0
        ct = np.asarray(base.geom_contype, dtype=np.int64)
        ca = np.asarray(base.geom_conaffinity, dtype=np.int64)
        low = 1 << 16
        if (ct < 0).any() or (ca < 0).any() or (ct >= low).any() or (ca >= low).any():
            return c, False
        mv = self.bound.moving
        # moving: type low, affinity high; still: type high, affinity low. Then a
        # moving-still pair meets exactly when it did, two moving (or two still) never.
        c.geom_contype[:] = np.where(mv, ct, ct << 16).astype(np.int32)
        c.geom_conaffinity[:] = np.where(mv, ca << 16, ca).astype(np.int32)
        return c, True

    def margins(self, part: RealArray) -> tuple[RealArray, RealArray]:
        """Pass 2's per-cell geom and pair margins from :meth:`CellBound.contributions`.

        Returns:
          (n, ngeom) geom margins: D_g + m for moving geoms, m for the others; and
          (n, npair) the explicit pairs' thresholds D_{1|2} + D_{2|1} + m [m].
        """
        n = part.shape[0]
        geom = np.full((n, self.scene.collision_model.ngeom), self.margin)
        geom[:, self.bound.geoms] += sum_over_joints(part[:, :, :-1])
        g1, g2 = self._user_pairs
        pair = self.bound.pair_thresholds(part, g1, g2, *self._user_rel, self.margin)
        return geom, pair

    def self_thresholds(self, part: RealArray) -> RealArray:
        """Pass 3's thresholds, (n, P) [m]: D_{1|2} + D_{2|1} + m for each moving pair."""
        g = self.pair_geoms
        return self.bound.pair_thresholds(part, g[:, 0], g[:, 1], *self._rel, self.margin)

    # -- classification ----------------------------------------------------------------

    def classify(
        self,
        q_rad: npt.ArrayLike,
        half_width_rad: npt.ArrayLike,
        *,
        depth: int = 0,
        deadline: float | None = None,
        compiled: bool | None = None,
    ) -> tuple[BoolArray, BoolArray]:
        """Centre and certified classification of cells given by their centres.

        Args:
          q_rad: (n, m) float, the cells' centres [rad].
          half_width_rad: (m,) float, half a cell's width per planning joint [rad].
          depth: Refinement depth K >= 0: a cell that fails is split into its 2^m
            children, recursively, K levels down (module doc, "Refinement").
          deadline: A ``time.perf_counter()`` value: stop when it passes (looked at
            every :data:`WORK_PER_CALL` certificates or so, and after each batch).
          compiled: False: the Python passes for this call (same answers); None: as
            :attr:`compiled` says.

        Returns:
          (centre_obs, certified_obs): (n,) bool each; certified_obs >= centre_obs.

        Raises:
          TimeLimitReached: The deadline passed before every cell was classified (the
            cells classified so far are counted in :attr:`checks`).
        """
        q = np.asarray(q_rad, dtype=np.float64)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        m = self.scene.ndim
        if q.ndim != 2 or q.shape[1] != m:
            raise ValueError(f"q_rad must be (n, {m}) float, got shape {q.shape}")
        if hw.shape != (m,) or not (hw >= 0).all():
            raise ValueError(f"half_width_rad must be ({m},) float >= 0")
        if type(depth) is not int or depth != self._depth_ok:
            depth = check_certify_depth(depth, m)
            self._depth_ok = depth
        use = self.compiled and compiled is not False
        if use and (depth == 0 or worst_work(m, depth) <= WORK_PER_CALL):
            return self._classify_compiled(q, hw, depth, deadline)
        centre, cert = self._classify_flat(q, hw, deadline, use)
        if depth == 0:
            return centre, cert
        return centre, self._refine(q, hw, centre, cert, depth, deadline, use)

    def _refine(
        self,
        q: RealArray,
        hw: RealArray,
        centre: BoolArray,
        cert: BoolArray,
        depth: int,
        deadline: float | None,
        compiled: bool,
    ) -> BoolArray:
        """Certified classification after refinement (module doc, "Refinement")."""
        m = q.shape[1]
        out = cert.copy()
        signs = child_signs(m)
        owner = np.flatnonzero(cert & ~centre)  # each pending piece's cell
        pieces = q[owner]
        h = hw
        for _ in range(depth):
            if not len(owner):
                break
            h = h / 2
            kids = (pieces[:, None, :] + signs[None] * h).reshape(-1, m)
            kid_owner = np.repeat(owner, len(signs))
            self.extra_checks += len(kids)
            k_centre, k_cert = self._classify_flat(kids, h, deadline, compiled)
            live = np.unique(kid_owner)
            dead = np.unique(kid_owner[k_centre])  # a collision in the cell: Obs
            keep = k_cert & ~k_centre & ~np.isin(kid_owner, dead)
            owner, pieces = kid_owner[keep], kids[keep]
            done = np.setdiff1d(live, np.concatenate([dead, np.unique(owner)]))
            out[done] = False  # every leaf certified
        return out

    def _classify_flat(
        self, q: RealArray, hw: RealArray, deadline: float | None, compiled: bool
    ) -> tuple[BoolArray, BoolArray]:
        n = len(q)
        if compiled:
            return self._classify_compiled(q, hw, 0, deadline)
        self.checks += n
        self.computed += n
        if n <= self.batch_threshold:
            return self._classify_loop(q, hw)
        centre = np.empty(n, dtype=bool)
        cert = np.empty(n, dtype=bool)
        for lo in range(0, n, self.batch_size):
            hi = min(n, lo + self.batch_size)
            centre[lo:hi], cert[lo:hi] = self._classify_chunk(q[lo:hi], hw)
            _check_deadline(deadline, hi, n)
        return centre, cert

    # -- the compiled certificate (hdplan.mujoco.certkernel) ---------------------------

    @staticmethod
    def kernel_loaded() -> bool:
        """Whether this process has the compiled certificate loaded already (else a first
        call reads it from numba's disk cache, 0.1-0.3 s, or compiles it, 7-15 s)."""
        return bool(certkernel.classify_cells.signatures)

    def _classify_compiled(
        self, q: RealArray, hw: RealArray, depth: int, deadline: float | None
    ) -> tuple[BoolArray, BoolArray]:
        """:meth:`classify` cell by cell in compiled code, the same answers and counts
        (:mod:`hdplan.mujoco.certkernel`), in calls of at most :data:`WORK_PER_CALL`
        certificates each in the worst case, the deadline looked at after each."""
        n = len(q)
        kernel = self._kernel or self._compiled_kernel()
        q = np.ascontiguousarray(q)
        key = (hw.tobytes(), depth)
        levels = self._levels.get(key)
        if levels is None:
            levels = cell_levels(hw, depth, WORK_PER_CALL)
            if len(self._levels) > 64:
                self._levels.clear()
            self._levels[key] = levels
        chords, halves, signs, step = levels
        out = np.empty((2, n), dtype=bool)  # centre, cert
        centre, cert = out[0], out[1]
        counts = np.zeros(2, dtype=np.int64)
        try:
            if n <= step:  # a sensor's few cells: one call
                certkernel.classify_cells(kernel, q, chords, halves, signs, depth, centre, cert,
                                          counts)  # fmt: skip
                self.checks += n
            else:
                for lo in range(0, n, step):
                    hi = min(n, lo + step)
                    certkernel.classify_cells(kernel, q[lo:hi], chords, halves, signs, depth,
                                              centre[lo:hi], cert[lo:hi], counts)  # fmt: skip
                    self.checks += hi - lo
                    _check_deadline(deadline, hi, n)
        finally:
            self.checks += int(counts[0])
            self.extra_checks += int(counts[0])
            self.computed += int(counts[1])
        return centre, cert

    def _compiled_kernel(self) -> certkernel.Kernel:
        if self._kernel is None:
            base, inflated = self.models
            g = self.bound.geoms
            index = self.bound.index

            def positions(g1: IntArray, g2: IntArray) -> npt.NDArray[np.int64]:
                return np.stack([index[g1], index[g2], g1, g2], axis=1).reshape(-1, 4)

            def rel(r1: BoolArray, r2: BoolArray) -> RealArray:
                return np.stack([r1, r2], axis=1).astype(np.float64).reshape(len(r1), 2, m)

            sp, m = self.pair_geoms, len(self.bound.joint_ids)
            parts = {
                "geoms": g, "core": self.bound.core, "inflation": self.bound.inflation,
                "joints": self.bound.joint_ids, "moved": self.bound.moved_by[:, g],
                "user_pairs": positions(*self._user_pairs), "user_rel": rel(*self._user_rel),
                "self_pairs": positions(sp[:, 0], sp[:, 1]), "self_rel": rel(*self._rel),
            }  # fmt: skip
            self._kernel_data = mujoco.MjData(base)  # as the loop's: fresh, then qpos set
            self._kernel = certkernel.make_kernel(
                base, inflated, self._kernel_data, self.scene.hold_qpos, self.scene.qpos_adr,
                parts, self.margin,
            )  # fmt: skip
        return self._kernel

    def _qpos(self, q: RealArray) -> RealArray:
        qpos = np.repeat(self.scene.hold_qpos[None], len(q), axis=0)
        qpos[:, self.scene.qpos_adr] = q
        return qpos

    def _classify_loop(self, q: RealArray, hw: RealArray) -> tuple[BoolArray, BoolArray]:
        """The batch's passes in a plain loop (cheaper for a sensor's few cells)."""
        n = len(q)
        m0, d0 = self.models[0], self._datas[0]
        ng, nj = m0.ngeom, m0.njnt
        xpos, xmat = np.empty((n, ng, 3)), np.empty((n, ng, 9))
        anchor, axis = np.empty((n, nj, 3)), np.empty((n, nj, 3))
        qpos = self._qpos(q)
        centre = np.empty(n, dtype=bool)
        for i in range(n):
            d0.qpos[:] = qpos[i]
            # Kinematics places the geoms, collision lists the contacts (as Scene does).
            mujoco.mj_kinematics(m0, d0)
            mujoco.mj_collision(m0, d0)
            centre[i] = d0.ncon > 0
            xpos[i], xmat[i], anchor[i], axis[i] = d0.geom_xpos, d0.geom_xmat, d0.xanchor, d0.xaxis
        cert = centre.copy()
        todo = np.flatnonzero(~centre)
        if not todo.size:
            return centre, cert
        part = self.bound.contributions(xpos[todo], xmat[todo], anchor[todo], axis[todo], hw)
        geoms, pairs = self.margins(part)
        m1, d1 = self.models[1], self._datas[1]
        alive = np.ones(len(todo), dtype=bool)
        for r, i in enumerate(todo.tolist()):
            m1.geom_margin[:] = geoms[r]
            m1.pair_margin[:] = pairs[r]
            d1.qpos[:] = qpos[i]
            mujoco.mj_kinematics(m1, d1)
            mujoco.mj_collision(m1, d1)
            alive[r] = d1.ncon == 0
        cert[todo[~alive]] = True
        rows = np.flatnonzero(alive)
        hit = self._self_pass(xpos[todo[rows]], xmat[todo[rows]], part[rows])
        cert[todo[rows[hit]]] = True
        return centre, cert

    def _self_pass(self, xpos: RealArray, xmat: RealArray, part: RealArray) -> BoolArray:
        """Pass 3 on k centres' geom frames: True where a moving pair is too close."""
        k = len(xpos)
        hit = np.zeros(k, dtype=bool)
        if not self._has_self_pairs or not k:
            return hit
        thr = self.self_thresholds(part)  # (k, P)
        g1, g2 = self.pair_geoms[:, 0], self.pair_geoms[:, 1]
        gap = np.linalg.norm(xpos[:, g1] - xpos[:, g2], axis=-1)
        near = gap - self._rbound[g1] - self._rbound[g2] < thr  # else surely far enough
        m, d = self.models[0], self._scratch
        dist = mujoco.mj_geomDistance
        for r in np.flatnonzero(near.any(axis=1)).tolist():
            d.geom_xpos[:] = xpos[r]
            d.geom_xmat[:] = xmat[r]
            for p in np.flatnonzero(near[r]).tolist():
                t = float(thr[r, p])
                if dist(m, d, int(g1[p]), int(g2[p]), t, None) < t:
                    hit[r] = True
                    break
        return hit

    def _batch(self, n: int) -> list[mujoco.batch.Batch]:
        # Sized for n rows (the next power of two, at most batch_size) and grown when a
        # larger chunk comes: a few boxes (check_between's segments) do not pay for
        # making and resetting a full batch of MjData.
        size = min(self.batch_size, 1 << max(0, n - 1).bit_length())
        if self._batches is None or self._batches[0].nsim < size:
            key = self.scene.hold_key
            self._batches = []
            for m in self.models:
                b = mujoco.batch.Batch(m, size, nthread=usable_cpus())
                b.reset(keyframe=key, stage=mujoco.mjtStage.mjSTAGE_NONE)
                # Outputs are copied out only once bound: bind before the first call.
                b.bind("ncon")
                self._batches.append(b)
            for name in ("geom_xpos", "geom_xmat", "xanchor", "xaxis"):
                self._batches[0].bind(name)
        return self._batches

    def _classify_chunk(self, q: RealArray, hw: RealArray) -> tuple[BoolArray, BoolArray]:
        k = len(q)
        batches = self._batch(k)
        b0 = batches[0]
        qpos = b0.bind("qpos")
        qpos[:k] = self._qpos(q)
        ids = np.arange(k, dtype=np.int32)
        # Stage POS is the cheapest that runs mj_collision (as in Scene).
        b0.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_POS)
        centre = np.array(b0.bind("ncon")[:k] > 0)
        cert = centre.copy()
        todo = np.flatnonzero(~centre)
        if not todo.size:
            return centre, cert
        xpos = np.asarray(b0.bind("geom_xpos")[todo])
        xmat = np.asarray(b0.bind("geom_xmat")[todo])
        part = self.bound.contributions(
            xpos, xmat, np.asarray(b0.bind("xanchor")[todo]), np.asarray(b0.bind("xaxis")[todo]),
            hw,
        )  # fmt: skip
        geoms, pairs = self.margins(part)
        full = np.array(qpos[:k])
        b1 = batches[1]
        nrows = len(todo)
        b1.bind("qpos")[:nrows] = full[todo]
        b1.expand("geom_margin")[:nrows] = geoms
        if self.models[1].npair:
            b1.expand("pair_margin")[:nrows] = pairs
        b1.forward(ids=np.arange(nrows, dtype=np.int32), stage=mujoco.mjtStage.mjSTAGE_POS)
        alive = np.asarray(b1.bind("ncon")[:nrows]) == 0
        cert[todo[~alive]] = True
        rows = np.flatnonzero(alive)
        hit = self._self_pass(xpos[rows], xmat[rows], part[rows])
        cert[todo[rows[hit]]] = True
        return centre, cert

    # -- explanations ----------------------------------------------------------------

    def blocking(self, q_rad: npt.ArrayLike, half_width_rad: npt.ArrayLike) -> list[Blocking]:
        """The geom pairs that keep one cell from certifying, the worst first.

        Every pair MuJoCo would test (dynamic pairs and ``<pair>`` elements) with a
        moving geom, at the cell's centre: those closer than their threshold.

        Args:
          q_rad: (m,) the cell's centre [rad]; half_width_rad: (m,) [rad].
        """
        q = np.asarray(q_rad, dtype=np.float64).reshape(1, -1)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        base, d = self.models[0], self._scratch
        d.qpos[:] = self._qpos(q)[0]
        mujoco.mj_kinematics(base, d)
        part = self.bound.contributions(
            d.geom_xpos[None].copy(), d.geom_xmat[None].copy(), d.xanchor[None].copy(),
            d.xaxis[None].copy(), hw,
        )  # fmt: skip
        g1: list[int] = []
        g2: list[int] = []
        everything = np.arange(base.ngeom)
        for a in self.bound.geoms.tolist():
            for b in tested_pairs(base, a, everything).tolist():
                if not self.bound.moving[b] or a < b:
                    g1.append(a)
                    g2.append(b)
        g1 += self._user_pairs[0].tolist()
        g2 += self._user_pairs[1].tolist()
        if not g1:
            return []
        a1, a2 = np.array(g1, dtype=np.intp), np.array(g2, dtype=np.intp)
        rel1, rel2 = self.bound.relative(a1, a2)
        thr = self.bound.pair_thresholds(part, a1, a2, rel1, rel2, self.margin)[0]
        out = []
        names = self.scene.joint_names
        for p in range(len(a1)):
            need = float(thr[p])
            have = float(mujoco.mj_geomDistance(base, d, int(a1[p]), int(a2[p]), need + 1.0,
                                                None))  # fmt: skip
            if have < need:
                joints = tuple(n for n, x, y in zip(names, rel1[p], rel2[p], strict=True)
                               if x or y)  # fmt: skip
                out.append(Blocking(
                    self.scene.geom_name(int(a1[p])), self.scene.geom_name(int(a2[p])),
                    self.scene.body_name(int(a1[p])), self.scene.body_name(int(a2[p])),
                    need, have, joints, (int(a1[p]), int(a2[p])),
                ))  # fmt: skip
        out.sort(key=lambda b: b.available_m - b.needed_m)
        return out

    def depth_needed(
        self,
        q_rad: npt.ArrayLike,
        half_width_rad: npt.ArrayLike,
        *,
        most: int | None = None,
        compiled: bool | None = None,
    ) -> int | None:
        """The least refinement depth at which one cell certifies, or None up to ``most``.

        Args:
          most: The deepest tried (default: as deep as 2^14 leaves a cell, at most 6).
          compiled: As :meth:`classify` takes it.
        """
        q = np.asarray(q_rad, dtype=np.float64).reshape(1, -1)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        m = q.shape[1]
        top = min(6, 14 // m) if most is None else most
        for k in range(top + 1):
            centre, cert = self.classify(q, hw, depth=k, compiled=compiled)
            if centre[0]:
                return None
            if not cert[0]:
                return k
        return None


def _check_deadline(deadline: float | None, done: int, n: int) -> None:
    if deadline is not None and done < n and time.perf_counter() > deadline:
        raise TimeLimitReached(f"certified {done:,} of {n:,} cells")
