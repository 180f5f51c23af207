"""Motion videos: a joint trajectory rendered frame by frame and encoded to MP4 or GIF.

The functions here take an ``MjModel`` with the planned joints' qpos addresses
and the hold pose (arrays), or full (T, nq) qpos rows. For their older callers they
also take a :class:`PosedModel` (a :class:`hdplan.Scene` is one), whose three arrays
are read once; nothing here calls back into a scene.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from hdplan.render.renderer import ArmRenderer, CameraSpec, fitted_camera
from hdplan.render.replay import Trajectory, qpos_from_q
from hdplan.render.video import write_video

if TYPE_CHECKING:
    import mujoco

__all__ = ["PosedModel", "full_qpos", "render_frames", "render_motion_video"]

Frame = npt.NDArray[np.uint8]


class PosedModel(Protocol):
    """A model, the pose that holds its other joints, and the planned joints' addresses."""

    @property
    def model(self) -> mujoco.MjModel: ...

    @property
    def hold_qpos(self) -> npt.NDArray[np.float64]:
        """(nq,) float, the full qpos every configuration starts from."""
        ...

    @property
    def qpos_adr(self) -> npt.NDArray[np.intp]:
        """(m,) int, the planned joints' addresses in qpos."""
        ...


def full_qpos(
    source: Any,
    q_traj_rad: Trajectory | npt.ArrayLike,
    *,
    qpos_adr: Sequence[int] | npt.ArrayLike | None = None,
    hold_qpos: npt.ArrayLike | None = None,
) -> tuple[mujoco.MjModel, npt.NDArray[np.float64]]:
    """The model and full qpos rows for a planned-joint trajectory.

    Args:
      source: An ``MjModel``, or a :class:`PosedModel` (a Scene: its ``model``,
        ``hold_qpos`` and ``qpos_adr``).
      q_traj_rad: (T, m) float planned joint angles [rad], or a :class:`Trajectory`.
      qpos_adr: (m,) int, with a bare model: the qpos address of each planned
        joint. None: the trajectory must already be (T, nq).
      hold_qpos: (nq,) float, with a bare model: the other coordinates
        (default ``model.qpos0``).

    Returns:
      (model, (T, nq) float).
    """
    q = np.asarray(q_traj_rad.q_rad if isinstance(q_traj_rad, Trajectory) else q_traj_rad)
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    if q.ndim != 2 or q.shape[0] < 1:
        raise ValueError(f"q_traj_rad must be (T, m) with T >= 1, got shape {q.shape}")
    if not hasattr(source, "nq"):
        if not all(hasattr(source, a) for a in ("model", "hold_qpos", "qpos_adr")):
            raise TypeError(
                f"source must be an MjModel or have model, hold_qpos and qpos_adr (a Scene), "
                f"got {type(source).__name__}"
            )
        return source.model, qpos_from_q(q, hold_qpos=source.hold_qpos, qpos_adr=source.qpos_adr)
    model = source
    if qpos_adr is not None:
        hold = model.qpos0 if hold_qpos is None else hold_qpos
        return model, qpos_from_q(q, hold_qpos=hold, qpos_adr=qpos_adr)
    if q.shape[1] != model.nq:
        raise ValueError(
            f"q_traj_rad has {q.shape[1]} columns but the model has nq = {model.nq}; pass "
            "qpos_adr (model.jnt_qposadr of the planned joints) or a Scene"
        )
    return model, q


def render_frames(
    model: mujoco.MjModel,
    qpos_rows: npt.ArrayLike,
    *,
    width: int = 640,
    height: int = 480,
    camera: CameraSpec = None,
    quality: bool | None = None,
    backend: str | None = None,
    marked: npt.ArrayLike | None = None,
) -> Iterator[Frame]:
    """Render each row of ``qpos_rows``; a generator owning one :class:`ArmRenderer`.

    Args:
      model: The model.
      qpos_rows: (T, nq) float, full configurations.
      width, height, camera, quality, backend: As for :class:`ArmRenderer`.
      marked: (T,) bool, frames to mark as colliding (:func:`mark_frame`), or None.

    The default camera frames every row (:func:`default_camera`), so the view
    stays fixed and nothing leaves it.

    Yields:
      (height, width, 3) uint8 RGB frames.
    """
    rows = np.asarray(qpos_rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != model.nq:
        raise ValueError(f"qpos_rows must be (T, nq) = (T, {model.nq}), got shape {rows.shape}")
    with ArmRenderer(
        model,
        width=width,
        height=height,
        camera=camera,
        quality=quality,
        backend=backend,
        frame_qpos=rows,
    ) as renderer:
        flags = np.zeros(len(rows), dtype=bool) if marked is None else np.asarray(marked, bool)
        for row, flag in zip(rows, flags, strict=True):
            frame = renderer.render(row)
            yield mark_frame(frame) if flag else frame


#: The colour colliding frames are tinted toward, and their border's (RGB).
MARK_RGB = (230, 30, 30)


def mark_frame(frame: Frame, *, tint: float = 0.3, border: int | None = None) -> Frame:
    """A frame marked as colliding: tinted toward red, with a red border.

    Args:
      frame: (H, W, 3) uint8.
      tint: How far every pixel moves toward :data:`MARK_RGB`, in [0, 1].
      border: Border width [px]; default 1/60 of the smaller side, at least 2.
    """
    out = np.asarray(frame, dtype=np.float64)
    red = np.asarray(MARK_RGB, dtype=np.float64)
    out = out * (1.0 - tint) + red * tint
    b = max(2, min(out.shape[:2]) // 60) if border is None else border
    out[:b], out[-b:], out[:, :b], out[:, -b:] = red, red, red, red
    return np.asarray(np.round(out), dtype=np.uint8)


def render_motion_video(
    source: Any,
    q_traj_rad: Trajectory | npt.ArrayLike,
    out_path: str | os.PathLike[str],
    *,
    fps: float | None = None,
    width: int = 640,
    height: int = 480,
    camera: CameraSpec = None,
    quality: bool | None = None,
    backend: str | None = None,
    progress: bool | None = None,
    qpos_adr: Sequence[int] | npt.ArrayLike | None = None,
    hold_qpos: npt.ArrayLike | None = None,
    hold_s: float = 0.0,
    marked: npt.ArrayLike | None = None,
) -> Path:
    """Render a joint trajectory to an MP4 or GIF file (by suffix), atomically.

    Args:
      source: An ``MjModel`` (then see ``qpos_adr``) or a :class:`PosedModel`.
      q_traj_rad: (T, m) float [rad], or a :class:`Trajectory` (then ``fps``
        defaults to its rate).
      out_path: ``.mp4`` or ``.gif`` file; its folder must exist.
      fps: Frame rate [frames/s]; required unless ``q_traj_rad`` is a Trajectory.
      width, height: Frame size [pixels].
      camera, quality, backend: As for :class:`ArmRenderer`.
      progress: tqdm bar: True / False, or None for "only on a terminal".
      qpos_adr, hold_qpos: As for :func:`full_qpos`.
      hold_s: Show the first and the last pose this long [s] before and after the
        motion (whole frames, at least one more each when > 0).
      marked: (T,) bool, frames to mark as colliding (:func:`mark_frame`), or None;
        the held first and last poses are marked as those poses are.

    A free camera (None, or a :class:`FreeCamera` without distance and look-at
    point) is fitted to the volume the arm sweeps, as the strip's is
    (:func:`hdplan.render.renderer.fitted_camera`).

    Returns:
      The path written.
    """
    if fps is None:
        if not isinstance(q_traj_rad, Trajectory):
            raise ValueError("fps is required when q_traj_rad is an array (or pass a Trajectory)")
        fps = q_traj_rad.fps
    if not (np.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s must be a number >= 0 [s], got {hold_s}")
    model, rows = full_qpos(source, q_traj_rad, qpos_adr=qpos_adr, hold_qpos=hold_qpos)
    framed = fitted_camera(model, rows, camera, width=width, height=height)
    if hold_s > 0:
        n = max(1, round(hold_s * fps))
        rows = np.concatenate([np.repeat(rows[:1], n, axis=0), rows,
                               np.repeat(rows[-1:], n, axis=0)])  # fmt: skip
        if marked is not None:
            m = np.asarray(marked, dtype=bool)
            marked = np.concatenate([np.repeat(m[:1], n), m, np.repeat(m[-1:], n)])
    frames = render_frames(
        model, rows, width=width, height=height, camera=framed, quality=quality, backend=backend,
        marked=marked,
    )  # fmt: skip
    write_video(frames, out_path, fps=fps, total=len(rows), progress=progress)
    return Path(out_path)
