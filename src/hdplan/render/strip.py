"""Fig. 11 of the paper: the manipulator's poses along a path, in one picture.

A few poses, evenly spaced along the trajectory by joint-space arc length, are
drawn in one MuJoCo scene: the last opaque, the earlier ones as translucent
ghosts (their geoms added with ``mjv_addGeoms`` and alpha scaled, fainter the
earlier), with the end effector's trace (a chain of thin capsules through its
positions at every trajectory sample). Drawing everything in one scene keeps
depth right: a ghost behind an obstacle is hidden by it, as in a photograph.

The free camera is fitted to the volume the arm sweeps along the trajectory
(:func:`hdplan.render.renderer.fit_camera` on the corners of the arm's geoms'
bounding boxes at every sample): the swept poses span 85 % of the picture's
width or height and nothing of them is cut off. A scene camera, or a free camera
with its distance or look-at point given, is used as given.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import UnknownName
from hdplan.render._files import save_png
from hdplan.render.motion import full_qpos
from hdplan.render.renderer import ArmRenderer, CameraSpec, fitted_camera
from hdplan.render.replay import Trajectory

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "TRACE_COLOURS",
    "contrasting_colour",
    "end_effector_positions",
    "pick_poses",
    "render_strip",
    "resolve_end_effector",
    "strip_camera",
]


def resolve_end_effector(model: mujoco.MjModel, ee: str | None = None) -> tuple[str, int]:
    """Which point is the end effector: ("site" | "body", id).

    Args:
      model: The model.
      ee: A site or body name (sites first). None: the first site on the
        deepest moving body, else that body's origin.
    """
    import mujoco

    if ee is not None:
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ee)
        if site >= 0:
            return "site", site
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ee)
        if body >= 0:
            return "body", body
        names = [model.site(i).name for i in range(model.nsite)]
        names += [model.body(i).name for i in range(model.nbody)]
        raise UnknownName("end-effector site or body", ee, [n for n in names if n])
    parent = np.asarray(model.body_parentid)
    depth = np.zeros(model.nbody, dtype=int)
    for b in range(1, model.nbody):  # parents come before children in MuJoCo's order
        depth[b] = depth[parent[b]] + 1
    moving = np.asarray(model.body_weldid) != 0
    if not moving.any():
        return "body", int(np.argmax(depth))
    deepest = int(np.argmax(np.where(moving, depth, -1)))
    sites = np.flatnonzero(np.asarray(model.site_bodyid) == deepest)
    if sites.size:
        return "site", int(sites[0])
    return "body", deepest


def end_effector_positions(
    model: mujoco.MjModel, qpos_rows: npt.ArrayLike, *, ee: str | None = None
) -> npt.NDArray[np.float64]:
    """(T, 3) float: world position of the end effector at each configuration [m].

    Args:
      model: The model.
      qpos_rows: (T, nq) float, configurations.
      ee: As for :func:`resolve_end_effector`.
    """
    import mujoco

    kind, index = resolve_end_effector(model, ee)
    rows = np.asarray(qpos_rows, dtype=np.float64).reshape(-1, model.nq)
    data = mujoco.MjData(model)
    out = np.empty((len(rows), 3))
    for i, q in enumerate(rows):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)  # positions only
        out[i] = data.site_xpos[index] if kind == "site" else data.xpos[index]
    return out


#: The colours a trace may take (RGBA), in order of preference on a tie.
TRACE_COLOURS: tuple[tuple[float, float, float, float], ...] = (
    (0.1, 0.35, 0.95, 1.0),  # blue
    (0.95, 0.1, 0.65, 1.0),  # magenta
    (1.0, 0.85, 0.0, 1.0),  # yellow
    (0.0, 0.8, 0.3, 1.0),  # green
    (0.0, 0.85, 0.95, 1.0),  # cyan
    (0.9, 0.1, 0.1, 1.0),  # red
    (1.0, 0.5, 0.0, 1.0),  # orange
)


def contrasting_colour(
    image: npt.ArrayLike, candidates: Sequence[tuple[float, float, float, float]] = TRACE_COLOURS
) -> tuple[float, float, float, float]:
    """The candidate colour farthest from the colours of a picture.

    For each candidate, the distance (RGB, 0-255) to the picture's pixels that are
    nearest to it, at the 2nd percentile (so that a colour covering 2 % of the
    picture, a floor or a link, counts and a few odd pixels do not); the largest
    wins, the first on a tie.

    Args:
      image: (H, W, 3) uint8, e.g. the scene rendered without the trace.
    """
    px = np.asarray(image, dtype=np.float64).reshape(-1, 3)
    if len(px) > 20_000:
        px = px[:: len(px) // 20_000]
    best, score = candidates[0], -1.0
    for c in candidates:
        d = np.linalg.norm(px - 255.0 * np.asarray(c[:3]), axis=1)
        s = float(np.percentile(d, 2.0))
        if s > score + 1e-9:
            best, score = c, s
    return best


def pick_poses(q_rad: npt.ArrayLike, n_poses: int) -> npt.NDArray[np.intp]:
    """Indices of ``n_poses`` samples evenly spaced by joint-space arc length.

    Args:
      q_rad: (T, m) float, a trajectory [rad].
      n_poses: How many, >= 1; the first and last samples are always included
        (when n_poses >= 2).

    Returns:
      (k,) int, increasing, unique (k < n_poses when the trajectory is too short).
    """
    q = np.asarray(q_rad, dtype=np.float64)
    if n_poses < 1:
        raise ValueError(f"n_poses must be >= 1, got {n_poses}")
    if len(q) == 1 or n_poses == 1:
        return np.array([len(q) - 1], dtype=np.intp)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    if arc[-1] <= 0:
        return np.array([len(q) - 1], dtype=np.intp)
    targets = np.linspace(0.0, arc[-1], n_poses)
    idx = np.searchsorted(arc, targets, side="left").clip(0, len(q) - 1)
    idx[0], idx[-1] = 0, len(q) - 1
    return np.unique(idx).astype(np.intp)


#: The camera a strip uses: ``camera`` fitted to the swept volume where it leaves room;
#: the videos use the same function (:func:`hdplan.render.renderer.fitted_camera`).
strip_camera = fitted_camera


def render_strip(
    source: Any,
    q_traj_rad: Trajectory | npt.ArrayLike,
    out_path: str | os.PathLike[str] | None = None,
    *,
    n_poses: int = 6,
    ee: str | None = None,
    width: int = 800,
    height: int = 600,
    camera: CameraSpec = None,
    quality: bool | None = True,
    backend: str | None = None,
    ghost_alpha: tuple[float, float] = (0.15, 0.5),
    ghost_tint: tuple[float, float, float] | None = None,
    trace: bool = True,
    trace_rgba: tuple[float, float, float, float] | None = None,
    trace_radius: float | None = None,
    qpos_adr: Sequence[int] | npt.ArrayLike | None = None,
    hold_qpos: npt.ArrayLike | None = None,
) -> npt.NDArray[np.uint8]:
    """Fig. 11: ghosted poses along a trajectory and the end effector's trace, as a PNG.

    Args:
      source: An ``MjModel`` or a :class:`hdplan.render.motion.PosedModel` (see
        :func:`hdplan.render.motion.full_qpos`).
      q_traj_rad: (T, m) float [rad] or a :class:`Trajectory`: the motion shown.
      out_path: A ``.png`` file to write (atomically), or None to only return the image.
      n_poses: Poses drawn, the last one opaque.
      ee: End-effector site or body name (see :func:`resolve_end_effector`).
      width, height: Image size [pixels].
      camera: As for :class:`ArmRenderer`; a free one is fitted to the swept
        volume (:func:`strip_camera`).
      backend: As for :class:`ArmRenderer`.
      quality: As for :class:`ArmRenderer`; default True (one frame: shadows
        and anti-aliasing are cheap here).
      ghost_alpha: Alpha of the first and of the last ghost; linear between.
      ghost_tint: Blend ghosts' colours toward this RGB, or None.
      trace: Draw the end effector's trace.
      trace_rgba, trace_radius: As for :meth:`ArmRenderer.render_overlay`; the
        colour by default the one of :data:`TRACE_COLOURS` farthest from the
        picture's own colours (:func:`contrasting_colour`: no blue trace on a blue
        floor).
      qpos_adr, hold_qpos: As for :func:`hdplan.render.motion.full_qpos`.

    Returns:
      (height, width, 3) uint8, the picture.
    """
    model, rows = full_qpos(source, q_traj_rad, qpos_adr=qpos_adr, hold_qpos=hold_qpos)
    q = q_traj_rad.q_rad if isinstance(q_traj_rad, Trajectory) else np.asarray(q_traj_rad)
    picks = pick_poses(np.atleast_2d(q), n_poses)
    ghosts = rows[picks[:-1]]
    alphas = np.linspace(ghost_alpha[0], ghost_alpha[1], len(ghosts))
    points = end_effector_positions(model, rows, ee=ee) if trace else None
    with ArmRenderer(
        model,
        width=width,
        height=height,
        camera=strip_camera(model, rows, camera, width=width, height=height),
        quality=quality,
        backend=backend,
        frame_qpos=rows,
    ) as renderer:
        if trace and trace_rgba is None:
            trace_rgba = contrasting_colour(renderer.render(rows[picks[-1]]))
        image = renderer.render_overlay(
            rows[picks[-1]],
            ghosts=ghosts,
            ghost_alpha=alphas,
            ghost_tint=ghost_tint,
            trace=points,
            trace_rgba=TRACE_COLOURS[0] if trace_rgba is None else trace_rgba,
            trace_radius=trace_radius,
        )
    if out_path is not None:
        save_png(image, out_path)
    return image
