"""The certificate of :mod:`hdplan.mujoco.certify`, compiled: one cell at a time, no Python.

:class:`hdplan.mujoco.certify.Certifier` classifies cells in three passes over
arrays (the centre check, arm against obstacles, arm against arm) and refines the
cells that fail level by level (docs/design.md section 1, the digital map; docs/certified.md).
Here the same passes run per cell in a numba loop that calls MuJoCo itself, the way
:mod:`hdplan.mujoco.native` runs the centre check:

1. the planning joints' values into ``qpos`` (every other joint at the hold pose),
   ``mj_kinematics`` and ``mj_collision`` on the collision model: the centre check;
2. the bound's terms D_{g,j} from that MjData's geom frames and joint axes (the
   arithmetic of :meth:`hdplan.mujoco.certify.CellBound.contributions`, operation
   by operation, so that every threshold has the same bits), written into the
   inflated model's ``geom_margin`` and ``pair_margin``, and ``mj_collision`` of the
   inflated model on the same MjData (its kinematics is the centre's: the two models
   differ only in what collides);
3. ``mj_geomDistance`` for each arm pair whose bounding spheres are within the
   pair's threshold.

A cell that fails (its centre free) is split into its 2^m children, level by level,
as :meth:`hdplan.mujoco.certify.Certifier.classify` does over a whole batch; a cell's
children at one level are all counted before they are classified (the batch's count),
and the cell stops at its first child whose centre collides (Obs: the batch drops its
other children after the level) or, at the last level, at its first child that fails.
The answers are the Python passes' answers; tests/test_certified.py compares them cell
by cell.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np
import numpy.typing as npt
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from hdplan.kernels import cache as kernel_cache
from hdplan.mujoco.native import _address, _library, call_model_data, load_int32, ncon_offset

kernel_cache.install()  # numba's cache keyed on every kernel source (hdplan.kernels.cache)

if TYPE_CHECKING:
    import mujoco

# Entries of Kernel.ints.
KINEMATICS, COLLISION, DISTANCE, MODEL, INFLATED, DATA, NCON = range(7)
# What one cell's certificate says (certify_one).
FREE, FAILS, COLLIDES = 0, 1, 2


class Kernel(NamedTuple):
    """The addresses and arrays :func:`classify_cells` reads (:func:`make_kernel`).

    ints: int64, entries KINEMATICS..NCON (addresses of mj_kinematics, mj_collision,
    mj_geomDistance, the collision model, the inflated model, the MjData; ncon's byte
    offset). The arrays named after MuJoCo's fields are views into the MjData and
    the inflated model (written and read in place); the others are the bound's and
    the pairs' constants (:class:`hdplan.mujoco.certify.Certifier`).
    """

    ints: npt.NDArray[np.int64]
    qpos: npt.NDArray[np.float64]
    hold: npt.NDArray[np.float64]
    qadr: npt.NDArray[np.int64]
    geom_xpos: npt.NDArray[np.float64]
    geom_xmat: npt.NDArray[np.float64]
    xanchor: npt.NDArray[np.float64]
    xaxis: npt.NDArray[np.float64]
    geom_margin: npt.NDArray[np.float64]
    pair_margin: npt.NDArray[np.float64]
    geoms: npt.NDArray[np.int64]
    core: npt.NDArray[np.float64]
    inflation: npt.NDArray[np.float64]
    joints: npt.NDArray[np.int64]
    moved: npt.NDArray[np.bool_]
    margin: npt.NDArray[np.float64]
    user_pairs: npt.NDArray[np.int64]
    user_rel: npt.NDArray[np.float64]
    self_pairs: npt.NDArray[np.int64]
    self_rel: npt.NDArray[np.float64]
    rbound: npt.NDArray[np.float64]


def available() -> bool:
    """Whether MuJoCo's library and mjData's ncon word are found (as for the centre
    checker, :func:`hdplan.mujoco.native.make_checker`)."""
    return _library() is not None and ncon_offset() is not None


def make_kernel(
    model: mujoco.MjModel,
    inflated: mujoco.MjModel,
    data: mujoco.MjData,
    hold: npt.NDArray[np.float64],
    qadr: npt.NDArray[np.intp],
    parts: dict[str, npt.NDArray[np.generic]],
    margin: float,
) -> Kernel:
    """The kernel's inputs for one certifier (call only where :func:`available`).

    Args:
      model, inflated: The collision model and pass 2's copy of it; data: an MjData of
        the collision model that only this kernel uses.
      hold: (nq,) the hold pose; qadr: (m,) the planning joints' qpos addresses.
      parts: The bound's and the pairs' arrays: ``geoms`` (G,), ``core`` (G, k, 3),
        ``inflation`` (G,), ``joints`` (m,), ``moved`` (m, G) bool; ``user_pairs``
        (U, 2) and ``self_pairs`` (P, 2) as positions in ``geoms`` (G: a geom that does
        not move), with their geom ids in columns 2 and 3 of ``self_pairs``;
        ``user_rel``, ``self_rel`` (U or P, 2, m) 1.0 where a joint moves one geom of
        the pair and not the other.
    """
    lib, off = _library(), ncon_offset()
    assert lib is not None and off is not None
    ints = np.array(
        [_address(lib.mj_kinematics), _address(lib.mj_collision), _address(lib.mj_geomDistance),
         model._address, inflated._address, data._address, off], dtype=np.int64,
    )  # fmt: skip

    def c(name: str, dtype: type) -> Any:
        return np.ascontiguousarray(parts[name], dtype=dtype)

    return Kernel(
        ints=ints, qpos=data.qpos, hold=np.ascontiguousarray(hold, dtype=np.float64),
        qadr=np.ascontiguousarray(qadr, dtype=np.int64), geom_xpos=data.geom_xpos,
        geom_xmat=data.geom_xmat, xanchor=data.xanchor, xaxis=data.xaxis,
        geom_margin=inflated.geom_margin, pair_margin=inflated.pair_margin,
        geoms=c("geoms", np.int64), core=c("core", np.float64),
        inflation=c("inflation", np.float64), joints=c("joints", np.int64),
        moved=c("moved", np.bool_), margin=np.array([margin], dtype=np.float64),
        user_pairs=c("user_pairs", np.int64), user_rel=c("user_rel", np.float64),
        self_pairs=c("self_pairs", np.int64), self_rel=c("self_rel", np.float64),
        rbound=np.ascontiguousarray(model.geom_rbound, dtype=np.float64),
    )  # fmt: skip


@intrinsic
def geom_distance(typingctx, fn, model, data, g1, g2, distmax):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Call the C function at address fn as ``mj_geomDistance(m, d, g1, g2, distmax, NULL)``."""
    sig = types.float64(types.int64, types.int64, types.int64, types.int64, types.int64,
                        types.float64)  # fmt: skip

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        ptr = ir.IntType(8).as_pointer()
        i32, f64 = ir.IntType(32), ir.DoubleType()
        fnty = ir.FunctionType(f64, [ptr, ptr, i32, i32, f64, f64.as_pointer()])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [
            builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr),
            builder.trunc(args[3], i32), builder.trunc(args[4], i32), args[5],
            ir.Constant(f64.as_pointer(), None),
        ])  # fmt: skip

    return sig, codegen


@numba.njit(cache=True, nogil=True)
def _pair_threshold(part, rel, i1, i2, p, margin):  # type: ignore[no-untyped-def]  # pragma: no cover
    """D_{1|2} + D_{2|1} + margin of pair p (CellBound.pair_thresholds' order)."""
    m = part.shape[0]
    d1 = part[0, i1] * rel[p, 0, 0]
    d2 = part[0, i2] * rel[p, 1, 0]
    for j in range(1, m):
        d1 += part[j, i1] * rel[p, 0, j]
        d2 += part[j, i2] * rel[p, 1, j]
    return d1 + d2 + margin


@numba.njit(cache=True, nogil=True)
def certify_one(k, q, chords, part, pts, top):  # type: ignore[no-untyped-def]  # pragma: no cover
    """FREE, FAILS or COLLIDES for the cell of centre q (m,) with the chords
    2 sin(δ_i / 2) (m,); part (m, G + 1) and pts (k, 3) are scratch.

    ``top``: a cell asked for (pass 1 first: its centre's answer is wanted), else a
    refinement's child, inside a cell whose centre passed: pass 1 then runs only when
    passes 2 and 3 fail, to tell COLLIDES from FAILS. The answer is the same: a
    child that passes 2 and 3 is Free everywhere in it (the bound), its centre
    included, but for the pairs no planning joint moves apart, which are the same at
    every point of the cell and so passed at the parent's centre."""
    r = _certify_passes(k, q, chords, part, pts, top)
    if r == FAILS and not top:
        ints = k.ints
        call_model_data(ints[COLLISION], ints[MODEL], ints[DATA])
        if load_int32(ints[DATA] + ints[NCON]) > 0:
            return COLLIDES
    return r


@numba.njit(cache=True, nogil=True)
def _certify_passes(k, q, chords, part, pts, top):  # type: ignore[no-untyped-def]  # pragma: no cover
    """:func:`certify_one`'s passes: pass 1 only if ``top`` (COLLIDES), then 2 and 3."""
    ints = k.ints
    fk, fc, model, data = ints[KINEMATICS], ints[COLLISION], ints[MODEL], ints[DATA]
    ncon = data + ints[NCON]
    qpos = k.qpos
    for a in range(len(k.hold)):
        qpos[a] = k.hold[a]
    for a in range(len(k.qadr)):
        qpos[k.qadr[a]] = q[a]
    # Pass 1: the centre check (as Scene.in_collision: kinematics, then the contacts).
    call_model_data(fk, model, data)
    if top:
        call_model_data(fc, model, data)
        if load_int32(ncon) > 0:
            return COLLIDES
    # The bound's terms D_{g,j}(c) (CellBound.contributions, operation by operation).
    m, ng = k.moved.shape
    xpos, xmat, anchor, axis = k.geom_xpos, k.geom_xmat, k.xanchor, k.xaxis
    part[:, :] = 0.0
    nk = k.core.shape[1]
    for gi in range(ng):
        g = k.geoms[gi]
        for c in range(nk):
            for a in range(3):
                pts[c, a] = (xpos[g, a] + xmat[g, 3 * a] * k.core[gi, c, 0]
                             + xmat[g, 3 * a + 1] * k.core[gi, c, 1]
                             + xmat[g, 3 * a + 2] * k.core[gi, c, 2])  # fmt: skip
        for i in range(m):
            if not k.moved[i, gi]:
                continue
            j = k.joints[i]
            far = -np.inf
            for c in range(nk):
                v0 = pts[c, 0] - anchor[j, 0]
                v1 = pts[c, 1] - anchor[j, 1]
                v2 = pts[c, 2] - anchor[j, 2]
                cx = v1 * axis[j, 2] - v2 * axis[j, 1]
                cy = v2 * axis[j, 0] - v0 * axis[j, 2]
                cz = v0 * axis[j, 1] - v1 * axis[j, 0]
                r = np.sqrt(cx * cx + cy * cy + cz * cz)
                if r > far or np.isnan(r):
                    far = r
            part[i, gi] = chords[i] * (far + k.inflation[gi])
    # Pass 2: arm against obstacles, on the inflated model with this cell's margins.
    margin = k.margin[0]
    gm = k.geom_margin
    gm[:] = margin
    for gi in range(ng):
        s = part[0, gi]
        for i in range(1, m):
            s += part[i, gi]
        gm[k.geoms[gi]] = margin + s
    up = k.user_pairs
    for p in range(up.shape[0]):
        k.pair_margin[p] = _pair_threshold(part, k.user_rel, up[p, 0], up[p, 1], p, margin)
    call_model_data(fc, ints[INFLATED], data)
    if load_int32(ncon) > 0:
        return FAILS
    # Pass 3: arm against arm, the pairs whose bounding spheres are near enough.
    sp, rb = k.self_pairs, k.rbound
    for p in range(sp.shape[0]):
        t = _pair_threshold(part, k.self_rel, sp[p, 0], sp[p, 1], p, margin)
        g1, g2 = sp[p, 2], sp[p, 3]
        d0 = xpos[g1, 0] - xpos[g2, 0]
        d1 = xpos[g1, 1] - xpos[g2, 1]
        d2 = xpos[g1, 2] - xpos[g2, 2]
        gap = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if gap - rb[g1] - rb[g2] < t:
            if geom_distance(ints[DISTANCE], model, data, g1, g2, t) < t:
                return FAILS
    return FREE


@numba.njit(cache=True, nogil=True)
def classify_cells(k, q, chords, half, signs, depth, centre, cert, counts):  # type: ignore[no-untyped-def]  # pragma: no cover
    """Centre and certified classification of n cells, refined ``depth`` levels.

    Args:
      k: A :class:`Kernel`.
      q: (n, m) the cells' centres [rad].
      chords: (depth + 1, m) 2 sin(δ / 2) of each level's half widths.
      half: (depth + 1, m) each level's half widths [rad] (level 0: the cells').
      signs: (2^m, m) ±1.0, the children's directions (itertools.product's order).
      centre, cert: (n,) bool out: the centre collides; the cell is not certified Free.
      counts: (2,) int64 out: [0] += the children classified (the batch's count),
        [1] += the certificates computed here (each cell stops at what decides it).
    """
    n, m = q.shape
    part = np.zeros((m, k.moved.shape[1] + 1))
    pts = np.zeros((k.core.shape[1], 3))
    kid = np.zeros(m)
    nsign = signs.shape[0]
    for i in range(n):
        r = certify_one(k, q[i], chords[0], part, pts, True)
        counts[1] += 1
        centre[i] = r == COLLIDES
        cert[i] = r != FREE
        if r != FAILS or depth == 0:
            continue
        pieces = q[i : i + 1].copy()
        for level in range(1, depth + 1):
            npieces = pieces.shape[0]
            counts[0] += npieces * nsign
            kept = np.empty((npieces * nsign, m))
            nkept = 0
            stop = False
            for p in range(npieces):
                for s in range(nsign):
                    for a in range(m):
                        kid[a] = pieces[p, a] + signs[s, a] * half[level, a]
                    rk = certify_one(k, kid, chords[level], part, pts, False)
                    counts[1] += 1
                    if rk == COLLIDES or (rk == FAILS and level == depth):
                        stop = True  # Obs: a collision in the cell, or a leaf that fails
                        break
                    if rk == FAILS:
                        kept[nkept] = kid
                        nkept += 1
                if stop:
                    break
            if stop:
                break
            if nkept == 0:
                cert[i] = False  # every leaf certified
                break
            pieces = kept[:nkept].copy()
