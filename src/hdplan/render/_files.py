"""Writing output files atomically: a temporary name in the same folder, then os.replace."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError
from hdplan.files import atomic_output

__all__ = ["PICTURE_SUFFIXES", "atomic_output", "save_image", "save_png"]

#: Picture formats written by :func:`save_image`, chosen by the file's suffix.
PICTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".svg", ".pdf")


def save_image(image: npt.ArrayLike, out_path: str | os.PathLike[str]) -> Path:
    """Write an (H, W, 3) or (H, W) uint8 image atomically, in the format of its suffix.

    PNG, JPEG (quality 95) and PDF through Pillow; SVG through matplotlib (the image
    embedded at its own size).

    Raises:
      RenderError: Another suffix (the message lists :data:`PICTURE_SUFFIXES`).
    """
    from PIL import Image

    arr = np.asarray(image)
    if arr.dtype != np.uint8 or arr.ndim not in (2, 3):
        raise ValueError(f"image must be an (H, W[, 3]) uint8 array, got {arr.dtype} {arr.shape}")
    out = Path(out_path)
    suffix = out.suffix.lower()
    if suffix not in PICTURE_SUFFIXES:
        raise RenderError(
            f"cannot write a picture as {out.suffix or 'a file without suffix'} ({out}); "
            f"use one of {', '.join(PICTURE_SUFFIXES)}"
        )
    with atomic_output(out) as tmp:
        if suffix == ".svg":
            _save_svg(arr, tmp)
        else:
            fmt = {".png": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".pdf": "PDF"}[suffix]
            extra = {"quality": 95} if fmt == "JPEG" else {}
            Image.fromarray(arr).convert("RGB" if fmt != "PNG" else None).save(
                tmp, format=fmt, **extra
            )
    return out


def save_png(image: npt.ArrayLike, out_path: str | os.PathLike[str]) -> Path:
    """Write an (H, W, 3) or (H, W) uint8 image as a picture; the suffix picks the format
    (kept under its old name; see :func:`save_image`)."""
    return save_image(image, out_path)


def _save_svg(arr: npt.NDArray[np.uint8], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    h, w = arr.shape[:2]
    dpi = 100
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    fig.figimage(arr, cmap="gray" if arr.ndim == 2 else None, vmin=0, vmax=255)
    fig.savefig(path, format="svg", dpi=dpi)
