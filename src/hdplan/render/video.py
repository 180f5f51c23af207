"""Writing frames to MP4 (H.264 via imageio-ffmpeg) or GIF (pillow), atomically.

Frames are streamed: an iterator of (H, W, 3) uint8 images is consumed one frame
at a time, so a long motion never sits in memory. The file is written under a
temporary name in the same folder and moved into place only when complete
(:func:`hdplan.render._files.atomic_output`).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError
from hdplan.render._files import atomic_output

__all__ = ["VIDEO_SUFFIXES", "progress_enabled", "write_video"]

#: File suffixes :func:`write_video` knows.
VIDEO_SUFFIXES = (".mp4", ".gif")

Frame = npt.NDArray[np.uint8]


def progress_enabled(progress: bool | None) -> bool:
    """Whether to show a progress bar: as forced, or only when stderr is a terminal."""
    if progress is not None:
        return bool(progress)
    return sys.stderr is not None and sys.stderr.isatty()


def _check_frame(frame: Any, index: int, shape: tuple[int, ...] | None) -> Frame:
    arr = np.asarray(frame)
    if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(
            f"frame {index} must be an (H, W, 3) uint8 RGB image, got {arr.dtype} {arr.shape}"
        )
    if shape is not None and arr.shape != shape:
        raise ValueError(f"frame {index} has shape {arr.shape}, the first frame had {shape}")
    return arr


def _even(frame: Frame) -> Frame:
    """Pad odd sizes by one edge row/column: yuv420p needs even width and height."""
    h, w = frame.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return frame
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def write_video(
    frames: Iterable[npt.ArrayLike],
    path: str | os.PathLike[str],
    *,
    fps: float,
    total: int | None = None,
    progress: bool | None = None,
    quality: float = 8.0,
    loop: int = 0,
) -> int:
    """Write frames to an MP4 or GIF file, chosen by the suffix.

    MP4: H.264 (libx264), pixel format yuv420p (plays everywhere); odd sizes get
    one padded edge row/column, since yuv420p needs even sizes. GIF: one palette
    per frame (pillow); frame delay rounded to GIF's 10 ms; pillow merges a frame
    identical to the one before it into a longer delay.

    Args:
      frames: (H, W, 3) uint8 RGB images, all of one size (e.g. a generator).
      path: Output file, ``.mp4`` or ``.gif``; its folder must exist.
      fps: Frame rate [frames/s].
      total: Number of frames, for the progress bar (``len(frames)`` if it has one).
      progress: Show a tqdm progress bar: True / False, or None for "only when
        stderr is a terminal".
      quality: MP4 quality, 0 (worst) to 10 (best), imageio-ffmpeg's scale.
      loop: GIF loop count, 0 = forever.

    Returns:
      Number of frames written.

    Raises:
      ValueError: Unknown suffix, bad fps, no frames, or frames of mixed size or type.
      RenderError: The encoder failed (for MP4: the ffmpeg message).
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"unknown video format {out.suffix!r} for {str(out)!r}; use one of {VIDEO_SUFFIXES}"
        )
    if not np.isfinite(fps) or fps <= 0:
        raise ValueError(f"fps must be > 0 [frames/s], got {fps}")
    if total is None and hasattr(frames, "__len__"):
        total = len(frames)  # type: ignore[arg-type]

    from tqdm.auto import tqdm

    bar = tqdm(total=total, unit="frame", desc=out.name, disable=not progress_enabled(progress))
    with bar, atomic_output(out) as tmp:
        checked = _checked(frames, bar)
        if suffix == ".mp4":
            count = _write_mp4(checked, tmp, fps=fps, quality=quality)
        else:
            count = _write_gif(checked, tmp, fps=fps, loop=loop)
    return count


def _checked(frames: Iterable[npt.ArrayLike], bar: Any) -> Iterator[Frame]:
    shape: tuple[int, ...] | None = None
    for i, frame in enumerate(frames):
        arr = _check_frame(frame, i, shape)
        shape = arr.shape
        yield arr
        bar.update(1)


def _write_mp4(frames: Iterator[Frame], path: Path, *, fps: float, quality: float) -> int:
    import imageio.v2 as imageio

    first = next(frames, None)
    if first is None:
        raise ValueError("no frames to write")
    count = 0
    try:
        with _ffmpeg_dies_with_parent():
            writer = imageio.get_writer(
                path,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                quality=quality,
                macro_block_size=1,  # sizes are made even here; no rescaling by imageio
                ffmpeg_log_level="error",
            )
    except Exception as err:  # imageio raises plain RuntimeError/OSError
        raise RenderError(
            f"cannot start the MP4 encoder for {str(path)!r}: {err}. "
            "Install imageio-ffmpeg (`pip install imageio-ffmpeg`)"
        ) from err
    # Not `with writer`: imageio's __exit__ skips close() when the block raises,
    # and ffmpeg would then finish the file after it was removed. ffmpeg starts
    # with the first frame, so that is inside the patch too.
    try:
        with _ffmpeg_dies_with_parent():
            writer.append_data(_even(first))
        count = 1
        for frame in frames:
            writer.append_data(_even(frame))
            count += 1
    except OSError as err:  # ffmpeg died: imageio's message is ffmpeg's whole log
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        raise RenderError(
            f"the MP4 encoder (ffmpeg) failed writing {str(path)!r}: "
            f"{lines[-1] if lines else type(err).__name__}"
        ) from None
    finally:
        writer.close()
    return count


@contextlib.contextmanager
def _ffmpeg_dies_with_parent() -> Iterator[None]:
    """Start imageio-ffmpeg's ffmpeg so that it is killed when this process dies.

    imageio-ffmpeg starts ffmpeg in its own process group (``os.setpgrp``, so that
    Ctrl-C reaches only Python); a ``kill -9`` of this process then left ffmpeg
    writing on. On Linux the child also asks for SIGKILL when its parent dies
    (``prctl(PR_SET_PDEATHSIG)``). Elsewhere, or if imageio-ffmpeg changes, it
    starts as before.
    """
    try:
        from imageio_ffmpeg import _io
    except ImportError:
        yield
        return
    original = getattr(_io, "_popen_kwargs", None)
    if original is None or not sys.platform.startswith("linux"):
        yield
        return

    def popen_kwargs(*args: Any, **kwargs: Any) -> dict[str, Any]:
        out: dict[str, Any] = dict(original(*args, **kwargs))
        before = out.get("preexec_fn")

        def preexec() -> None:
            if before is not None:
                before()
            _die_with_parent()

        out["preexec_fn"] = preexec
        return out

    _io._popen_kwargs = popen_kwargs
    try:
        yield
    finally:
        _io._popen_kwargs = original


def _die_with_parent() -> None:
    """In a forked child: ask Linux for SIGKILL when the parent exits."""
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)


def _write_gif(frames: Iterator[Frame], path: Path, *, fps: float, loop: int) -> int:
    from PIL import Image

    first = next(frames, None)
    if first is None:
        raise ValueError("no frames to write")
    count = 1

    def rest() -> Iterator[Image.Image]:
        nonlocal count
        for frame in frames:
            count += 1
            yield Image.fromarray(frame)

    Image.fromarray(first).save(
        path,
        format="GIF",
        save_all=True,
        append_images=rest(),
        duration=max(10, round(1000.0 / fps / 10.0) * 10),
        loop=loop,
        optimize=False,
    )
    return count
