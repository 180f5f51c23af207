"""Off-screen rendering of an arm at given configurations.

:class:`ArmRenderer` owns the MuJoCo state it renders from: a copy of the model
(its off-screen buffer raised to the image size, its shadows and multisampling
turned off in fast mode), an ``MjData`` and a ``mujoco.Renderer``. It is a
context manager; ``close()`` frees the OpenGL context.

Importing this module does not import ``mujoco``: the constructor first calls
:func:`hdplan.render.backend.select_backend`, which sets ``MUJOCO_GL`` before
MuJoCo is first imported (MuJoCo reads it only then). Functions that take an
``MjModel`` import mujoco freely: whoever holds a model has imported it already.

Fast mode (no shadows, no reflections, no multisampling) is the default when the
OpenGL renderer is a software rasteriser (OSMesa; EGL on Mesa's llvmpipe), where
it is several times faster; ``quality=True`` keeps the model's own settings.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import math
from collections.abc import Sequence
from types import ModuleType, TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError, UnknownName
from hdplan.render.backend import is_software_renderer, select_backend

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "ArmRenderer",
    "CameraSpec",
    "FreeCamera",
    "default_camera",
    "fit_camera",
    "gl_renderer_name",
    "swept_points",
]

Frame = npt.NDArray[np.uint8]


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


def _mujoco(backend: str | None) -> tuple[ModuleType, str]:
    chosen = select_backend(backend)
    import mujoco  # after select_backend: MUJOCO_GL is read at first import

    return mujoco, chosen


def _moving_bodies(model: mujoco.MjModel) -> npt.NDArray[np.bool_]:
    """(nbody,) bool: bodies that move relative to the world (not welded to it)."""
    return np.asarray(model.body_weldid != 0)


#: The geom groups MuJoCo draws by default (``MjvOption.geomgroup``): 0, 1 and 2.
#: Menagerie robots put their visual meshes in group 2 and collision geoms in group 3.
RENDERED_GROUPS = (0, 1, 2)


def arm_geom_groups(model: mujoco.MjModel) -> tuple[tuple[int, ...], int, bool]:
    """Which groups of the arm's geoms (on moving bodies, not transparent) are drawn.

    Returns:
      (groups, count, fallback): the groups drawn and how many of the arm's geoms
      they hold. Where the arm has a geom in :data:`RENDERED_GROUPS`, those groups
      (fallback False); where it has none there (a robot whose visual meshes were
      stripped: only its group-3 collision geoms are left), the groups its geoms
      are in, which the renderer then turns on (fallback True). ((), 0, False)
      for a model with no moving geom.
    """
    moving = _moving_bodies(model)[np.asarray(model.geom_bodyid)]
    arm = moving & (np.asarray(model.geom_rgba)[:, 3] > 0)
    group = np.asarray(model.geom_group)
    shown = arm & np.isin(group, RENDERED_GROUPS)
    if shown.any():
        return tuple(sorted({int(g) for g in group[shown]})), int(shown.sum()), False
    if not arm.any():
        return (), 0, False
    return tuple(sorted({int(g) for g in group[arm]})), int(arm.sum()), True


def drawn_geoms(model: mujoco.MjModel) -> npt.NDArray[np.bool_]:
    """(ngeom,) bool: the geoms a picture shows (the rendered groups, and the arm's
    collision groups where it has nothing else: :func:`arm_geom_groups`), not
    transparent ones."""
    groups, _, fallback = arm_geom_groups(model)
    drawn = set(RENDERED_GROUPS) | (set(groups) if fallback else set())
    group = np.asarray(model.geom_group)
    return np.asarray(np.isin(group, sorted(drawn)) & (np.asarray(model.geom_rgba)[:, 3] > 0))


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
    moving = _moving_bodies(model)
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
    moving_body = _moving_bodies(model)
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


@functools.cache
def gl_renderer_name() -> str:
    """The OpenGL ``GL_RENDERER`` string of the current back end ("" if unknown).

    Creates and frees a throwaway 8x8 context; cached for the process.
    """
    mujoco, _ = _mujoco(None)
    try:
        from OpenGL import GL

        context = mujoco.GLContext(8, 8)
        try:
            context.make_current()
            name = GL.glGetString(GL.GL_RENDERER)
        finally:
            context.free()
    except Exception:  # any failure only means "unknown"; rendering reports real errors
        return ""
    return name.decode(errors="replace") if isinstance(name, bytes) else str(name or "")


class ArmRenderer:
    """Renders a model at configurations, off screen.

    Args:
      model: The scene's model. A copy is rendered, so the caller's model is never
        changed (the off-screen buffer and quality settings are changed on the copy).
      width, height: Image size [pixels]; sizes above the model's off-screen buffer
        (``<visual><global offwidth offheight>``, 640x480 by default) are fine.
      camera: A camera name or id from the model, a :class:`FreeCamera`, or None
        for :func:`default_camera`'s framing.
      quality: True: the model's shadows, reflections and multisampling. False:
        none of them (fast). None: fast on a software rasteriser, else quality.
      backend: An OpenGL back end for :func:`select_backend` ("egl", "osmesa");
        None: ``MUJOCO_GL`` or the first that works.
      max_geom: Capacity of the scene, geoms (ghosts and traces need room).
      frame_qpos: (k, nq) float, configurations the default framing must show
        (see :func:`default_camera`); None: the arm's whole reach.

    Raises:
      RenderError: No back end works, or the OpenGL context cannot be created.
      UnknownName: ``camera`` is not a camera of the model.

    Example::

        with ArmRenderer(model, width=640, height=480) as r:
            frame = r.render(qpos)   # (480, 640, 3) uint8
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        width: int = 640,
        height: int = 480,
        camera: CameraSpec = None,
        quality: bool | None = None,
        backend: str | None = None,
        max_geom: int = 10000,
        frame_qpos: npt.ArrayLike | None = None,
    ) -> None:
        self._renderer: Any = None  # close() must work even if __init__ fails below
        if int(width) != width or int(height) != height or width < 1 or height < 1:
            raise ValueError(f"width and height must be positive integers, got {width}x{height}")
        mj, self.backend = _mujoco(backend)
        self._mj = mj
        self.width, self.height = int(width), int(height)
        if quality is None:
            quality = not (self.backend == "osmesa" or is_software_renderer(gl_renderer_name()))
        self.quality: bool = bool(quality)

        render_model = copy.copy(model)  # a deep copy: the caller's model stays as it is
        render_model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), self.width)
        render_model.vis.global_.offheight = max(int(model.vis.global_.offheight), self.height)
        if not self.quality:
            render_model.vis.quality.shadowsize = 0
            render_model.vis.quality.offsamples = 0
        self.model = render_model
        self.data = mj.MjData(render_model)
        self._ghost_data = mj.MjData(render_model)
        self.option = mj.MjvOption()
        groups, _, fallback = arm_geom_groups(render_model)
        if fallback:  # no visual geom on the arm: draw its collision geoms (group 3)
            for g in groups:
                if 0 <= g < len(self.option.geomgroup):
                    self.option.geomgroup[g] = 1
        #: The arm's geoms are drawn from its collision groups (it has no visual one).
        self.collision_fallback: bool = fallback
        self._camera = self._make_camera(camera, frame_qpos)

        try:
            self._renderer = mj.Renderer(render_model, self.height, self.width, max_geom=max_geom)
        except Exception as err:  # mujoco raises FatalError / RuntimeError / ImportError
            raise RenderError(
                f"cannot create a {self.width}x{self.height} OpenGL context with back end "
                f"{self.backend!r}: {err}. Try another back end (MUJOCO_GL=egl or osmesa) "
                "or a smaller image"
            ) from err
        if not self.quality:
            flags = self._renderer.scene.flags
            flags[mj.mjtRndFlag.mjRND_SHADOW] = 0
            flags[mj.mjtRndFlag.mjRND_REFLECTION] = 0

    # -- camera ---------------------------------------------------------------

    def _make_camera(
        self, camera: CameraSpec, frame_qpos: npt.ArrayLike | None
    ) -> mujoco.MjvCamera:
        mj, model = self._mj, self.model
        cam = mj.MjvCamera()
        if isinstance(camera, str | int) and not isinstance(camera, bool):
            if isinstance(camera, str):
                cam_id = mj.mj_name2id(model, mj.mjtObj.mjOBJ_CAMERA, camera)
                if cam_id < 0:
                    names = [model.camera(i).name for i in range(model.ncam)]
                    raise UnknownName("camera", camera, names)
            else:
                cam_id = int(camera)
                if not 0 <= cam_id < model.ncam:
                    raise ValueError(f"camera id {cam_id} out of range [0, {model.ncam})")
            cam.type = mj.mjtCamera.mjCAMERA_FIXED
            cam.fixedcamid = cam_id
            return cam
        if camera is not None and not isinstance(camera, FreeCamera):
            raise TypeError(
                f"camera must be a camera name, an id, a FreeCamera or None, got {camera!r}"
            )
        spec = camera or FreeCamera()
        default = default_camera(
            model, frame_qpos=frame_qpos, azimuth=spec.azimuth, elevation=spec.elevation
        )
        cam.type = mj.mjtCamera.mjCAMERA_FREE
        cam.azimuth = default.azimuth if spec.azimuth is None else spec.azimuth
        cam.elevation = default.elevation if spec.elevation is None else spec.elevation
        cam.distance = default.distance if spec.distance is None else spec.distance
        cam.lookat[:] = default.lookat if spec.lookat is None else spec.lookat
        return cam

    @property
    def camera(self) -> mujoco.MjvCamera:
        """The MjvCamera used (a free one may be adjusted in place)."""
        return self._camera

    # -- rendering ------------------------------------------------------------

    def _check_qpos(self, qpos: npt.ArrayLike, what: str = "qpos") -> npt.NDArray[np.float64]:
        q = np.asarray(qpos, dtype=np.float64)
        if q.shape != (self.model.nq,):
            raise ValueError(f"{what} must be (nq,) = ({self.model.nq},), got shape {q.shape}")
        return q

    def _pose(self, data: mujoco.MjData, qpos: npt.ArrayLike, what: str = "qpos") -> None:
        data.qpos[:] = self._check_qpos(qpos, what)
        # Rendering needs positions only: kinematics, then the centres of mass
        # (for tracking cameras and lights), then cameras and lights, which
        # mj_kinematics alone does not place.
        self._mj.mj_kinematics(self.model, data)
        self._mj.mj_comPos(self.model, data)
        self._mj.mj_camlight(self.model, data)

    def _require_open(self) -> Any:
        if self._renderer is None:
            raise RenderError("this ArmRenderer is closed; create a new one")
        return self._renderer

    def render(self, qpos: npt.ArrayLike) -> Frame:
        """The image of the model at one configuration.

        Args:
          qpos: (nq,) float, the full generalized coordinates.

        Returns:
          (height, width, 3) uint8 RGB image.
        """
        renderer = self._require_open()
        self._pose(self.data, qpos)
        renderer.update_scene(self.data, camera=self._camera, scene_option=self.option)
        return np.asarray(renderer.render(), dtype=np.uint8)

    def render_segmentation(self, qpos: npt.ArrayLike) -> npt.NDArray[np.int32]:
        """(height, width) int: the id of the geom seen at each pixel, -1 for none.

        Args:
          qpos: (nq,) float, the full generalized coordinates.
        """
        mj = self._mj
        renderer = self._require_open()
        self._pose(self.data, qpos)
        renderer.update_scene(self.data, camera=self._camera, scene_option=self.option)
        renderer.enable_segmentation_rendering()
        try:
            seg = np.asarray(renderer.render())
        finally:
            renderer.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mj.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return np.asarray(ids, dtype=np.int32)

    def render_overlay(
        self,
        qpos: npt.ArrayLike,
        *,
        ghosts: Sequence[npt.ArrayLike] | npt.ArrayLike = (),
        ghost_alpha: float | npt.ArrayLike = 0.35,
        ghost_tint: tuple[float, float, float] | None = None,
        trace: npt.ArrayLike | None = None,
        trace_rgba: tuple[float, float, float, float] = (0.1, 0.35, 0.95, 1.0),
        trace_radius: float | None = None,
    ) -> Frame:
        """The model at ``qpos``, with translucent copies of its moving parts and a trace.

        Ghosts are the arm's geoms at other configurations added to the same
        MuJoCo scene (``mjv_addGeoms``, dynamic category only, so obstacles are
        drawn once) with their alpha scaled; the trace is a chain of capsules
        through given points, drawn in the scene, so depth is right.

        Args:
          qpos: (nq,) float, the opaque pose.
          ghosts: (k, nq) float, the translucent poses.
          ghost_alpha: Alpha multiplier, one for all or one per ghost, in (0, 1].
          ghost_tint: RGB in [0, 1] to blend the ghosts' colours halfway toward, or None.
          trace: (n, 3) float, points in world coordinates [m], e.g. the
            end effector along the path.
          trace_rgba: Colour of the trace.
          trace_radius: Radius of the trace capsules [m]; default 0.4% of the
            camera distance.

        Returns:
          (height, width, 3) uint8 RGB image.
        """
        mj, model = self._mj, self.model
        renderer = self._require_open()
        self._pose(self.data, qpos)
        renderer.update_scene(self.data, camera=self._camera, scene_option=self.option)
        scene = renderer.scene

        ghost_q = np.asarray(ghosts, dtype=np.float64).reshape(-1, model.nq)
        alphas = np.broadcast_to(np.asarray(ghost_alpha, dtype=np.float64), (len(ghost_q),))
        if np.any(alphas <= 0) or np.any(alphas > 1):
            raise ValueError(f"ghost_alpha must lie in (0, 1], got {alphas.tolist()}")
        perturb = mj.MjvPerturb()
        for i, (q, alpha) in enumerate(zip(ghost_q, alphas, strict=True)):
            self._pose(self._ghost_data, q, f"ghosts[{i}]")
            first = scene.ngeom
            mj.mjv_addGeoms(
                model, self._ghost_data, self.option, perturb, mj.mjtCatBit.mjCAT_DYNAMIC, scene
            )
            if scene.ngeom >= scene.maxgeom:
                raise RenderError(
                    f"the scene is full ({scene.maxgeom} geoms) after {i + 1} ghosts; "
                    "use fewer ghosts or a larger max_geom"
                )
            for g in range(first, scene.ngeom):
                geom = scene.geoms[g]
                if ghost_tint is not None:
                    geom.rgba[:3] = 0.5 * geom.rgba[:3] + 0.5 * np.asarray(ghost_tint)
                geom.rgba[3] *= alpha
                geom.transparent = 1

        if trace is not None:
            points = np.asarray(trace, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 3:
                raise ValueError(f"trace must be (n, 3) [m], got shape {points.shape}")
            self._add_trace(scene, points, trace_rgba, trace_radius)
        return np.asarray(renderer.render(), dtype=np.uint8)

    def _add_trace(
        self,
        scene: mujoco.MjvScene,
        points: npt.NDArray[np.float64],
        rgba: tuple[float, float, float, float],
        radius: float | None,
    ) -> None:
        mj = self._mj
        if len(points) < 2:
            return
        room = scene.maxgeom - scene.ngeom
        if room < 1:
            raise RenderError(f"the scene is full ({scene.maxgeom} geoms); no room for the trace")
        if len(points) - 1 > room:
            keep = np.unique(np.linspace(0, len(points) - 1, room + 1).round().astype(int))
            points = points[keep]
        width = 0.004 * self._camera.distance if radius is None else float(radius)
        colour = np.asarray(rgba, dtype=np.float32)
        eye = np.eye(3).ravel()
        zero = np.zeros(3)
        for a, b in itertools.pairwise(points):
            if np.allclose(a, b):
                continue
            geom = scene.geoms[scene.ngeom]
            mj.mjv_initGeom(geom, mj.mjtGeom.mjGEOM_CAPSULE, zero, zero, eye, colour)
            mj.mjv_connector(geom, mj.mjtGeom.mjGEOM_CAPSULE, width, a, b)
            geom.category = mj.mjtCatBit.mjCAT_DECOR
            scene.ngeom += 1

    # -- lifetime -------------------------------------------------------------

    def close(self) -> None:
        """Free the OpenGL context. Idempotent."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> ArmRenderer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()
