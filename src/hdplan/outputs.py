"""What a planning run leaves behind: the JSON document, videos, pictures.

Every file is written to a temporary name beside its final one and moved into
place when complete, so a re-run never half-overwrites a good file.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdplan.errors import InvalidOption
from hdplan.files import write_text
from hdplan.result import PlanResult
from hdplan.targets import Target

if TYPE_CHECKING:
    from hdplan.render import CameraSpec

FORMAT = "hdplan-result/1"

# What a video or strip can replay: the selected path, the whole motion, the learned path.
SHOW = ("path", "motion", "refined")


def result_document(
    target: Target, result: PlanResult, *, relative_to: str | os.PathLike[str] | None = None
) -> dict[str, Any]:
    """The result's ``to_dict()`` plus the grid, the source and the path in joint values.

    Args:
      relative_to: The folder the document will be written to: the source file's
        path is stored relative to it, so that a folder of results and models can
        move (:func:`read_result` resolves it back). None: an absolute path.
    """
    doc = result.to_dict()
    doc["format"] = FORMAT
    doc["grid"] = target.grid_info()
    source = target.source.resolve()
    path = (
        str(source) if relative_to is None else os.path.relpath(source, Path(relative_to).resolve())
    )
    doc["source"] = {"kind": target.kind, "path": path, "abs_path": str(source), **target.settings}
    doc["path_q_rad"] = target.path_q_rad(result.path)
    if result.refined_path:
        doc["refined_path_q_rad"] = target.path_q_rad(result.refined_path)
    if target.q_start_rad is not None and target.q_goal_rad is not None:
        doc["q_start_rad"] = target.q_start_rad.tolist()
        doc["q_goal_rad"] = target.q_goal_rad.tolist()
    return doc


def write_json(path: str | os.PathLike[str], doc: dict[str, Any]) -> Path:
    return write_text(path, json.dumps(doc, indent=1) + "\n")


def read_result(path: str | os.PathLike[str]) -> tuple[dict[str, Any], PlanResult]:
    """Read a result JSON written by ``hdplan plan --json``."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise InvalidOption(f"result file not found: {p}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise InvalidOption(f"{p} is not a JSON result file ({e})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InvalidOption(f"{p} is not an hdplan result (written by 'hdplan plan --json')")
    source = doc.get("source", {})
    if "path" in source:  # stored relative to the document's folder, absolute as a fallback
        beside = (p.parent / source["path"]).resolve()
        source["path"] = str(beside if beside.exists() else source.get("abs_path", beside))
    try:
        return doc, PlanResult.from_dict(doc)
    except (KeyError, ValueError, TypeError) as e:
        raise InvalidOption(
            f"{p} is not a complete hdplan result ({type(e).__name__}: {e})"
        ) from None


def check_outputs(
    target: Target,
    *,
    video: object = None,
    strip: object = None,
    cspace: object = None,
    picture: object = None,
    show: str = "path",
) -> None:
    """Raise InvalidOption for outputs the target cannot have (before planning)."""
    if show not in SHOW:
        raise InvalidOption(f"show must be one of {', '.join(map(repr, SHOW))}, got {show!r}")
    if (video is not None or strip is not None) and target.scene is None:
        raise InvalidOption("--video and --strip render an arm: they need an MJCF scene")
    if cspace is not None and (target.scene is None or target.ndim != 3):
        raise InvalidOption("--cspace draws a 3-D C-space: it needs a scene with 3 joints")
    if picture is not None and target.ndim != 2:
        raise InvalidOption(
            f"--picture draws 2-D maps; this one has {target.ndim} dimensions "
            "(use --cspace for 3-D scenes)"
        )


def render_outputs(
    target: Target,
    result: PlanResult,
    *,
    video: str | os.PathLike[str] | None = None,
    strip: str | os.PathLike[str] | None = None,
    cspace: str | os.PathLike[str] | None = None,
    picture: str | os.PathLike[str] | None = None,
    show: str = "path",
    width: int = 640,
    height: int = 480,
    fps: float = 30.0,
    joint_speed_deg: float = 90.0,
    camera: CameraSpec = None,
    quality: bool | None = None,
    gl: str | None = None,
    progress: bool | None = None,
) -> list[Path]:
    """Render the requested outputs of one result; return the files written.

    Args:
      video, strip, cspace: Scenes: an MP4 or GIF of the motion, a Fig. 11-style
        strip (PNG), a Fig. 10-style C-space view (PNG, 3-D scenes).
      picture: 2-D: a Fig. 2-6 style picture of Obs, visited cells and path (PNG).
      show: What the video and strip replay: "path" (the selected path),
        "motion" (the robot's whole motion, back-and-forth included) or "refined"
        (the learned path: the shortest path through the cells the robot sensed as
        Free, ``refine=True``).
      joint_speed_deg: Replay speed of the fastest joint [deg/s].
      fps: Video frame rate [1/s].
      camera: A camera name of the scene, or a :class:`hdplan.render.FreeCamera`;
        default a free camera framing the arm.
      quality: Shadows, reflections, multisampling (slow on software GL); default
        off on software rendering.
      gl: OpenGL back end: "egl", "osmesa" (default: MUJOCO_GL, else EGL, else OSMesa).
    """
    check_outputs(target, video=video, strip=strip, cspace=cspace, picture=picture, show=show)
    written: list[Path] = []
    cells = {"path": result.path, "motion": result.motion, "refined": result.refined_path}[show]
    wants_arm = video is not None or strip is not None
    if wants_arm and not cells:
        hint = " (plan with --refine / refine=True)" if show == "refined" and result.success else ""
        raise InvalidOption(
            f"the result has no {show} to replay (status {result.status.value}){hint}"
        )

    import hdplan.render as hr

    if wants_arm:
        hr.select_backend(gl)
        assert target.scene is not None and target.resolution is not None
        traj = hr.scene_trajectory(
            target.scene,
            list(cells),
            resolution=target.resolution,
            joint_speed=math.radians(joint_speed_deg),
            fps=fps,
            q_start_rad=target.q_start_rad,
            q_goal_rad=target.q_goal_rad if result.success else None,
        )
        if video is not None:
            written.append(
                hr.render_motion_video(
                    target.scene,
                    traj,
                    video,
                    fps=fps,
                    width=width,
                    height=height,
                    camera=camera,
                    quality=quality,
                    backend=gl,
                    progress=progress,
                )
            )
        if strip is not None:
            hr.render_strip(target.scene, traj, strip, camera=camera, backend=gl)
            written.append(Path(strip))
    if cspace is not None:
        assert target.scene is not None
        occ = target.full_occupancy(progress=progress)
        hr.render_cspace(
            occ,
            cspace,
            path_cells=result.path,
            visited_cells=result.visited,
            refined_cells=result.refined_path,
            ranges_rad=target.scene.ranges,
            periodic=target.scene.periodic,
            joint_names=target.scene.joint_names,
            title=f"{target.name}: {result.planner} ({result.status.value})",
        )
        written.append(Path(cspace))
    if picture is not None:
        occ = target.full_occupancy(progress=progress)
        hr.save_map_picture(
            occ,
            result.path,
            result.visited,
            picture,
            motion_cells=result.motion if result.planner in ("class1", "hdi") else (),
            scale=_picture_scale(occ.shape),
        )
        written.append(Path(picture))
    return written


def _picture_scale(shape: Sequence[int]) -> int:
    """Pixels per cell so that a map picture is at least ~512 pixels wide."""
    return max(1, 512 // max(shape))
