"""Fig. 10 of the paper: the 3-D configuration space, its obstacle, the visited cells, the path.

Route: matplotlib's 3-D axes on the Agg canvas, not a MuJoCo scene with the mesh.

- The figure is a plot of joint angles: it needs real axes with ticks and labels
  in degrees ("base_yaw [deg]"), a legend and a title, which matplotlib gives and
  a MuJoCo scene does not (it would need hand-made tick geoms and text labels).
- It needs no OpenGL, so it works on any machine, in CI, and for results loaded
  from files on a laptop without EGL or OSMesa.
- Its weakness is speed with many polygons, so the obstacle surface is
  simplified: marching cubes (``skimage.measure.marching_cubes``) of the lightly
  smoothed occupancy grid, with a step size raised until the mesh has at most
  ``max_faces`` triangles (a 128^3 map renders in about two seconds); the
  visited cells are subsampled to ``max_points`` markers. Faces are shaded by
  their normal (Lambert), as matplotlib does not light polygons itself.

Layering is fixed rather than depth-sorted (matplotlib sorts whole artists, not
polygons of different artists against each other): surface, then visited cells,
then the path on top, so the path is never hidden behind the translucent surface.
The visited cells are orange under a thinner path, so a dense path (HD-I's) does
not hide them; a close-up panel (``closeup=True``) shows them cell by cell.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.render._files import save_png

__all__ = ["obstacle_surface", "render_cspace"]

FloatArray = npt.NDArray[np.float64]


def _axis_values(
    shape: tuple[int, ...], ranges_rad: npt.ArrayLike | None
) -> tuple[FloatArray, FloatArray]:
    """Per-axis offset and scale mapping a (fractional) cell index to the plotted value.

    Plotted value = offset + index * scale: θ in degrees at the cell centre
    (θmin + (k + 0.5)Δ), or the index itself when no ranges are given.
    """
    m = len(shape)
    if ranges_rad is None:
        return np.zeros(m), np.ones(m)
    ranges = np.degrees(np.asarray(ranges_rad, dtype=np.float64))
    if ranges.shape != (m, 2):
        raise ValueError(f"ranges_rad must be ({m}, 2) [rad], got shape {ranges.shape}")
    delta = (ranges[:, 1] - ranges[:, 0]) / np.asarray(shape, dtype=np.float64)
    return ranges[:, 0] + 0.5 * delta, delta


def _seam_split(pts: FloatArray, cells: FloatArray, circular: npt.NDArray[np.bool_]) -> FloatArray:
    """Plotted points with a NaN row where consecutive cells jump across a seam."""
    if len(cells) < 2 or not circular.any():
        return pts
    jump = (np.abs(np.diff(cells, axis=0))[:, circular] > 1).any(axis=1)
    if not jump.any():
        return pts
    gaps = np.flatnonzero(jump) + 1
    return np.insert(pts, gaps, np.nan, axis=0)


def obstacle_surface(
    occupancy: npt.ArrayLike,
    *,
    max_faces: int = 20000,
    smooth: float = 0.7,
) -> tuple[FloatArray, npt.NDArray[np.intp]]:
    """The boundary of the Obs region as a triangle mesh in cell-index coordinates.

    The grid is padded with one layer of Free cells so the surface closes along
    the joint limits. Vertex coordinate k is the centre of cell k.

    Args:
      occupancy: (n1, n2, n3) bool, True = Obs.
      max_faces: Most triangles; the marching-cubes step grows until it fits.
      smooth: Gaussian smoothing of the grid before meshing [cells]; 0 for none
        (stair steps).

    Returns:
      (verts (V, 3) float, faces (F, 3) int); both empty when the map has no
      Obs or no Free cell.
    """
    from skimage import filters, measure

    occ = np.asarray(occupancy)
    if occ.ndim != 3 or occ.dtype != np.bool_:
        raise ValueError(f"occupancy must be a 3-D bool array, got {occ.dtype} {occ.shape}")
    if max_faces < 1:
        raise ValueError(f"max_faces must be >= 1, got {max_faces}")
    empty = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.intp))
    if not occ.any() or occ.all():
        return empty
    volume = np.pad(occ.astype(np.float32), 1)
    if smooth > 0:
        volume = filters.gaussian(volume, sigma=smooth, preserve_range=True)
    step = max(1, math.ceil(max(occ.shape) / 96))
    while True:
        try:
            verts, faces, _, _ = measure.marching_cubes(
                volume, level=0.5, step_size=step, allow_degenerate=False
            )
        except (ValueError, RuntimeError):  # the level vanished under smoothing/stepping
            return empty
        if len(faces) <= max_faces or step >= max(occ.shape):
            break
        # Faces scale roughly as 1/step^2.
        step = max(step + 1, math.ceil(step * math.sqrt(len(faces) / max_faces)))
    return np.asarray(verts, dtype=np.float64) - 1.0, np.asarray(faces, dtype=np.intp)


def _cells_array(cells: Sequence[Sequence[int]] | npt.ArrayLike, m: int, what: str) -> FloatArray:
    arr = np.asarray(cells, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, m))
    if arr.ndim != 2 or arr.shape[1] != m:
        raise ValueError(f"{what} must be (n, {m}) cells, got shape {arr.shape}")
    return arr


def render_cspace(
    occupancy: npt.ArrayLike,
    out_path: str | os.PathLike[str] | None = None,
    *,
    path_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    visited_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    refined_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    ranges_rad: npt.ArrayLike | None = None,
    periodic: Sequence[bool] = (),
    joint_names: Sequence[str] | None = None,
    title: str | None = None,
    elev: float = 22.0,
    azim: float = -58.0,
    figsize: tuple[float, float] = (7.0, 6.0),
    dpi: int = 110,
    max_faces: int = 20000,
    max_points: int = 20000,
    smooth: float = 0.7,
    closeup: bool = False,
    surface_rgba: tuple[float, float, float, float] = (0.55, 0.62, 0.78, 0.35),
    visited_rgba: tuple[float, float, float, float] = (0.98, 0.6, 0.1, 0.55),
    path_color: tuple[float, float, float] = (0.75, 0.08, 0.08),
    refined_color: tuple[float, float, float] = (0.95, 0.65, 0.0),
) -> npt.NDArray[np.uint8]:
    """Fig. 10: the C-space obstacle surface, the visited cells and the path, as a PNG.

    Visited cells are wide orange dots under a thin path, so both show (the
    path's cells are visited too: they make an orange band along it, the other
    visited cells stand out); the legend counts them. With ``closeup``, a second
    panel shows the box around the visited cells and the path (marked on the
    first panel), the obstacle surface cut to it: there a cell is several pixels
    wide and each visited cell shows.

    Args:
      occupancy: (n1, n2, n3) bool, True = Obs, indexed [k1, k2, k3] by joint.
      out_path: A ``.png`` file (written atomically), or None to only return the image.
      path_cells: (n, 3) int, the path, start to goal.
      visited_cells: (n, 3) int, the cells the planner visited.
      refined_cells: (n, 3) int, the learned path (``refine=True``), drawn beside
        the path; empty: none.
      ranges_rad: (3, 2) float [rad], the joint ranges: the axes are then joint
        angles in degrees at the cell centres. None: cell indices.
      periodic: (3,) bool, the continuous joints (circular axes): their ticks read
        in (-180, 180] deg, and a path that crosses the seam is drawn in pieces.
      joint_names: Axis labels (default θ1, θ2, θ3).
      title: Figure title.
      elev, azim: The 3-D view [deg].
      figsize, dpi: Size of one panel [inch] and resolution [dot/inch].
      max_faces: Most triangles of the obstacle surface (see :func:`obstacle_surface`).
      max_points: Most visited-cell markers (evenly subsampled, order kept).
      smooth: Smoothing of the obstacle surface [cells].
      closeup: Add the close-up panel (when there are cells to show).
      surface_rgba, visited_rgba, path_color, refined_color: Colours in [0, 1].

    Returns:
      (H, W, 3) uint8, the picture (H, W = figsize * dpi; twice as wide with a close-up).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    occ = np.asarray(occupancy)
    if occ.ndim != 3:
        raise ValueError(
            f"render_cspace draws 3-D maps; occupancy has shape {occ.shape} "
            "(use save_map_picture for 2-D maps)"
        )
    shape = tuple(int(n) for n in occ.shape)
    offset, scale = _axis_values(shape, ranges_rad)
    unit = "deg" if ranges_rad is not None else "cell"
    names = list(joint_names) if joint_names is not None else ["θ1", "θ2", "θ3"]
    if len(names) != 3:
        raise ValueError(f"joint_names must name 3 joints, got {names}")
    path = _cells_array(path_cells, 3, "path_cells")
    visited = _cells_array(visited_cells, 3, "visited_cells")
    refined = _cells_array(refined_cells, 3, "refined_cells")
    circular = np.asarray(periodic, dtype=bool) if len(periodic) else np.zeros(3, dtype=bool)
    box = _closeup_box(shape, path, visited) if closeup else None

    panels = 1 if box is None else 2
    fig = Figure(figsize=(figsize[0] * panels, figsize[1]), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    style = _Style(
        surface_rgba, visited_rgba, path_color, refined_color, max_faces, max_points, smooth
    )
    full = (np.zeros(3, dtype=int), np.asarray(shape))
    ax: Any = fig.add_subplot(1, panels, 1, projection="3d")
    handles = _draw_panel(
        ax, occ, full, path, visited, offset, scale, style, refined=refined, circular=circular
    )
    _label_axes(ax, full, offset, scale, names, unit, elev, azim, circular)
    if title:
        ax.set_title(title)
    if box is not None:
        _outline_box(ax, box, offset, scale)
        close: Any = fig.add_subplot(1, 2, 2, projection="3d")
        _draw_panel(close, occ, box, path, visited, offset, scale, style, marker_size=30.0,
                    refined=refined, circular=circular)  # fmt: skip
        _label_axes(close, box, offset, scale, names, unit, elev, azim, circular)
        close.set_title("close-up: the visited cells and the path", fontsize="medium")
    if handles:
        ax.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.8)

    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    if out_path is not None:
        save_png(image, out_path)
    return image


@dataclasses.dataclass(frozen=True)
class _Style:
    surface_rgba: tuple[float, float, float, float]
    visited_rgba: tuple[float, float, float, float]
    path_color: tuple[float, float, float]
    refined_color: tuple[float, float, float]
    max_faces: int
    max_points: int
    smooth: float


Box = tuple[npt.NDArray[np.int_], npt.NDArray[np.int_]]  # [lo, hi) cell indices per axis


def _closeup_box(shape: tuple[int, ...], path: FloatArray, visited: FloatArray) -> Box | None:
    """The cells around the visited cells and the path, padded; None if nothing to show."""
    cells = np.concatenate([path, visited]) if len(path) or len(visited) else None
    if cells is None:
        return None
    n = np.asarray(shape)
    lo, hi = cells.min(axis=0).astype(int), cells.max(axis=0).astype(int) + 1
    pad = np.maximum(2, np.ceil(0.15 * (hi - lo)).astype(int))
    lo, hi = np.maximum(lo - pad, 0), np.minimum(hi + pad, n)
    # At least 8 cells (or the whole axis) along each axis, centred on the cells.
    short = np.minimum(8, n) - (hi - lo)
    grow = np.maximum(short, 0)
    lo = np.clip(lo - grow // 2, 0, n - np.minimum(8, n))
    hi = np.maximum(hi, lo + np.minimum(8, n))
    return lo, np.minimum(hi, n)


def _draw_panel(
    ax: Any,
    occ: npt.NDArray[np.bool_],
    box: Box,
    path: FloatArray,
    visited: FloatArray,
    offset: FloatArray,
    scale: FloatArray,
    style: _Style,
    *,
    marker_size: float = 8.0,
    refined: FloatArray | None = None,
    circular: npt.NDArray[np.bool_] | None = None,
) -> list[Any]:
    """Draw the obstacle surface inside ``box``, the visited cells, the learned path and
    the path (broken where it crosses a circular axis's seam); legend handles."""
    refined = np.zeros((0, 3)) if refined is None else refined
    circular = np.zeros(3, dtype=bool) if circular is None else circular
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax.computed_zorder = False  # fixed layers: surface, visited, path (module docstring)
    lo, hi = box
    handles: list[Any] = []
    sub = occ[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    verts, faces = obstacle_surface(sub, max_faces=style.max_faces, smooth=style.smooth)
    if len(faces):
        verts = verts + lo
        world = offset + verts * scale
        tris = world[faces]
        # Lambert shading in index space (isotropic), light from the viewer's upper left.
        normals = np.cross(
            verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]]
        )
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        light = np.array([-0.4, -0.5, 0.75])
        light /= np.linalg.norm(light)
        shade = 0.3 + 0.7 * np.abs(normals @ light)
        colours = np.empty((len(faces), 4))
        colours[:, :3] = np.clip(np.outer(shade, style.surface_rgba[:3]), 0.0, 1.0)
        colours[:, 3] = style.surface_rgba[3]
        ax.add_collection3d(
            Poly3DCollection(tris, facecolors=colours, edgecolors="none", linewidths=0, zorder=1)
        )
        handles.append(Patch(facecolor=style.surface_rgba[:3], alpha=0.6, label="C-space obstacle"))

    if len(visited):
        shown = visited
        if len(shown) > style.max_points:
            shown = shown[np.linspace(0, len(shown) - 1, style.max_points).astype(int)]
        pts = offset + shown * scale
        ax.scatter(
            pts[:, 0],
            pts[:, 1],
            pts[:, 2],
            s=marker_size,
            c=[style.visited_rgba],
            depthshade=False,
            linewidths=0,
            zorder=2,
        )
        handles.append(
            Line2D([], [], ls="", marker="o", ms=5, color=style.visited_rgba[:3],
                   label=f"visited cells ({len(visited)})")
        )  # fmt: skip
    if len(refined):
        pts = _seam_split(offset + refined * scale, refined, circular)
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=style.refined_color, lw=1.6, ls="--",
                zorder=3)  # fmt: skip
        handles.append(
            Line2D([], [], color=style.refined_color, lw=1.6, ls="--",
                   label=f"learned path ({len(refined)} cells)")
        )  # fmt: skip
    if len(path):
        pts = _seam_split(offset + path * scale, path, circular)
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=style.path_color, lw=1.3, zorder=3)
        ax.scatter(*pts[0], s=50, c=[(0.0, 0.6, 0.1)], depthshade=False, zorder=4)
        ax.scatter(*pts[-1], s=50, c=[(0.05, 0.25, 0.85)], depthshade=False, zorder=4)
        handles.append(
            Line2D([], [], color=style.path_color, lw=1.3, label=f"path ({len(path)} cells)")
        )
        handles.append(Line2D([], [], ls="", marker="o", color=(0.0, 0.6, 0.1), label="start"))
        handles.append(Line2D([], [], ls="", marker="o", color=(0.05, 0.25, 0.85), label="goal"))
    return handles


def _label_axes(
    ax: Any,
    box: Box,
    offset: FloatArray,
    scale: FloatArray,
    names: Sequence[str],
    unit: str,
    elev: float,
    azim: float,
    circular: npt.NDArray[np.bool_],
) -> None:
    lo = offset + (box[0] - 0.5) * scale
    hi = offset + (box[1] - 0.5) * scale
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(f"{names[0]} [{unit}]")
    ax.set_ylabel(f"{names[1]} [{unit}]")
    ax.set_zlabel(f"{names[2]} [{unit}]")
    if circular.any() and unit == "deg":
        from matplotlib.ticker import FuncFormatter

        wrapped = FuncFormatter(lambda v, _pos: f"{180.0 - (180.0 - v) % 360.0:g}")
        for axis, c in zip((ax.xaxis, ax.yaxis, ax.zaxis), circular, strict=True):
            if c:
                axis.set_major_formatter(wrapped)
    ax.view_init(elev=elev, azim=azim)


def _outline_box(ax: Any, box: Box, offset: FloatArray, scale: FloatArray) -> None:
    """The close-up's region on the overview: the 12 edges of its box, dashed."""
    lo = offset + (box[0] - 0.5) * scale
    hi = offset + (box[1] - 0.5) * scale
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True))))
    for a, b in itertools.combinations(range(8), 2):
        if np.count_nonzero(corners[a] != corners[b]) == 1:  # an edge: one coordinate differs
            seg = corners[[a, b]]
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="0.25", lw=0.8, ls="--", zorder=5)
