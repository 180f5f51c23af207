"""Certified cells: Free only if the arm is collision free at EVERY configuration in the cell.

The centre mode (``cells="centre"``) calls a cell Free when the arm is collision free
at the cell's centre. The certified mode (``cells="certified"``) follows the paper's
definition, section 2: a cell is Free if and only if it does not intersect a
configuration-space obstacle. It decides that with collision checks at the centre,
each geom pair held apart by a sound bound on how far the two geoms can move
relative to each other while the configuration stays in the closed cell; a cell
that fails is split into its 2^m children, down to a depth (``certify_depth``).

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
point p of g has ``r_j(p, c) <= max_k r_j(e_k, c) + s_g``. Joint j contributes

    D_{g,j}(c) = 2 sin(δ_j / 2) · (max_k r_j(e_k, c) + s_g)

to the motion of g, and no point of g moves farther than ``D_g = Σ_{j in J(g)} D_{g,j}``.

Pairs: only relative motion counts
----------------------------------
The distance between two geoms A and B depends only on their relative pose. The
planning joints that are ancestors of both (J(A) ∩ J(B)) move A and B together,
rigidly: set them to their centre values and the distance does not change. What
is left, q', differs from c only in the joints that are ancestors of exactly one of
the two bodies, and the steps above (with the common joints' steps of length 0)
give

    dist(A, B)(q) = dist(A, B)(q') >= dist(A, B)(c) - D_{A|B} - D_{B|A},
    D_{A|B} = Σ_{j in J(A) \\ J(B)} D_{A,j}(c).

With the clearance margin m (0 by default) a configuration collides when two geoms
come closer than m; so the cell is certified Free when, at its centre, every pair
of geoms that MuJoCo would test is at least ``D_{A|B} + D_{B|A} + m`` apart. Three
cases:

- an obstacle (a geom no planning joint moves) against A: J(obstacle) is empty,
  so A pays its whole motion D_A (all of A's planned ancestors);
- two arm geoms with no planning joint between them (two links past the last
  planned joint, a wrist held still): the threshold is m, the centre check itself;
- two arm geoms with joints between them: only those joints' terms count.

(``CellBound(core="sphere")``, the frame origin and ``geom_rbound`` for every geom, is
sound too and looser; scripts/check_certified.py measures both.)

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

The answer is as exact as MuJoCo's colliders (their distance tolerance is ~1e-6 m
or better for the shipped primitives); scripts/check_certified.py samples
configurations inside certified-Free cells densely and finds none that collides.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
from typing import TYPE_CHECKING

import mujoco
import mujoco.batch
import numpy as np
import numpy.typing as npt

from hdplan.batching import usable_cpus
from hdplan.errors import InvalidOption, SceneError
from hdplan.mujoco.cellmode import check_certify_depth  # the options, without MuJoCo

if TYPE_CHECKING:
    from hdplan.mujoco.collision import CollisionModel

RealArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]


class CellBound:
    """How far each geom of a scene's model can move inside a cell: D_{g,j}(c).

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
      geoms: (G,) the moving geoms' ids; :meth:`contributions` is over them.
      index: (ngeom,) each geom's position in ``geoms``, or G for a geom that does
        not move (a zero column of :meth:`contributions`, padded).
    """

    def __init__(
        self, model: mujoco.MjModel, joint_ids: npt.ArrayLike, *, core: str = "hull"
    ) -> None:
        if core not in ("hull", "sphere"):
            raise InvalidOption(f"core must be 'hull' or 'sphere', got {core!r}")
        self.joint_ids = np.asarray(joint_ids, dtype=np.intp)
        ngeom = model.ngeom
        self.moved_by = _moved_by(model, self.joint_ids)
        collidable = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        collidable[np.asarray(model.pair_geom1, dtype=np.intp)] = True
        collidable[np.asarray(model.pair_geom2, dtype=np.intp)] = True
        self.moved_by &= collidable[None, :]
        self.moving: BoolArray = np.asarray(self.moved_by.any(axis=0), dtype=bool)
        self.geoms = np.flatnonzero(self.moving)
        self.index = np.full(ngeom, len(self.geoms), dtype=np.intp)
        self.index[self.geoms] = np.arange(len(self.geoms))
        cores = [_core(model, int(g), core) for g in self.geoms]
        k = max((len(c[0]) for c in cores), default=1)
        # (G, k, 3) core points, padded with the first; (G,) inflation radii
        self.core = np.zeros((len(cores), k, 3))
        self.inflation = np.zeros(len(cores))
        for i, (pts, infl) in enumerate(cores):
            self.core[i] = np.concatenate([pts, np.repeat(pts[:1], k - len(pts), axis=0)])
            self.inflation[i] = infl

    def contributions(
        self,
        geom_xpos: RealArray,
        geom_xmat: RealArray,
        xanchor: RealArray,
        xaxis: RealArray,
        half_width_rad: RealArray,
    ) -> RealArray:
        """D_{g,j}(c) at n centres: how far planning joint j can move geom g in the cell.

        Args:
          geom_xpos: (n, ngeom, 3) geom frame origins at the centres [m].
          geom_xmat: (n, ngeom, 9) geom frame orientations at the centres.
          xanchor: (n, njnt, 3) joint anchors at the centres [m].
          xaxis: (n, njnt, 3) joint axes (unit) at the centres.
          half_width_rad: (m,) δ_i, half the cell's width of each planning joint [rad].

        Returns:
          (n, m, G + 1) float [m] over :attr:`geoms` and a last column of zeros (for
          geoms that do not move, :attr:`index`); 0 where joint j does not move g.
        """
        n = geom_xpos.shape[0]
        ng = len(self.geoms)
        out = np.zeros((n, len(self.joint_ids), ng + 1), dtype=np.float64)
        if not ng:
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
            out[:, i, np.flatnonzero(sel)] = chord * (far + self.inflation[sel])
        return out

    def displacement(
        self,
        geom_xpos: RealArray,
        geom_xmat: RealArray,
        xanchor: RealArray,
        xaxis: RealArray,
        half_width_rad: RealArray,
    ) -> RealArray:
        """D_g(c) at n centres: no point of geom g moves farther inside the cell.

        Args: as :meth:`contributions`.

        Returns:
          (n, ngeom) float [m], 0 for geoms that no planning joint moves.
        """
        part = self.contributions(geom_xpos, geom_xmat, xanchor, xaxis, half_width_rad)
        out = np.zeros((geom_xpos.shape[0], geom_xpos.shape[1]), dtype=np.float64)
        out[:, self.geoms] = part[:, :, :-1].sum(axis=1)
        return out

    def relative(self, g1: IntArray, g2: IntArray) -> tuple[BoolArray, BoolArray]:
        """(P, m) bool each: the planning joints that move g1 but not g2, and g2 not g1."""
        a, b = self.moved_by[:, g1].T, self.moved_by[:, g2].T
        return a & ~b, b & ~a

    def pair_thresholds(
        self,
        part: RealArray,
        g1: IntArray,
        g2: IntArray,
        rel1: BoolArray,
        rel2: BoolArray,
        margin: float,
    ) -> RealArray:
        """D_{1|2} + D_{2|1} + margin for P pairs at n centres, (n, P) [m].

        Args:
          part: (n, m, G + 1) :meth:`contributions`.
          g1, g2: (P,) geom ids; rel1, rel2: (P, m) :meth:`relative`.
        """
        i1, i2 = self.index[g1], self.index[g2]
        d1 = np.einsum("nmp,pm->np", part[:, :, i1], rel1.astype(np.float64))
        d2 = np.einsum("nmp,pm->np", part[:, :, i2], rel2.astype(np.float64))
        return np.asarray(d1 + d2 + margin, dtype=np.float64)


def _moved_by(model: mujoco.MjModel, joint_ids: IntArray) -> BoolArray:
    """(m, ngeom) bool: planning joint i is among geom g's body's or its ancestors' joints."""
    moved_by = np.zeros((len(joint_ids), model.ngeom), dtype=bool)
    body_of_joint = model.jnt_bodyid[joint_ids]
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        while b > 0:  # b and its ancestors, up to the world
            moved_by[:, g] |= body_of_joint == b
            b = int(model.body_parentid[b])
    return moved_by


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


# What MuJoCo's dynamic pair filter decides for a geom pair (:func:`pair_filter`):
# tested, or the first reason it is not: the bitmasks never touch, an <exclude> of
# their bodies, one weld body, weld parent and child.
TESTED, BITMASK, EXCLUDED, SAME_BODY, PARENT = range(5)


def pair_filter(model: mujoco.MjModel, a: int, others: IntArray) -> IntArray:
    """Per geom of ``others``: TESTED where MuJoCo's dynamic pair filter lets geom a
    meet it, else why not (BITMASK, EXCLUDED, SAME_BODY, PARENT, in that order).

    The filters of ``mj_collision`` (engine_collision_driver.c): contype/conaffinity,
    ``<exclude>`` body pairs, not the same weld body, and the parent filter (weld
    parent and child, unless filterparent is disabled; the world is exempt).
    Explicit ``<pair>`` elements are not seen here (they are checked as such).
    """
    others = np.asarray(others, dtype=np.intp)
    ct, ca = model.geom_contype, model.geom_conaffinity
    body = model.geom_bodyid
    weld = model.body_weldid[body]
    parent_weld = model.body_weldid[model.body_parentid[weld]]
    out = np.full(len(others), TESTED, dtype=np.intp)
    if not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT):
        parent = (
            (weld[a] != 0)
            & (weld[others] != 0)
            & ((weld[a] == parent_weld[others]) | (weld[others] == parent_weld[a]))
        )
        out[parent] = PARENT
    out[weld[others] == weld[a]] = SAME_BODY
    if model.nexclude:
        excluded = {int(s) for s in model.exclude_signature}
        b1 = np.minimum(body[a], body[others])
        b2 = np.maximum(body[a], body[others])
        out[np.isin((b1 << 16) + b2, list(excluded))] = EXCLUDED
    out[((ct[a] & ca[others]) == 0) & ((ct[others] & ca[a]) == 0)] = BITMASK
    return out


def tested_pairs(model: mujoco.MjModel, a: int, others: IntArray) -> IntArray:
    """The geoms of ``others`` (other than a) that MuJoCo's dynamic pair filter lets
    geom a meet (:func:`pair_filter`)."""
    others = np.asarray(others, dtype=np.intp)
    others = others[others != a]
    return others[pair_filter(model, a, others) == TESTED]


@dataclasses.dataclass(frozen=True)
class Blocking:
    """A geom pair that keeps a cell from being certified Free.

    Attributes:
      geom1, geom2: The geoms' names (unnamed ones as ``<body>/geom<id>``).
      body1, body2: Their bodies' names.
      needed_m: The distance the certificate needs at the cell's centre [m]: the
        pair's relative motion bound plus the margin.
      available_m: Their distance at the centre [m] (< 0: penetrating).
      joints: The planning joints that move them relative to each other.
      ids: The geoms' ids in the model.
    """

    geom1: str
    geom2: str
    body1: str
    body2: str
    needed_m: float
    available_m: float
    joints: tuple[str, ...]
    ids: tuple[int, int] = (-1, -1)

    def describe(self) -> str:
        """One phrase: the pair, what it needs and what it has, in mm."""
        return (
            f"{self.geom1} with {self.geom2} needs {1000 * self.needed_m:.1f} mm, has "
            f"{1000 * self.available_m:.1f} mm"
        )


class Certifier:
    """Centre and certified classification of cells of one scene (see the module doc).

    Build it with :meth:`hdplan.Scene.certifier`. It owns its MuJoCo state (models,
    data, batches) and is not thread-safe.

    Attributes:
      pair_geoms: (P, 2) the arm-against-arm pairs of pass 3 (geom ids): pairs MuJoCo
        tests that some planning joint moves relative to each other.
      checks: Cell centres classified (children of refined cells included).
      extra_checks: Of those, the children that refinement classified.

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
        geom[:, self.bound.geoms] += part[:, :, :-1].sum(axis=1)
        g1, g2 = self._user_pairs
        pair = self.bound.pair_thresholds(part, g1, g2, *self._user_rel, self.margin)
        return geom, pair

    def self_thresholds(self, part: RealArray) -> RealArray:
        """Pass 3's thresholds, (n, P) [m]: D_{1|2} + D_{2|1} + m for each moving pair."""
        g = self.pair_geoms
        return self.bound.pair_thresholds(part, g[:, 0], g[:, 1], *self._rel, self.margin)

    # -- classification ----------------------------------------------------------------

    def classify(
        self, q_rad: npt.ArrayLike, half_width_rad: npt.ArrayLike, *, depth: int = 0
    ) -> tuple[BoolArray, BoolArray]:
        """Centre and certified classification of cells given by their centres.

        Args:
          q_rad: (n, m) float, the cells' centres [rad].
          half_width_rad: (m,) float, half a cell's width per planning joint [rad].
          depth: Refinement depth K >= 0: a cell that fails is split into its 2^m
            children, recursively, K levels down (module doc, "Refinement").

        Returns:
          (centre_obs, certified_obs): (n,) bool each; certified_obs >= centre_obs.
        """
        q = np.asarray(q_rad, dtype=np.float64)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != self.scene.ndim:
            raise ValueError(f"q_rad must be (n, {self.scene.ndim}) float, got shape {q.shape}")
        if hw.shape != (self.scene.ndim,) or not np.all(hw >= 0):
            raise ValueError(f"half_width_rad must be ({self.scene.ndim},) float >= 0")
        depth = check_certify_depth(depth, self.scene.ndim)
        centre, cert = self._classify_flat(q, hw)
        if depth == 0:
            return centre, cert
        return centre, self._refine(q, hw, centre, cert, depth)

    def _refine(
        self, q: RealArray, hw: RealArray, centre: BoolArray, cert: BoolArray, depth: int
    ) -> BoolArray:
        """Certified classification after refinement (module doc, "Refinement")."""
        m = q.shape[1]
        out = cert.copy()
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=m)))  # (2^m, m)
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
            k_centre, k_cert = self._classify_flat(kids, h)
            live = np.unique(kid_owner)
            dead = np.unique(kid_owner[k_centre])  # a collision in the cell: Obs
            keep = k_cert & ~k_centre & ~np.isin(kid_owner, dead)
            owner, pieces = kid_owner[keep], kids[keep]
            done = np.setdiff1d(live, np.concatenate([dead, np.unique(owner)]))
            out[done] = False  # every leaf certified
        return out

    def _classify_flat(self, q: RealArray, hw: RealArray) -> tuple[BoolArray, BoolArray]:
        n = len(q)
        self.checks += n
        if n <= self.batch_threshold:
            return self._classify_loop(q, hw)
        centre = np.empty(n, dtype=bool)
        cert = np.empty(n, dtype=bool)
        for lo in range(0, n, self.batch_size):
            hi = min(n, lo + self.batch_size)
            centre[lo:hi], cert[lo:hi] = self._classify_chunk(q[lo:hi], hw)
        return centre, cert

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
        self, q_rad: npt.ArrayLike, half_width_rad: npt.ArrayLike, *, most: int | None = None
    ) -> int | None:
        """The least refinement depth at which one cell certifies, or None up to ``most``.

        Args:
          most: The deepest tried (default: as deep as 2^14 leaves a cell, at most 6).
        """
        q = np.asarray(q_rad, dtype=np.float64).reshape(1, -1)
        hw = np.asarray(half_width_rad, dtype=np.float64)
        m = q.shape[1]
        top = min(6, 14 // m) if most is None else most
        for k in range(top + 1):
            centre, cert = self.classify(q, hw, depth=k)
            if centre[0]:
                return None
            if not cert[0]:
                return k
        return None


def exclude_hint(body1: str, body2: str) -> str:
    """The MJCF that stops MuJoCo from testing two bodies' geoms against each other."""
    return f'<contact><exclude body1="{body1}" body2="{body2}"/></contact>'
