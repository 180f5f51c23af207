"""Between cells: every motion of a scene result checked where the cells did not look.

A centre-mode map (the default) checks each cell at its centre; the straight
motion from one Free cell's centre to its neighbour's can still pass through an
obstacle (a thin plate, a post's edge) or through the arm itself. After planning,
:func:`check_between` samples every segment of the result densely with plain
MuJoCo (``mj_kinematics`` + ``mj_collision``, batched, the centre check's own model):

- the selected path: the exact start configuration to its cell's centre, centre to
  centre along the path, and the goal cell's centre to the exact goal (when it was
  reached);
- the robot's motion (sensor-based planners: the cells it passed, backtracking
  included), the same way.

Each segment is first offered to a certificate: it lies in the box centred at its
midpoint with half-widths |b - a| / 2, which :class:`hdplan.mujoco.certify.Certifier`
classifies like a cell (depth 0, batched); a certified box proves the segment
collision free. The others get dense samples: enough that no point of the arm moves
farther than ``spacing_m`` (1 mm by default) between two of them, by the bound of
:mod:`hdplan.mujoco.certify` (joint chords times distances from the axes, at the segment's
midpoint), at least :data:`MIN_SAMPLES` and at most :data:`MAX_SAMPLES`. A segment
that occurs more than once (the motion goes back and forth) is checked once.

The summary, ``between_cells`` in every scene result JSON: ``segments`` (distinct
segments checked), ``colliding`` (of those, the ones with a colliding sample),
``first_colliding_step`` (the first colliding step of the path, step 0 being start
to its cell's centre; None when the path is clean), ``first_colliding_motion_step``
(the same along the motion), ``max_penetration_m`` (the deepest contact found,
below the clearance margin [m]), ``geoms`` (the colliding geom pairs' names),
``certified_segments`` (proved clean by the certificate), ``samples`` (taken on the
others) and ``spacing_m``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.jointgrid import circular_steps
from hdplan.mujoco.certify import CellBound

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene
    from hdplan.result import PlanResult
    from hdplan.targets import SceneTarget

RealArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: No point of the arm moves farther than this between two samples [m].
DEFAULT_SPACING_M = 0.001
#: Samples a segment gets at least and at most (its end included).
MIN_SAMPLES = 16
MAX_SAMPLES = 1024
#: Colliding samples whose contacts are measured for the penetration (evenly chosen).
MAX_MEASURED = 2000


@dataclasses.dataclass(frozen=True)
class BetweenCells:
    """What dense sampling found on a result's motions (see the module doc).

    Attributes:
      segments: Distinct segments checked (path and motion).
      colliding: Of those, the segments with a colliding sample.
      first_colliding_step: The path's first colliding step (0: start to its cell's
        centre), or None.
      first_colliding_motion_step: The motion's first colliding step, or None.
      max_penetration_m: The deepest contact found [m] (how far two geoms come
        closer than the clearance margin); 0 when nothing collides.
      geoms: The colliding geom pairs, each (geom1, geom2), sorted.
      samples: Configurations sampled (on the segments not certified).
      spacing_m: The largest motion of any point between samples [m].
    """

    segments: int
    colliding: int
    first_colliding_step: int | None
    first_colliding_motion_step: int | None
    max_penetration_m: float
    geoms: tuple[tuple[str, str], ...]
    samples: int
    spacing_m: float
    certified_segments: int = 0

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["geoms"] = [list(p) for p in self.geoms]
        return d

    def describe(self) -> str:
        """One phrase: how many segments collide, where first, how deep, which geoms."""
        where = (
            f"path step {self.first_colliding_step}"
            if self.first_colliding_step is not None
            else f"motion step {self.first_colliding_motion_step}"
        )
        pair = f": {self.geoms[0][0]} with {self.geoms[0][1]}" if self.geoms else ""
        more = f" and {len(self.geoms) - 1} more pair(s)" if len(self.geoms) > 1 else ""
        return (
            f"{self.colliding} of {self.segments} segments between cells collide (first at "
            f"{where}, up to {1000 * self.max_penetration_m:.1f} mm deep{pair}{more})"
        )


def waypoints(target: SceneTarget, cells: Sequence[Sequence[int]], *, reached: bool) -> RealArray:
    """The configurations a replay of cells passes [rad], (k, m): the exact start, the
    cells' centres, and the exact goal when it was reached."""
    parts = [target.q_start_rad[None]]
    if cells:
        parts.append(target.grid.centres(np.asarray(cells, dtype=np.intp)))
    if reached:
        parts.append(target.q_goal_rad[None])
    return np.concatenate(parts, axis=0)


def check_between(
    target: SceneTarget, result: PlanResult, *, spacing_m: float = DEFAULT_SPACING_M
) -> BetweenCells:
    """Sample every segment of a scene result's path and motion (see the module doc)."""
    from hdplan.planners import PLANNERS

    scene = target.scene
    path = waypoints(target, result.path, reached=result.success) if result.path else None
    spec = PLANNERS.get(result.planner)
    motion = None
    if spec is not None and spec.sensor_based and result.motion:
        reached = result.success and tuple(result.motion[-1]) == tuple(result.goal)
        motion = waypoints(target, result.motion, reached=reached)
    runs = [w for w in (path, motion) if w is not None and len(w) > 1]
    if not runs:
        return BetweenCells(0, 0, None, None, 0.0, (), 0, spacing_m)
    # distinct segments (a segment and its reverse are one)
    index: dict[bytes, int] = {}
    ends: list[tuple[RealArray, RealArray]] = []
    steps_of: list[list[int]] = []
    for w in runs:
        ids = []
        for a, b in itertools.pairwise(w):
            key = min(a.tobytes() + b.tobytes(), b.tobytes() + a.tobytes())
            if key not in index:
                index[key] = len(ends)
                ends.append((a, b))
            ids.append(index[key])
        steps_of.append(ids)
    hit, depth, pairs, nsamples, proved = _sample_segments(scene, ends, spacing_m)
    first = []
    for ids in steps_of:
        bad = [i for i, s in enumerate(ids) if hit[s]]
        first.append(bad[0] if bad else None)
    return BetweenCells(
        segments=len(ends),
        colliding=int(hit.sum()),
        first_colliding_step=first[0] if path is not None and len(path) > 1 else None,
        first_colliding_motion_step=first[-1] if motion is not None and len(motion) > 1 else None,
        max_penetration_m=depth,
        geoms=tuple(sorted(pairs)),
        samples=nsamples,
        spacing_m=spacing_m,
        certified_segments=proved,
    )


def _steps(scene: Scene, a: RealArray, b: RealArray) -> RealArray:
    """b - a, the short way round on circular axes [rad]."""
    return circular_steps((b - a)[None], scene.periodic)[0]


#: Segments from which :func:`certified_segments` loads the compiled certificate when
#: it is not loaded yet: below it, the Python passes (~30-90 us a box against ~4 us)
#: cost less than loading it from numba's cache (0.1-0.3 s), let alone compiling it.
COMPILED_SEGMENTS = 5000


def certified_segments(scene: Scene, ends: list[tuple[RealArray, RealArray]]) -> BoolArray:
    """Which segments a certificate proves collision free, (k,) bool.

    A segment from a to b lies in the box centred at its midpoint with half-widths
    |b - a| / 2; :class:`hdplan.mujoco.certify.Certifier` (depth 0) certifies such boxes in
    batches, one batch per pattern of half-widths. All False where the scene cannot be
    certified (a plane on a moving body, flexes). Fewer than :data:`COMPILED_SEGMENTS`
    segments take the Python passes (the same answers) unless the compiled certificate
    is loaded already: a centre-mode plan then neither compiles it on a first run nor
    loads it from numba's cache.
    """
    from hdplan.errors import SceneError

    out = np.zeros(len(ends), dtype=bool)
    if not ends:
        return out
    try:
        certifier = scene.certifier()
    except SceneError:
        return out
    deltas = np.stack([_steps(scene, a, b) for a, b in ends])
    mids = np.stack([a for a, _ in ends]) + deltas / 2
    halves = np.abs(deltas) / 2
    compiled = len(ends) >= COMPILED_SEGMENTS or certifier.kernel_loaded()
    for idx in _same_half_widths(halves):
        _, obs = certifier.classify(mids[idx], halves[idx[0]], depth=0, compiled=compiled)
        out[idx] = ~obs
    return out


def _same_half_widths(halves: RealArray) -> list[npt.NDArray[np.intp]]:
    """The rows of (k, m) ``halves`` grouped by value: each group's row indices."""
    _, inverse = np.unique(halves, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)  # flat, whatever shape this NumPy gives it
    return [np.flatnonzero(inverse == g) for g in np.unique(inverse)]


def _sample_segments(
    scene: Scene, ends: list[tuple[RealArray, RealArray]], spacing_m: float
) -> tuple[npt.NDArray[np.bool_], float, set[tuple[str, str]], int, int]:
    """Check each segment: a certificate where it holds, else dense samples; (colliding
    per segment, deepest [m], geom pairs, samples, segments certified)."""
    clean = certified_segments(scene, ends)
    todo = np.flatnonzero(~clean)
    hit = np.zeros(len(ends), dtype=bool)
    proved = int(clean.sum())
    if not todo.size:
        return hit, 0.0, set(), 0, proved
    sub, deepest, pairs, n = _dense_segments(scene, [ends[i] for i in todo], spacing_m)
    hit[todo] = sub
    return hit, deepest, pairs, n, proved


def _sample_counts(
    scene: Scene, ends: list[tuple[RealArray, RealArray]], spacing_m: float
) -> tuple[list[RealArray], npt.NDArray[np.intp]]:
    """Each segment's step b - a and its number of samples: its bound's largest travel
    over ``spacing_m``, within [MIN_SAMPLES, MAX_SAMPLES]."""
    m = scene.collision_model
    d = mujoco.MjData(m)
    d.qpos[:] = scene.hold_qpos
    bound = CellBound(m, scene.joint_ids)
    n = len(ends)
    deltas = [_steps(scene, a, b) for a, b in ends]
    # The midpoints' frames, for the bound; then the bound once per pattern of
    # half-widths (a path's steps share a few), elementwise as for one segment.
    frames = (np.empty((n, m.ngeom, 3)), np.empty((n, m.ngeom, 9)),
              np.empty((n, m.njnt, 3)), np.empty((n, m.njnt, 3)))  # fmt: skip
    for i, ((a, _), delta) in enumerate(zip(ends, deltas, strict=True)):
        d.qpos[scene.qpos_adr] = a + delta / 2
        mujoco.mj_kinematics(m, d)
        for out, now in zip(frames, (d.geom_xpos, d.geom_xmat, d.xanchor, d.xaxis), strict=True):
            out[i] = now
    halves = np.abs(np.asarray(deltas, dtype=np.float64).reshape(n, -1)) / 2
    travel = np.zeros(n)
    for idx in _same_half_widths(halves):
        xpos, xmat, anchor, axis = (f[idx] for f in frames)
        part = bound.contributions(xpos, xmat, anchor, axis, halves[idx[0]])
        if part.size:
            travel[idx] = part.sum(axis=1).max(axis=1) * 2
    counts = np.empty(n, dtype=np.intp)
    for i in range(n):
        counts[i] = min(MAX_SAMPLES, max(MIN_SAMPLES, math.ceil(float(travel[i]) / spacing_m)))
    return deltas, counts


def _dense_segments(
    scene: Scene, ends: list[tuple[RealArray, RealArray]], spacing_m: float
) -> tuple[npt.NDArray[np.bool_], float, set[tuple[str, str]], int]:
    """Sample each segment; (colliding per segment, deepest [m], geom pairs, samples)."""
    deltas, counts = _sample_counts(scene, ends, spacing_m)
    rows = [a[None] for a, _ in ends]  # each segment's start, then its samples to its end
    for (a, _), delta, k in zip(ends, deltas, counts, strict=True):
        t = np.arange(1, k + 1, dtype=np.float64)[:, None] / k
        rows.append(a + t * delta)
    q = np.concatenate(rows, axis=0)
    owner = np.concatenate([np.arange(len(ends)), np.repeat(np.arange(len(ends)), counts)])
    collides = scene.in_collision_many(q)
    hit = np.zeros(len(ends), dtype=bool)
    hit[owner[collides]] = True
    bad = np.flatnonzero(collides)
    if len(bad) > MAX_MEASURED:
        bad = bad[np.linspace(0, len(bad) - 1, MAX_MEASURED).astype(np.intp)]
    deepest = 0.0
    pairs: set[tuple[str, str]] = set()
    for i in bad.tolist():
        for g1, g2, dist in scene.contacts(q[i]):
            pairs.add((g1, g2))
            deepest = max(deepest, scene.margin - dist)
    return hit, deepest, pairs, len(q)


def between_warning(target: SceneTarget, found: BetweenCells) -> str:
    """The line a run prints when a segment collides: what, where, and the fix
    (certified cells, with the refinement depth at which start and goal certify)."""
    from hdplan.errors import SceneError
    from hdplan.mujoco.cellmode import default_certify_depth

    fix = "plan with --cells certified"
    if target.settings.get("cells") == "certified":
        return f"{found.describe()}; certified cells should never do this: please report it"
    try:
        certifier = target.scene.certifier()
    except SceneError as e:
        return f"{found.describe()}; certified cells would avoid it, but: {e}"
    half = target.grid.cell_size / 2
    ends = (target.start, target.goal)
    # Two cells: the Python passes, unless the compiled certificate is loaded already
    # (a centre run's first run would otherwise compile it for this line, 10 s).
    compiled = certifier.kernel_loaded()
    need = [certifier.depth_needed(target.grid.centre(c), half, compiled=compiled) for c in ends]
    default = default_certify_depth(target.scene.ndim)
    if all(k is not None for k in need):
        k = max(k for k in need if k is not None)
        fix += (
            " (start and goal certify at its default depth)"
            if k <= default
            else f" --certify-depth {k} (start and goal certify at that depth)"
        )
    else:
        fix += (
            f" and a finer --resolution (start or goal does not certify at l = "
            f"{target.resolution} at any depth tried)"
        )
    return f"{found.describe()}; {fix}"


def colliding_segments(
    scene: Scene, waypoints_rad: npt.ArrayLike, *, spacing_m: float = DEFAULT_SPACING_M
) -> npt.NDArray[np.bool_]:
    """Which straight segments between consecutive waypoints collide, (k - 1,) bool,
    sampled as :func:`check_between` samples them (what renders and the viewer mark).

    Args:
      waypoints_rad: (k, m) float [rad].
    """
    w = np.asarray(waypoints_rad, dtype=np.float64)
    if len(w) < 2:
        return np.zeros(0, dtype=bool)
    hit = _sample_segments(scene, list(itertools.pairwise(w)), spacing_m)[0]
    return hit


def marked_frames(
    scene: Scene, times: npt.ArrayLike, waypoints_rad: npt.ArrayLike, waypoint_times: npt.ArrayLike
) -> npt.NDArray[np.bool_]:
    """(T,) bool: the frames of a replay that lie on a colliding segment.

    Args:
      times: (T,) the frames' times [s]; waypoints_rad: (k, m) [rad] reached at
        waypoint_times (k,) [s].
    """
    t = np.asarray(times, dtype=np.float64)
    wt = np.asarray(waypoint_times, dtype=np.float64)
    hit = colliding_segments(scene, waypoints_rad)
    if not hit.any():
        return np.zeros(len(t), dtype=bool)
    seg = np.clip(np.searchsorted(wt, t, side="right") - 1, 0, len(hit) - 1)
    on = hit[seg]
    # a frame exactly on a waypoint also belongs to the segment that ends there
    end = np.clip(np.searchsorted(wt, t, side="left") - 1, 0, len(hit) - 1)
    return np.asarray(on | (hit[end] & np.isin(t, wt)), dtype=bool)
