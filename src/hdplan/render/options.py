"""How a planning run's videos and pictures look: one value, checked once.

:class:`RenderOptions` carries what the CLI, :func:`hdplan.render.outputs.render_outputs`
and the checks before planning share (what to replay, the video's size, frame rate
and pace, the camera, the OpenGL back end). It is checked when it is made, so a bad
value is refused before any work; the messages name the CLI's flags (``--fps``).
Importing this module does not import ``mujoco``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from hdplan.errors import InvalidOption

if TYPE_CHECKING:
    from hdplan.render.renderer import CameraSpec

# What a video or strip can replay: the selected path, the whole motion, the learned path.
SHOW = ("path", "motion", "refined")

#: The longest replay rendered: frames (strip and video).
MAX_FRAMES = 100_000
#: The largest video side [px] (MuJoCo's off-screen buffer grows with it).
MAX_SIDE = 8192


@dataclasses.dataclass(frozen=True, kw_only=True)
class RenderOptions:
    """How the videos and strips of a result are rendered.

    Attributes:
      show: What the video and strip replay: "path" (the selected path), "motion"
        (the robot's whole motion, back-and-forth included) or "refined" (the
        learned path: the shortest path through the cells the robot sensed as Free).
      width, height: Video size [px], at most :data:`MAX_SIDE`.
      fps: Video frame rate [1/s].
      joint_speed_deg: Replay speed of the fastest joint [deg/s].
      duration: The video's motion lasts this long [s] (the joints' speed scaled to
        it), between a still first and last pose. None: at ``joint_speed_deg``,
        within the video bounds when ``bounds``.
      bounds: Without ``duration``: speed the replay up or slow it down so that the
        motion lasts between :data:`hdplan.render.outputs.VIDEO_BOUNDS_S` (False:
        exactly ``joint_speed_deg``, as a user who gave ``--joint-speed`` asked).
      camera: A camera name of the scene, or a :class:`hdplan.render.FreeCamera`;
        None: a free camera framing the arm.
      quality: Shadows, reflections, multisampling (slow on software GL); None: off
        on software rendering.
      gl: OpenGL back end: "egl", "osmesa" (None: MUJOCO_GL, else EGL, else OSMesa).
      progress: A progress bar for long steps (None: on a terminal).

    Raises:
      InvalidOption: A value out of range, naming its CLI flag.
    """

    show: str = "path"
    width: int = 640
    height: int = 480
    fps: float = 30.0
    joint_speed_deg: float = 90.0
    duration: float | None = None
    bounds: bool = True
    camera: CameraSpec = None
    quality: bool | None = None
    gl: str | None = None
    progress: bool | None = None

    def __post_init__(self) -> None:
        for flag, v in (("width", self.width), ("height", self.height), ("fps", self.fps),
                        ("joint-speed", self.joint_speed_deg)):  # fmt: skip
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InvalidOption(f"--{flag} must be a number > 0, got {v}")
        d = self.duration
        if d is not None and not (
            isinstance(d, int | float) and math.isfinite(d) and 0 < d * self.fps <= MAX_FRAMES
        ):
            raise InvalidOption(
                f"--duration must be a number of seconds > 0 and at most {MAX_FRAMES:,} "
                f"frames at {self.fps:g} fps, got {d!r}"
            )
        for flag, v in (("width", self.width), ("height", self.height)):
            if v > MAX_SIDE:
                raise InvalidOption(f"--{flag} must be at most {MAX_SIDE} pixels, got {v}")
        if self.show not in SHOW:
            raise InvalidOption(
                f"show must be one of {', '.join(map(repr, SHOW))}, got {self.show!r}"
            )
