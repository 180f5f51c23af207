"""How far a geom can move inside a cell: the bound behind certified cells.

:mod:`hdplan.mujoco.certify` calls a cell Free when, at its centre, every geom pair
MuJoCo would test is farther apart than the two geoms can move relative to each
other while the configuration stays in the closed cell (docs/certified.md, "The
bound"). This module is that bound; the proof:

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
"""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption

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
        d1 = sum_over_joints(part[:, :, i1] * rel1.T.astype(np.float64)[None])
        d2 = sum_over_joints(part[:, :, i2] * rel2.T.astype(np.float64)[None])
        return np.asarray(d1 + d2 + margin, dtype=np.float64)


def child_signs(m: int) -> RealArray:
    """(2^m, m) ±1.0: the directions of a cell's children (itertools.product's order)."""
    return np.array(list(itertools.product((-1.0, 1.0), repeat=m)), dtype=np.float64)


def worst_work(m: int, depth: int) -> int:
    """Certificates one cell may take at most: itself and every child, K levels down."""
    return 1 + sum(1 << (m * k) for k in range(1, depth + 1))


def cell_levels(
    hw: RealArray, depth: int, work_per_call: int
) -> tuple[RealArray, RealArray, RealArray, int]:
    """Each refinement level's chords 2 sin(δ / 2) and half widths δ (halved per
    level, as the children's), the children's signs, and how many cells one compiled
    call of at most ``work_per_call`` certificates takes."""
    half = [hw]
    for _ in range(depth):
        half.append(half[-1] / 2)
    chord = [[2.0 * math.sin(min(float(x), math.pi) / 2.0) for x in h] for h in half]
    m = len(hw)
    step = max(1, work_per_call // worst_work(m, depth))
    return (np.ascontiguousarray(chord, dtype=np.float64),
            np.ascontiguousarray(half, dtype=np.float64), child_signs(m), step)  # fmt: skip


def sum_over_joints(x: RealArray) -> RealArray:
    """x (n, m, K) summed over its joints' axis, (n, K): the first joint's term, then
    each next one added, in the joints' order (the compiled certificate's order,
    :mod:`hdplan.mujoco.certkernel`, so that both give every threshold the same bits)."""
    out = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        out += x[:, j]
    return out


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
