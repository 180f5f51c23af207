"""Where a picture is taken from: free cameras, and the framing of the arm and obstacles.

:func:`hdplan.mujoco.visual.drawn_geoms` says which geoms a picture draws (the
groups MuJoCo draws by default, or the arm's collision groups where it has no
visual geom); :class:`FreeCamera` is a camera orbiting a point, checked at its door
and against the scene's far clipping plane (:func:`check_camera_reach`);
:func:`default_camera` frames the arm and the obstacles, :func:`fit_camera` and
:func:`fitted_camera` the points an arm sweeps (:func:`swept_points`).
:class:`hdplan.render.renderer.ArmRenderer` renders through them.

Importing this module does not import ``mujoco``; functions that take an
``MjModel`` import it freely: whoever holds a model has imported it already.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError
from hdplan.mujoco.visual import RENDERED_GROUPS, arm_geom_groups, drawn_geoms, moving_bodies

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "MAX_CAMERA_M",
    "RENDERED_GROUPS",
    "CameraSpec",
    "FreeCamera",
    "arm_geom_groups",
    "check_camera_reach",
    "default_camera",
    "drawn_geoms",
    "fit_camera",
    "fitted_camera",
    "swept_points",
]


@dataclasses.dataclass(frozen=True)
class FreeCamera:
    """A free camera orbiting a point. Fields left None come from :func:`default_camera`.

    Attributes:
      azimuth: Horizontal angle of the viewing direction [deg], about +z.
      elevation: Vertical angle [deg]; negative looks down.
      distance: From the look-at point [m].
      lookat: (3,) The point looked at, in world coordinates [m].
    """

    azimuth: float | None = None
    elevation: float | None = None
    distance: float | None = None
    lookat: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        # A NaN or infinite field renders an all-black picture (or fails in MuJoCo).
        if self.azimuth is not None and not math.isfinite(self.azimuth):
            raise RenderError(f"azimuth must be a finite angle [deg], got {self.azimuth}")
        if self.elevation is not None and not (
            math.isfinite(self.elevation) and -90 < self.elevation < 90
        ):
            raise RenderError(
                f"elevation must be an angle in (-90, 90) [deg] (negative looks down), "
                f"got {self.elevation}"
            )
        if self.distance is not None and not (
            math.isfinite(self.distance) and 0 < self.distance <= MAX_CAMERA_M
        ):
            raise RenderError(
                f"distance must be a number of metres in (0, {MAX_CAMERA_M:g}], got {self.distance}"
            )
        if self.lookat is not None and not (
            len(self.lookat) == 3
            and all(math.isfinite(v) and abs(v) <= MAX_CAMERA_M for v in self.lookat)
        ):
            raise RenderError(
                f"lookat must be 3 finite coordinates within +-{MAX_CAMERA_M:g} m, "
                f"got {','.join(map(str, self.lookat))}"
            )


# The farthest a free camera's distance and look-at point reach [m]; a scene's own
# far clipping plane is usually much nearer (check_camera_reach).
MAX_CAMERA_M = 1e4


def check_camera_reach(model: mujoco.MjModel, camera: object) -> None:
    """Refuse a free camera whose picture would be empty: farther from the scene than
    MuJoCo's far clipping plane (``<visual><map zfar>`` times the model's extent).

    Raises:
      RenderError: The distance, or the look-at point's distance from the scene's
        centre, is beyond the far plane (the message names the option and the limit).
    """
    if not isinstance(camera, FreeCamera):
        return
    far = float(model.vis.map.zfar * model.stat.extent)
    if camera.distance is not None and camera.distance >= far:
        raise RenderError(
            f"distance {camera.distance:g} m is beyond the scene's far clipping plane "
            f"({far:.3g} m: <visual><map zfar> x its extent): nothing would be drawn; "
            "give a smaller --distance"
        )
    if camera.lookat is not None:
        off = float(np.linalg.norm(np.asarray(camera.lookat) - model.stat.center))
        if off >= far:
            raise RenderError(
                f"lookat {','.join(f'{v:g}' for v in camera.lookat)} is {off:.3g} m from the "
                f"scene's centre, beyond its far clipping plane ({far:.3g} m): nothing "
                "would be drawn; look at a point near the scene"
            )


#: A named (or numbered) camera of the model, a free camera, or None for the default framing.
CameraSpec = str | int | FreeCamera | None


def default_camera(
    model: mujoco.MjModel,
    *,
    frame_qpos: npt.ArrayLike | None = None,
    azimuth: float | None = None,
    elevation: float | None = None,
) -> FreeCamera:
    """A free camera that frames the arm and the obstacles.

    What is framed: the bounding spheres of the visible static geoms (planes left
    out), and the arm, either at the given configurations (``frame_qpos``) or
    anywhere it can reach: a sphere about the first joint of the moving chain
    bounding every moving geom and site (rotations about that anchor keep their
    distances). A floor (a plane facing up below the arm) clips the box from
    below. The camera looks at the box's centre and backs off until the sphere
    holding everything fits the vertical field of view, so no pose leaves the frame.

    Args:
      model: The model.
      frame_qpos: (k, nq) float, the configurations to frame (e.g. a whole
        trajectory, subsampled to 256 rows). None: the arm's whole reach.
      azimuth: [deg]; default ``model.vis.global_.azimuth``.
      elevation: [deg]; default ``model.vis.global_.elevation``.
    """
    import mujoco

    az = float(model.vis.global_.azimuth if azimuth is None else azimuth)
    el = float(model.vis.global_.elevation if elevation is None else elevation)
    moving = moving_bodies(model)
    if not moving.any():
        c = model.stat.center
        return FreeCamera(az, el, float(1.5 * model.stat.extent), (c[0], c[1], c[2]))

    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)  # positions only: no dynamics needed to measure
    geom_body = np.asarray(model.geom_bodyid)
    not_plane = np.asarray(model.geom_type) != int(mujoco.mjtGeom.mjGEOM_PLANE)
    rbound = np.asarray(model.geom_rbound)
    dyn = moving[geom_body] & not_plane

    spheres: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    if frame_qpos is None:
        parent = np.asarray(model.body_parentid)
        root = next(b for b in range(model.nbody) if moving[b] and not moving[parent[b]])
        jnt = int(model.body_jntadr[root])
        anchor = np.array(data.xanchor[jnt] if jnt >= 0 else data.xpos[root], dtype=np.float64)
        points = [np.linalg.norm(data.geom_xpos[dyn] - anchor, axis=1) + rbound[dyn]]
        if model.nsite:
            site_dyn = moving[np.asarray(model.site_bodyid)]
            points.append(np.linalg.norm(data.site_xpos[site_dyn] - anchor, axis=1))
        reach = max(1e-3, max((float(p.max()) for p in points if p.size), default=0.0))
        spheres.append((anchor[None], np.array([reach])))
    else:
        rows = np.asarray(frame_qpos, dtype=np.float64).reshape(-1, model.nq)
        if len(rows) > 256:
            rows = rows[np.linspace(0, len(rows) - 1, 256).round().astype(int)]
        for q in rows:
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            spheres.append((np.array(data.geom_xpos[dyn]), rbound[dyn]))
        data.qpos[:] = model.qpos0
        mujoco.mj_kinematics(model, data)
        anchor = np.mean([c.mean(axis=0) for c, _ in spheres if len(c)], axis=0)

    static = ~moving[geom_body] & not_plane & drawn_geoms(model)
    spheres.append((np.array(data.geom_xpos[static]), rbound[static]))
    centres = np.concatenate([c for c, _ in spheres])
    radii = np.concatenate([r for _, r in spheres])
    lo = np.min(centres - radii[:, None], axis=0)
    hi = np.max(centres + radii[:, None], axis=0)
    floors = [
        float(data.geom_xpos[g, 2])
        for g in np.flatnonzero(~not_plane)
        if data.geom_xmat[g, 8] > 0.99 and data.geom_xpos[g, 2] < anchor[2]
    ]
    if floors:
        lo[2] = max(lo[2], max(floors))
    centre = 0.5 * (lo + hi)
    # The smaller of two bounds of everything: the box's half diagonal, and the
    # sphere about its centre that holds every bounding sphere.
    radius = min(
        float(0.5 * np.linalg.norm(hi - lo)),
        float(np.max(np.linalg.norm(centres - centre, axis=1) + radii)),
    )
    half_fovy = math.radians(float(model.vis.global_.fovy)) / 2.0
    distance = radius / math.sin(half_fovy)  # the sphere fits the vertical field of view
    return FreeCamera(
        azimuth=az,
        elevation=el,
        distance=distance,
        lookat=(float(centre[0]), float(centre[1]), float(centre[2])),
    )


def swept_points(model: mujoco.MjModel, qpos_rows: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """(n, 3) float: corners of the arm's geoms' bounding boxes at each configuration [m].

    Every visible geom of the arm, on a moving body or on the fixed body the arm
    is mounted on (its base), contributes the 8 corners of its oriented bounding
    box (``geom_aabb``, in the geom's frame) at every row, so the points'
    convex hull holds the volume the arm sweeps through those poses.

    Args:
      model: The model.
      qpos_rows: (k, nq) float, configurations (256 evenly spaced are used at most).
    """
    import mujoco

    rows = np.asarray(qpos_rows, dtype=np.float64).reshape(-1, model.nq)
    if len(rows) > 256:
        rows = rows[np.linspace(0, len(rows) - 1, 256).round().astype(int)]
    moving_body = moving_bodies(model)
    parent = np.asarray(model.body_parentid)
    arm_body = moving_body.copy()
    mounts = parent[moving_body & ~moving_body[parent]]  # what each moving chain hangs from
    arm_body[mounts[mounts > 0]] = True  # the world body (0) holds the floor: not the arm
    moving = arm_body[np.asarray(model.geom_bodyid)]
    geoms = np.flatnonzero(moving & drawn_geoms(model))
    if not geoms.size:
        geoms = np.flatnonzero(moving)
    aabb = np.asarray(model.geom_aabb)[geoms]  # (g, 6): centre, half sizes
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3)
    local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]  # (g, 8, 3)
    data = mujoco.MjData(model)
    out = []
    for q in rows:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        rot = np.asarray(data.geom_xmat[geoms]).reshape(-1, 3, 3)
        pos = np.asarray(data.geom_xpos[geoms])
        out.append(np.einsum("gij,gkj->gki", rot, local) + pos[:, None, :])
    return np.concatenate(out).reshape(-1, 3) if out else np.zeros((0, 3))


def fit_camera(
    model: mujoco.MjModel,
    points: npt.ArrayLike,
    *,
    width: int,
    height: int,
    azimuth: float | None = None,
    elevation: float | None = None,
    fill: float = 0.9,
) -> FreeCamera:
    """The nearest free camera looking from (azimuth, elevation) that shows all the points.

    Perspective framing, exact for the points: in the camera's axes (right,
    up, forward) a point (x, y, z) is inside the frame when |x - cx| <= (z -
    cz)·tan(fovx/2)·fill and likewise for y; for each image axis the camera
    position that is nearest while keeping both extreme points inside is where
    the two bounding planes of the frustum meet. The nearer of the two axes'
    positions is too near for the other axis, so the farther one is taken: the
    points then span ``fill`` of the image along one axis, less along the other.

    Args:
      model: The model (field of view ``vis.global_.fovy``; default angles).
      points: (n, 3) float, what must be in the picture [m] (:func:`swept_points`).
      width, height: The image size [pixels] (the aspect ratio sets fovx).
      azimuth, elevation: The view [deg]; default ``model.vis.global_``'s.
      fill: The share of the image's width or height the points span, in (0, 1].
    """
    if not 0 < fill <= 1:
        raise ValueError(f"fill must lie in (0, 1], got {fill}")
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        raise ValueError("fit_camera needs at least one point")
    az = float(model.vis.global_.azimuth if azimuth is None else azimuth)
    el = float(model.vis.global_.elevation if elevation is None else elevation)
    a, e = math.radians(az), math.radians(el)
    # MuJoCo's free camera: forward from azimuth and elevation, up in the vertical plane.
    forward = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    up = np.array([-math.sin(e) * math.cos(a), -math.sin(e) * math.sin(a), math.cos(e)])
    right = np.cross(forward, up)
    x, y, z = pts @ right, pts @ up, pts @ forward
    tan_y = math.tan(math.radians(float(model.vis.global_.fovy)) / 2.0) * fill
    tan_x = tan_y * width / height

    def axis(u: npt.NDArray[np.float64], t: float) -> tuple[float, float]:
        lo, hi = float(np.min(z - u / t)), float(np.min(z + u / t))
        return t * (hi - lo) / 2.0, (lo + hi) / 2.0  # (offset along the axis, depth)

    cx, depth_x = axis(x, tan_x)
    cy, depth_y = axis(y, tan_y)
    depth = min(depth_x, depth_y)
    eye = cx * right + cy * up + depth * forward
    distance = max(float(np.median(z)) - depth, 1e-3)
    lookat = eye + distance * forward
    return FreeCamera(
        azimuth=az,
        elevation=el,
        distance=distance,
        lookat=(float(lookat[0]), float(lookat[1]), float(lookat[2])),
    )


def fitted_camera(
    model: mujoco.MjModel,
    qpos_rows: npt.ArrayLike,
    camera: CameraSpec = None,
    *,
    width: int,
    height: int,
    fill: float = 0.85,
) -> CameraSpec:
    """``camera`` fitted to the volume the arm sweeps through ``qpos_rows`` where it
    leaves room: the framing of the strip and of the videos.

    None, or a :class:`FreeCamera` without distance and look-at point, becomes a
    free camera fitted to the arm along ``qpos_rows`` (:func:`fit_camera` on
    :func:`swept_points`; its azimuth and elevation kept where given); anything else
    is returned as it is.
    """
    if camera is not None and not isinstance(camera, FreeCamera):
        return camera
    spec = camera or FreeCamera()
    if spec.distance is not None or spec.lookat is not None:
        return spec
    return fit_camera(
        model,
        swept_points(model, qpos_rows),
        width=width,
        height=height,
        azimuth=spec.azimuth,
        elevation=spec.elevation,
        fill=fill,
    )
