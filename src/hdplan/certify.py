"""Certified cells: Free only if the arm is collision free at EVERY configuration in the cell.

The centre mode (``cells="centre"``) calls a cell Free when the arm is collision free
at the cell's centre. The certified mode (``cells="certified"``) follows the paper's
definition, section 2: a cell is Free if and only if it does not intersect a
configuration-space obstacle. It decides that with one collision check at the
centre, each moving geom inflated by a sound bound on how far any of its points can
move while the configuration stays in the closed cell.

The bound
---------
Let c be a cell's centre and q any configuration in the closed cell:
``|q_i - c_i| <= δ_i`` for each planning joint i, where δ_i is half the cell's width
[rad]; every other joint is held and does not move. Let p be a point fixed to a
body b of the arm, and J(b) the planning joints among b's and its ancestors' joints,
in MuJoCo's joint order (a tree's joints are numbered from the root outwards, and a
body's own joints in the order they are applied).

Go from c to q one joint at a time, root first: q^0 = c, and q^k takes q's value
for the first k joints of J(b) and c's for the others. Step k turns only joint
j = j_k, by t = q_j - c_j, so p turns about j's axis (where it lies at q^(k-1)) by
t and moves by the chord ``2 r sin(|t|/2) <= 2 r sin(δ_j/2)`` (δ_j <= π), where r
is p's distance from that axis at q^(k-1).

That distance is r at the centre c. The axis of j is fixed in the frame just
before j; where p lies in that frame depends only on j and the joints after it,
which at q^(k-1) still have their centre values (joints before j have moved, but
they move that frame and p together, rigidly, and rigid motions keep distances;
held joints are constant; planning joints that are not ancestors of b do not move
p). So r is exactly ``r_j(p, c)``, p's distance from j's axis at the centre, and
by the triangle inequality along the steps

    |p(q) - p(c)| <= Σ_{j in J(b)} 2 sin(δ_j / 2) · r_j(p, c).

For a geom g, take core points e_1..e_k fixed in its frame and an inflation radius
s_g such that every point of g is within s_g of the core points' convex hull: a
sphere's centre and radius, a capsule's or cylinder's two end centres and radius, a
box's (or an ellipsoid's bounding box's) 8 corners and 0, else the frame origin and
``geom_rbound`` (the sphere MuJoCo's own broad phase trusts). A point's distance
from a line is convex, so over the hull it is largest at a core point, and every
point p of g has ``r_j(p, c) <= max_k r_j(e_k, c) + s_g``. No point of g moves by
more than

    D_g(c) = Σ_{j in J(g)} 2 sin(δ_j / 2) · (max_k r_j(e_k, c) + s_g),

and D_g = 0 for geoms no planning joint moves (obstacles, the world). Since each
point of two geoms A and B moves by at most D_A and D_B, their distance at any q in
the cell is at least their distance at c minus D_A + D_B. With the clearance
margin m (0 by default) a configuration collides when two geoms come closer than
m; so the cell is certified Free when, at its centre, every pair of geoms that
MuJoCo would test is at least ``D_A + D_B + m`` apart. Self-collision pairs move on
both sides, so both bounds count. (``CellBound(core="sphere")``, the frame origin
and ``geom_rbound`` for every geom, is sound too and looser; scripts/check_certified.py
measures both.)

How MuJoCo checks it
--------------------
MuJoCo reports a contact for a geom pair whose distance is below the pair's
margin, the larger of the two geoms' ``geom_margin`` (or a ``<pair>``'s own
margin), so the inflated check takes three passes, each a batch over cells
(``mujoco.batch``; a plain loop for few cells, with the same models and the same
arithmetic, hence the same answers):

1. the centre model at the centres: the centre classification (Obs stays Obs), and
   the kinematics (geom centres, joint anchors and axes) that D_g(c) needs;
2. a copy whose moving geoms get margin ``D_g + m`` and the others m, and whose
   ``<pair>`` elements get ``D_1 + D_2 + m``: every pair between a moving geom and
   a geom that does not move is checked with exactly its threshold;
3. for pairs of two moving geoms, where the larger of two margins is not their sum:
   a copy in which only moving geoms collide, each with margin
   ``D_A + max(D_B over A's partners) + m`` (A's partners: the moving geoms MuJoCo
   would test against A), so that the larger of a pair's margins is at least
   ``D_A + D_B + m``. Skipped when no two moving geoms can collide.

Passes 2 and 3 clear MuJoCo's margin override and disable the mid-phase (whose
per-body bounding margins are compile-time constants that per-cell geom margins
would leave stale); pass 2 runs only on cells pass 1 found Free, pass 3 only on
cells pass 2 found Free.

The answer is as exact as MuJoCo's colliders (their distance tolerance is ~1e-6 m
or better for the shipped primitives); scripts/check_certified.py samples
configurations inside certified-Free cells densely and finds none that collides.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Literal

import mujoco
import mujoco.batch
import numpy as np
import numpy.typing as npt

from hdplan.batching import usable_cpus
from hdplan.errors import InvalidOption, SceneError

if TYPE_CHECKING:
    from hdplan.scene import Scene

CellMode = Literal["centre", "certified"]

RealArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def check_cells(cells: object) -> CellMode:
    """The cell mode, checked: ``"centre"`` or ``"certified"``.

    Raises:
      InvalidOption: Anything else (the message lists both).
    """
    if cells == "centre":
        return "centre"
    if cells == "certified":
        return "certified"
    raise InvalidOption(
        f"cells must be 'centre' (a cell is Free when its centre is) or 'certified' "
        f"(Free only when the whole cell is), got {cells!r}"
    )


class CellBound:
    """How far each geom of a scene's model can move inside a cell: D_g(c).

    Each collidable geom that a planning joint moves is described by a few core
    points in its frame and an inflation radius: every point of the geom lies within
    the inflation radius of the core points' convex hull. A point's distance from a
    line is a convex function, so its maximum over that hull is at a core point: the
    geom's points are at most ``max_k r_j(core_k) + inflation`` from joint j's axis.
    Spheres: the centre and the radius; capsules and cylinders: the two end centres
    and the radius; boxes and ellipsoids: the 8 corners of the (bounding) box, and 0;
    meshes and others: the frame origin and ``geom_rbound`` (``core="sphere"`` uses
    that for every geom: the plain bounding-sphere bound, looser).

    Args:
      model: The collision model (a :class:`hdplan.Scene`'s private copy).
      joint_ids: (m,) the planning joints' ids in the model.
      core: ``"hull"`` (default) or ``"sphere"``, as above.

    Attributes:
      moving: (ngeom,) bool, collidable geoms that some planning joint moves (the
        others never need a bound: D = 0).
      moved_by: (m, ngeom) bool, whether planning joint i moves geom g.
    """

    def __init__(
        self, model: mujoco.MjModel, joint_ids: npt.ArrayLike, *, core: str = "hull"
    ) -> None:
        if core not in ("hull", "sphere"):
            raise InvalidOption(f"core must be 'hull' or 'sphere', got {core!r}")
        self.joint_ids = np.asarray(joint_ids, dtype=np.intp)
        ngeom = model.ngeom
        moved_by = np.zeros((len(self.joint_ids), ngeom), dtype=bool)
        body_of_joint = model.jnt_bodyid[self.joint_ids]
        for g in range(ngeom):
            b = int(model.geom_bodyid[g])
            while b > 0:  # b and its ancestors, up to the world
                moved_by[:, g] |= body_of_joint == b
                b = int(model.body_parentid[b])
        collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        collidable[np.asarray(model.pair_geom1, dtype=np.intp)] = True
        collidable[np.asarray(model.pair_geom2, dtype=np.intp)] = True
        moved_by &= collidable[None, :]
        self.moved_by = moved_by
        self.moving: BoolArray = np.asarray(moved_by.any(axis=0), dtype=bool)
        self.geoms = np.flatnonzero(self.moving)
        cores = [_core(model, int(g), core) for g in self.geoms]
        k = max((len(c[0]) for c in cores), default=1)
        # (G, k, 3) core points, padded with the first; (G,) inflation radii
        self.core = np.zeros((len(cores), k, 3))
        self.inflation = np.zeros(len(cores))
        for i, (pts, infl) in enumerate(cores):
            self.core[i] = np.concatenate([pts, np.repeat(pts[:1], k - len(pts), axis=0)])
            self.inflation[i] = infl

    def displacement(
        self,
        geom_xpos: RealArray,
        geom_xmat: RealArray,
        xanchor: RealArray,
        xaxis: RealArray,
        half_width_rad: RealArray,
    ) -> RealArray:
        """D_g(c) at n centres: no point of geom g moves farther inside the cell.

        Args:
          geom_xpos: (n, ngeom, 3) geom frame origins at the centres [m].
          geom_xmat: (n, ngeom, 9) geom frame orientations at the centres.
          xanchor: (n, njnt, 3) joint anchors at the centres [m].
          xaxis: (n, njnt, 3) joint axes (unit) at the centres.
          half_width_rad: (m,) δ_i, half the cell's width of each planning joint [rad].

        Returns:
          (n, ngeom) float [m], 0 for geoms that no planning joint moves.
        """
        n = geom_xpos.shape[0]
        out = np.zeros((n, geom_xpos.shape[1]), dtype=np.float64)
        if not self.geoms.size:
            return out
        # Core points in the world, (n, G, k, 3); written out element by element so
        # that every caller (batch or loop) gets the same bits.
        x = geom_xpos[:, self.geoms, None, :]
        r = geom_xmat[:, self.geoms, None, :]
        c = self.core[None]
        pts = np.stack(
            [x[..., a] + r[..., 3 * a] * c[..., 0] + r[..., 3 * a + 1] * c[..., 1]
             + r[..., 3 * a + 2] * c[..., 2] for a in range(3)],
            axis=-1,
        )  # fmt: skip
        total = np.zeros((n, len(self.geoms)))
        for i, j in enumerate(self.joint_ids):
            sel = self.moved_by[i, self.geoms]
            if not sel.any():
                continue
            chord = 2.0 * math.sin(min(float(half_width_rad[i]), math.pi) / 2.0)
            v = pts[:, sel] - xanchor[:, j, None, None, :]
            u = xaxis[:, j, None, None, :]
            cx = v[..., 1] * u[..., 2] - v[..., 2] * u[..., 1]
            cy = v[..., 2] * u[..., 0] - v[..., 0] * u[..., 2]
            cz = v[..., 0] * u[..., 1] - v[..., 1] * u[..., 0]
            far = np.sqrt(cx * cx + cy * cy + cz * cz).max(axis=-1)  # |v x u|: from the axis
            total[:, sel] += chord * (far + self.inflation[sel])
        out[:, self.geoms] = total
        return out


def _core(model: mujoco.MjModel, g: int, core: str) -> tuple[RealArray, float]:
    """A geom's core points (k, 3) in its frame and inflation radius [m]."""
    t = int(model.geom_type[g])
    size = model.geom_size[g]
    if core == "hull":
        if t == int(mujoco.mjtGeom.mjGEOM_SPHERE):
            return np.zeros((1, 3)), float(size[0])
        if t in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            return np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]]), float(size[0])
        if t in (int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID)):
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            return signs * size[None, :3], 0.0
    return np.zeros((1, 3)), float(model.geom_rbound[g])


def _self_partners(model: mujoco.MjModel, moving: BoolArray) -> list[npt.NDArray[np.intp]]:
    """For each geom, the moving geoms MuJoCo may test it against (a superset).

    MuJoCo's own filters (engine_collision_driver.c): contype/conaffinity, the same
    weld body, and parent-child weld bodies unless filterparent is disabled.
    ``<exclude>`` pairs are kept: a superset is sound, only less tight.
    """
    filterparent = not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT)
    weld = model.body_weldid[model.geom_bodyid]
    parent_weld = model.body_weldid[model.body_parentid[weld]]
    ct, ca = model.geom_contype, model.geom_conaffinity
    ids = np.flatnonzero(moving)
    out: list[npt.NDArray[np.intp]] = [np.empty(0, dtype=np.intp)] * model.ngeom
    for a in ids:
        ok = ((ct[a] & ca[ids]) != 0) | ((ct[ids] & ca[a]) != 0)
        ok &= weld[ids] != weld[a]
        if filterparent:
            ok &= ~(
                (weld[a] != 0)
                & (weld[ids] != 0)
                & ((weld[a] == parent_weld[ids]) | (weld[ids] == parent_weld[a]))
            )
        out[a] = ids[ok]
    return out


class Certifier:
    """Centre and certified classification of cells of one scene (see the module doc).

    Build it with :meth:`hdplan.Scene.certifier`. It owns its MuJoCo state (models,
    data, batches) and is not thread-safe.

    Raises:
      SceneError: A moving geom is a plane or height field (no bounding radius), or
        the model has flexes.
    """

    def __init__(
        self, scene: Scene, *, batch_size: int, batch_threshold: int, core: str = "hull"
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
        self.models: list[mujoco.MjModel] = [base, self._inflated(base)]
        partners = _self_partners(base, self.bound.moving)
        self._partners = partners
        self._has_self_pairs = any(len(p) for p in partners)
        if self._has_self_pairs:
            self.models.append(self._self_only(self.models[1]))
        self._datas = [mujoco.MjData(m) for m in self.models]
        self._batches: list[mujoco.batch.Batch] | None = None
        self._pair_geoms = (np.asarray(base.pair_geom1), np.asarray(base.pair_geom2))

    # -- models ----------------------------------------------------------------------

    def _inflated(self, base: mujoco.MjModel) -> mujoco.MjModel:
        c = copy.copy(base)
        c.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)
        # The mid-phase prunes with per-body margins fixed at compile time; with
        # per-cell geom margins it could prune a pair that is within its margin.
        c.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
        c.geom_gap[:] = 0.0
        c.pair_gap[:] = 0.0
        return c

    def _self_only(self, inflated: mujoco.MjModel) -> mujoco.MjModel:
        c = copy.copy(inflated)
        still = ~self.bound.moving
        c.geom_contype[still] = 0
        c.geom_conaffinity[still] = 0
        return c

    def margins(self, d: RealArray) -> tuple[list[RealArray], list[RealArray]]:
        """Per-cell geom and pair margins of passes 2 and 3 from D, (n, ngeom) [m]."""
        m = self.margin
        geom2 = d + m  # D = 0 for geoms that do not move
        g1, g2 = self._pair_geoms
        pair = d[:, g1] + d[:, g2] + m
        geoms = [geom2]
        pairs = [pair]
        if self._has_self_pairs:
            most = np.zeros_like(d)  # the largest D among each geom's partners
            for a, p in enumerate(self._partners):
                if len(p):
                    most[:, a] = d[:, p].max(axis=1)
            geoms.append(d + most + m)
            pairs.append(pair)
        return geoms, pairs

    # -- classification ----------------------------------------------------------------

    def classify(
        self, q_rad: npt.ArrayLike, half_width_rad: npt.ArrayLike
    ) -> tuple[BoolArray, BoolArray]:
        """Centre and certified classification of cells given by their centres.

        Args:
          q_rad: (n, m) float, the cells' centres [rad].
          half_width_rad: (m,) float, half a cell's width per planning joint [rad].

        Returns:
          (centre_obs, certified_obs): (n,) bool each; certified_obs >= centre_obs.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != self.scene.ndim:
            raise ValueError(f"q_rad must be (n, {self.scene.ndim}) float, got shape {q.shape}")
        if hw.shape != (self.scene.ndim,) or not np.all(hw >= 0):
            raise ValueError(f"half_width_rad must be ({self.scene.ndim},) float >= 0")
        n = len(q)
        centre = np.empty(n, dtype=bool)
        cert = np.empty(n, dtype=bool)
        if n <= self.batch_threshold:
            return self._classify_loop(q, hw)
        for lo in range(0, n, self.batch_size):
            hi = min(n, lo + self.batch_size)
            centre[lo:hi], cert[lo:hi] = self._classify_chunk(q[lo:hi], hw)
        return centre, cert

    def _classify_loop(self, q: RealArray, hw: RealArray) -> tuple[BoolArray, BoolArray]:
        """The batch's passes in a plain loop (cheaper for a sensor's few cells)."""
        scene = self.scene
        n = len(q)
        m0, d0 = self.models[0], self._datas[0]
        ng, nj = m0.ngeom, m0.njnt
        xpos, xmat = np.empty((n, ng, 3)), np.empty((n, ng, 9))
        anchor, axis = np.empty((n, nj, 3)), np.empty((n, nj, 3))
        qpos = np.repeat(scene.hold_qpos[None], n, axis=0)
        qpos[:, scene.qpos_adr] = q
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
        d = self.bound.displacement(xpos[todo], xmat[todo], anchor[todo], axis[todo], hw)
        geoms, pairs = self.margins(d)
        for r, i in enumerate(todo.tolist()):
            for k in range(1, len(self.models)):
                mk, dk = self.models[k], self._datas[k]
                mk.geom_margin[:] = geoms[k - 1][r]
                mk.pair_margin[:] = pairs[k - 1][r]
                dk.qpos[:] = qpos[i]
                mujoco.mj_kinematics(mk, dk)
                mujoco.mj_collision(mk, dk)
                if dk.ncon > 0:
                    cert[i] = True
                    break
        return centre, cert

    def _batch(self) -> list[mujoco.batch.Batch]:
        if self._batches is None:
            key = self.scene.hold_key
            self._batches = []
            for m in self.models:
                b = mujoco.batch.Batch(m, self.batch_size, nthread=usable_cpus())
                b.reset(keyframe=key, stage=mujoco.mjtStage.mjSTAGE_NONE)
                # Outputs are copied out only once bound: bind before the first call.
                b.bind("ncon")
                self._batches.append(b)
            for name in ("geom_xpos", "geom_xmat", "xanchor", "xaxis"):
                self._batches[0].bind(name)
        return self._batches

    def _classify_chunk(self, q: RealArray, hw: RealArray) -> tuple[BoolArray, BoolArray]:
        scene = self.scene
        batches = self._batch()
        k = len(q)
        b0 = batches[0]
        qpos = b0.bind("qpos")
        qpos[:k] = scene.hold_qpos
        qpos[:k, scene.qpos_adr] = q
        ids = np.arange(k, dtype=np.int32)
        # Stage POS is the cheapest that runs mj_collision (as in Scene).
        b0.forward(ids=ids, stage=mujoco.mjtStage.mjSTAGE_POS)
        centre = np.array(b0.bind("ncon")[:k] > 0)
        cert = centre.copy()
        todo = np.flatnonzero(~centre)
        if not todo.size:
            return centre, cert
        d = self.bound.displacement(
            np.asarray(b0.bind("geom_xpos")[todo]),
            np.asarray(b0.bind("geom_xmat")[todo]),
            np.asarray(b0.bind("xanchor")[todo]),
            np.asarray(b0.bind("xaxis")[todo]),
            hw,
        )
        geoms, pairs = self.margins(d)
        full = np.array(qpos[:k])
        sel = np.arange(len(todo))  # rows of d (and of todo) still Free
        for p in range(1, len(batches)):
            if not sel.size:
                break
            bp = batches[p]
            rows = todo[sel]
            nrows = len(rows)
            bp.bind("qpos")[:nrows] = full[rows]
            bp.expand("geom_margin")[:nrows] = geoms[p - 1][sel]
            if self.models[p].npair:
                bp.expand("pair_margin")[:nrows] = pairs[p - 1][sel]
            bp.forward(ids=np.arange(nrows, dtype=np.int32), stage=mujoco.mjtStage.mjSTAGE_POS)
            hit = np.asarray(bp.bind("ncon")[:nrows]) > 0
            cert[rows[hit]] = True
            sel = sel[~hit]
        return centre, cert
