"""Replay: a sequence of cells becomes a timed joint trajectory through the cell centres.

A cell's joint value is its centre, θ = θmin + (k + 0.5)·Δ with Δ = (θmax - θmin)/2^l
(docs/design.md, 1; :func:`hdplan.jointgrid.cell_centres`). The robot moves between
consecutive waypoints along a straight line in joint space (linear interpolation),
each segment taking as long as its largest joint displacement needs at the given
joint speed (max-joint-displacement timing: the slowest joint sets the pace, the
others are slowed to arrive together).
The trajectory is then sampled at a frame rate, first and last samples exactly at
the start and goal configurations.

Pass a result's ``path`` to replay the selected path, or its ``motion`` to replay
everything the robot did, back-and-forth included. No MuJoCo needed here: the
functions take arrays or a :class:`hdplan.jointgrid.JointGrid`, never a scene.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError
from hdplan.jointgrid import JointGrid, cell_centres

# The most samples a replay trajectory holds (a safety net: the callers check their
# own limits first, e.g. hdplan.render.outputs.MAX_FRAMES).
MAX_SAMPLES = 10_000_000

__all__ = [
    "Trajectory",
    "cell_centers",
    "grid_trajectory",
    "qpos_from_q",
    "scene_trajectory",
    "trajectory_from_cells",
    "trajectory_from_waypoints",
]

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A joint trajectory sampled at a frame rate.

    Attributes:
      times: (T,) float, sample times [s], from 0 to ``duration``.
      q_rad: (T, m) float, joint angles at each sample [rad].
      waypoints_rad: (K, m) float, the configurations passed through [rad]
        (consecutive duplicates removed).
      waypoint_times: (K,) float, when each waypoint is reached [s].
      fps: Sample rate [frames/s].
    """

    times: FloatArray
    q_rad: FloatArray
    waypoints_rad: FloatArray
    waypoint_times: FloatArray
    fps: float

    @property
    def duration(self) -> float:
        """Time from the first to the last waypoint [s]."""
        return float(self.waypoint_times[-1])

    def __len__(self) -> int:
        return int(self.q_rad.shape[0])


def cell_centers(
    cells: npt.ArrayLike, *, ranges_rad: npt.ArrayLike, resolution: int | Sequence[int]
) -> FloatArray:
    """Joint angles of cell centres: θ = θmin + (k + 0.5)·(θmax - θmin)/2^l.

    Args:
      cells: (K, m) int, cell indices.
      ranges_rad: (m, 2) float, [θmin, θmax] per planned joint [rad].
      resolution: l, the grid has 2^l cells per axis; or one l per axis.

    Returns:
      (K, m) float, joint angles [rad].
    """
    idx = np.asarray(cells)
    ranges = np.asarray(ranges_rad, dtype=np.float64)
    if ranges.ndim != 2 or ranges.shape[1] != 2:
        raise ValueError(f"ranges_rad must be (m, 2) [rad], got shape {ranges.shape}")
    m = ranges.shape[0]
    if idx.ndim != 2 or idx.shape[1] != m:
        raise ValueError(
            f"cells must be (K, {m}) to match ranges_rad's {m} joints, got shape {idx.shape}"
        )
    if idx.size and not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"cells must be integer indices, got dtype {idx.dtype}")
    levels = np.broadcast_to(np.asarray(resolution, dtype=np.int64), (m,))
    if np.any(levels < 0):
        raise ValueError(f"resolution must be >= 0, got {resolution}")
    n = np.left_shift(1, levels)
    if idx.size and (np.any(idx < 0) or np.any(idx >= n)):
        raise ValueError(f"cells out of the grid: indices must lie in [0, {n.tolist()})")
    return cell_centres(ranges[:, 0], (ranges[:, 1] - ranges[:, 0]) / n, idx)


def trajectory_from_waypoints(
    waypoints_rad: npt.ArrayLike,
    *,
    joint_speed: float | npt.ArrayLike,
    fps: float,
) -> Trajectory:
    """Time a joint-space polyline by max-joint-displacement timing and sample it.

    Args:
      waypoints_rad: (K, m) float, configurations to pass through, K >= 1 [rad].
      joint_speed: Joint speed limit [rad/s], one value or (m,) per joint. Each
        segment lasts max_j |Δq_j| / speed_j.
      fps: Sample rate [frames/s].

    Returns:
      Samples at t = 0, 1/fps, 2/fps, ... and a last sample exactly at the end, so
      ``q_rad[0]`` and ``q_rad[-1]`` equal the first and last waypoints.
    """
    wp = np.asarray(waypoints_rad, dtype=np.float64)
    if wp.ndim != 2 or wp.shape[0] < 1:
        raise ValueError(f"waypoints_rad must be (K, m) with K >= 1, got shape {wp.shape}")
    if not np.all(np.isfinite(wp)):
        raise ValueError("waypoints_rad contains NaN or infinite values")
    speed = np.broadcast_to(np.asarray(joint_speed, dtype=np.float64), (wp.shape[1],))
    if not np.all(np.isfinite(speed)) or np.any(speed <= 0):
        raise ValueError(f"joint_speed must be > 0 [rad/s], got {joint_speed!r}")
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps must be > 0 [frames/s], got {fps}")

    # Standing still between two samples is not a segment (np.interp needs
    # strictly increasing knot times).
    steps = np.abs(np.diff(wp, axis=0))
    moving = np.ones(wp.shape[0], dtype=bool)
    moving[1:] = np.any(steps > 0, axis=1)
    wp = wp[moving]
    with np.errstate(over="ignore"):  # a tiny speed: inf, refused below
        durations = np.max(np.abs(np.diff(wp, axis=0)) / speed, axis=1, initial=0.0)
    knot_t = np.concatenate([[0.0], np.cumsum(durations)])
    total = float(knot_t[-1])

    if not total * fps <= MAX_SAMPLES:  # also inf: a joint speed of 1e-308
        raise RenderError(
            f"the replay would take {total:.3g} s, {total * fps:.3g} samples at {fps:g} fps "
            f"(more than {MAX_SAMPLES:,}): raise --joint-speed or lower --fps"
        )
    times = np.arange(int(np.floor(total * fps + 1e-9)) + 1, dtype=np.float64) / fps
    if total - times[-1] > 1e-9:
        times = np.append(times, total)
    times[-1] = total
    if wp.shape[0] == 1:
        q = np.repeat(wp, times.shape[0], axis=0)
    else:
        q = np.stack([np.interp(times, knot_t, wp[:, j]) for j in range(wp.shape[1])], axis=1)
    q[0], q[-1] = wp[0], wp[-1]
    return Trajectory(times=times, q_rad=q, waypoints_rad=wp, waypoint_times=knot_t, fps=fps)


def trajectory_from_cells(
    cells: Sequence[Sequence[int]] | npt.ArrayLike,
    *,
    ranges_rad: npt.ArrayLike,
    resolution: int | Sequence[int],
    joint_speed: float | npt.ArrayLike,
    fps: float,
    q_start_rad: npt.ArrayLike | None = None,
    q_goal_rad: npt.ArrayLike | None = None,
) -> Trajectory:
    """The joint trajectory through a sequence of cells' centres.

    Args:
      cells: (K, m) int, K >= 1: a result's ``path`` (start to goal) or its
        ``motion`` (everything the robot passed, backtracking included).
      ranges_rad: (m, 2) float, [θmin, θmax] per planned joint [rad] (``scene.ranges``).
      resolution: l, 2^l cells per axis (or one l per axis).
      joint_speed: Joint speed limit [rad/s], one value or (m,).
      fps: Sample rate [frames/s].
      q_start_rad: (m,) float, the exact start configuration [rad]; replaces the
        first cell's centre. None: the centre.
      q_goal_rad: (m,) float, the exact goal configuration [rad]; replaces the last
        cell's centre. None: the centre.

    Returns:
      The sampled trajectory; ``q_rad[0] == q_start_rad``, ``q_rad[-1] == q_goal_rad``.
    """
    idx = np.asarray(cells)
    if idx.ndim != 2 or idx.shape[0] < 1:
        raise ValueError(f"cells must be a non-empty (K, m) sequence of cells, got {idx.shape}")
    wp = cell_centers(idx, ranges_rad=ranges_rad, resolution=resolution)
    wp = _replace_ends(wp, q_start_rad, q_goal_rad)
    return trajectory_from_waypoints(wp, joint_speed=joint_speed, fps=fps)


def grid_trajectory(
    grid: JointGrid,
    cells: Sequence[Sequence[int]] | npt.ArrayLike,
    *,
    joint_speed: float | npt.ArrayLike,
    fps: float,
    q_start_rad: npt.ArrayLike | None = None,
    q_goal_rad: npt.ArrayLike | None = None,
) -> Trajectory:
    """:func:`trajectory_from_cells` on a grid, circular axes joined the short way round.

    On the grid's circular axes (``grid.periodic``) consecutive waypoints are
    joined the short way round: a move across the seam from 179 deg to -179 deg
    turns 2 deg, not 358 deg (the angles are unwrapped).

    Args:
      grid: The grid the cells are on (``scene.grid(l)``).
      cells: (K, m) int, a result's ``path`` or ``motion``.
      joint_speed, fps, q_start_rad, q_goal_rad: As for :func:`trajectory_from_cells`.
    """
    idx = np.asarray(cells)
    if idx.ndim != 2 or idx.shape[0] < 1:
        raise ValueError(f"cells must be a non-empty (K, m) sequence of cells, got {idx.shape}")
    wp = grid.centres(idx.astype(np.intp))
    wp = _replace_ends(wp, q_start_rad, q_goal_rad)
    periodic = np.asarray(grid.periodic, dtype=bool)
    if periodic.any():
        wp[:, periodic] = np.unwrap(wp[:, periodic], period=2 * np.pi, axis=0)
    return trajectory_from_waypoints(wp, joint_speed=joint_speed, fps=fps)


class HasGrid(Protocol):
    """What :func:`scene_trajectory` takes: anything that hands out its grid (a Scene)."""

    def grid(self, resolution: int) -> JointGrid: ...


def scene_trajectory(
    scene: HasGrid,
    cells: Sequence[Sequence[int]] | npt.ArrayLike,
    *,
    resolution: int,
    **options: Any,
) -> Trajectory:
    """``grid_trajectory(scene.grid(resolution), cells, **options)``, kept for its callers.

    Args:
      scene: Anything with ``grid(l) -> JointGrid`` (a :class:`hdplan.Scene`).
      cells: As for :func:`grid_trajectory`.
      resolution: l, 2^l cells per axis.
      options: :func:`grid_trajectory`'s keywords (``joint_speed``, ``fps``,
        ``q_start_rad``, ``q_goal_rad``), passed on as they are.
    """
    return grid_trajectory(scene.grid(resolution), cells, **options)


def _replace_ends(
    wp: FloatArray, q_start_rad: npt.ArrayLike | None, q_goal_rad: npt.ArrayLike | None
) -> FloatArray:
    """Put the exact start and goal configurations in place of the end cells' centres."""
    m = wp.shape[1]
    for name, q in (("q_start_rad", q_start_rad), ("q_goal_rad", q_goal_rad)):
        if q is not None and np.shape(q) != (m,):
            raise ValueError(f"{name} must be ({m},) [rad], got shape {np.shape(q)}")
    if q_start_rad is not None and q_goal_rad is not None and wp.shape[0] == 1:
        return np.stack([np.asarray(q_start_rad, float), np.asarray(q_goal_rad, float)])
    wp = wp.copy()
    if q_start_rad is not None:
        wp[0] = np.asarray(q_start_rad, dtype=np.float64)
    if q_goal_rad is not None:
        wp[-1] = np.asarray(q_goal_rad, dtype=np.float64)
    return wp


def qpos_from_q(
    q_rad: npt.ArrayLike, *, hold_qpos: npt.ArrayLike, qpos_adr: Sequence[int] | npt.ArrayLike
) -> FloatArray:
    """Full ``qpos`` rows from planned-joint angles; every other coordinate held.

    Args:
      q_rad: (T, m) or (m,) float, planned joint angles [rad].
      hold_qpos: (nq,) float, the value of every coordinate not planned
        (``model.qpos0`` or a keyframe's qpos).
      qpos_adr: (m,) int, the qpos address of each planned joint
        (``model.jnt_qposadr[joint_id]``; hinge and slide joints only).

    Returns:
      (T, nq) float, or (nq,) for a single configuration.
    """
    q = np.asarray(q_rad, dtype=np.float64)
    hold = np.asarray(hold_qpos, dtype=np.float64)
    adr = np.asarray(qpos_adr, dtype=np.intp)
    if hold.ndim != 1:
        raise ValueError(f"hold_qpos must be (nq,), got shape {hold.shape}")
    if adr.ndim != 1 or q.shape[-1:] != adr.shape or q.ndim not in (1, 2):
        raise ValueError(
            f"q_rad must be (T, m) or (m,) with m = len(qpos_adr) = {adr.size}, got shape {q.shape}"
        )
    if adr.size and (adr.min() < 0 or adr.max() >= hold.size):
        raise ValueError(f"qpos_adr {adr.tolist()} out of range for nq = {hold.size}")
    out = np.broadcast_to(hold, (*q.shape[:-1], hold.size)).copy()
    out[..., adr] = q
    return out
