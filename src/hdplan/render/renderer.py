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
import functools
import itertools
from collections.abc import Sequence
from types import ModuleType, TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import RenderError, UnknownName
from hdplan.render.backend import is_software_renderer, select_backend
from hdplan.render.camera import (
    MAX_CAMERA_M,
    RENDERED_GROUPS,
    CameraSpec,
    FreeCamera,
    arm_geom_groups,
    check_camera_reach,
    default_camera,
    drawn_geoms,
    fit_camera,
    fitted_camera,
    swept_points,
)

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "MAX_CAMERA_M",
    "RENDERED_GROUPS",
    "ArmRenderer",
    "CameraSpec",
    "FreeCamera",
    "arm_geom_groups",
    "check_camera_reach",
    "default_camera",
    "drawn_geoms",
    "fit_camera",
    "fitted_camera",
    "gl_renderer_name",
    "swept_points",
]

Frame = npt.NDArray[np.uint8]


def _mujoco(backend: str | None) -> tuple[ModuleType, str]:
    chosen = select_backend(backend)
    import mujoco  # after select_backend: MUJOCO_GL is read at first import

    return mujoco, chosen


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
