"""What a planning run leaves behind: videos and pictures, and where its files go.

The caller names every file (:func:`default_output_names` proposes names from a
stem; the folder is the caller's choice); :func:`render_outputs` renders a result
as :class:`hdplan.render.options.RenderOptions` say. The JSON document is
:mod:`hdplan.render.document`'s. Every file is written to a temporary name beside
its final one and moved into place when complete, so a re-run never half-overwrites
a good file.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import hdplan.render as hr
from hdplan.errors import InvalidOption
from hdplan.files import check_output_file
from hdplan.planners import PLANNERS
from hdplan.render._files import PICTURE_SUFFIXES, save_image
from hdplan.render.motion import mark_frame
from hdplan.render.options import MAX_FRAMES as MAX_FRAMES
from hdplan.render.options import SHOW as SHOW
from hdplan.render.options import RenderOptions
from hdplan.render.video import VIDEO_SUFFIXES
from hdplan.result import PlanResult
from hdplan.targets import MapTarget, SceneTarget, Target, models_dir, scene_name

# A map picture is at least this wide [px]: a small map gets several pixels a cell.
PICTURE_MIN_PX = 512

#: The suffixes each kind of output may be written as (the format follows the suffix).
OUTPUT_SUFFIXES: dict[str, tuple[str, ...]] = {
    "json": (".json",),
    "video": VIDEO_SUFFIXES,
    "strip": PICTURE_SUFFIXES,
    "cspace": PICTURE_SUFFIXES,
    "picture": PICTURE_SUFFIXES,
    "markdown": (".md", ".markdown"),
    "csv": (".csv",),
}


# -- where outputs go ------------------------------------------------------------------


def default_output_dir(source: str | os.PathLike[str], renders: str | os.PathLike[str]) -> Path:
    """The folder of a target's default outputs.

    A shipped model (under :func:`hdplan.targets.models_dir`) keeps
    ``renders/<name>/`` (its stem; a ``scene.xml`` outside ``hd_arm/`` its folder's
    name, :func:`hdplan.targets.scene_name`: ``renders/arm6/``); any other file gets
    ``renders/<stem>-<8 hex digits>/``,
    the digits from a sha256 of its resolved path, so two user files of one name
    (or a user file named like a shipped scene) never share a folder.
    """
    src = Path(source).resolve()
    if src.is_relative_to(models_dir().resolve()):
        return Path(renders) / scene_name(src)
    tag = hashlib.sha256(str(src).encode()).hexdigest()[:8]
    return Path(renders) / f"{src.stem}-{tag}"


def output_stem(planner: str, cells: str = "centre") -> str:
    """The file stem of a run's default outputs: the planner's name, and for certified
    cells ``_certified`` after it (``hdi_certified.json``), so that a centre run and a
    certified run of one scene never overwrite each other's files."""
    return planner if cells == "centre" else f"{planner}_{cells}"


def default_output_names(stem: str | os.PathLike[str], *, show: str = "path") -> dict[str, Path]:
    """Each output kind's default file from a stem (``renders/scene/hdi``): one name a kind.

    ``show="motion"`` replays the whole motion: its video and strip get ``_motion``
    in their names, so they never replace the path's (``hdi_motion.mp4``);
    ``show="refined"`` (the learned path) gets ``_refined``.
    """
    base = Path(stem)
    motion = {"motion": "_motion", "refined": "_refined"}.get(show, "")
    return {
        "json": base.with_name(base.name + ".json"),
        "video": base.with_name(f"{base.name}{motion}.mp4"),
        "strip": base.with_name(f"{base.name}{motion}_strip.png"),
        "cspace": base.with_name(base.name + "_cspace.png"),
        "picture": base.with_name(base.name + "_map.png"),
    }


def check_output_paths(
    outputs: Mapping[str, str | os.PathLike[str]], inputs: Iterable[str | os.PathLike[str]]
) -> None:
    """Refuse outputs that would destroy an input, each other, or be the wrong format.

    Args:
      outputs: Kind (a key of :data:`OUTPUT_SUFFIXES`) to the file it will write.
      inputs: Every file the command reads (scene, map, scenario, result JSON).

    Raises:
      InvalidOption: A suffix the kind cannot write, a path that is (or resolves
        to) an input or a folder, or two outputs on one file.
    """
    read = [Path(p) for p in inputs]
    seen: dict[Path, str] = {}
    for kind, value in outputs.items():
        path = Path(value)
        flag = f"--{kind}"
        allowed = OUTPUT_SUFFIXES[kind]
        if path.suffix.lower() not in allowed:
            raise InvalidOption(
                f"{flag} cannot write {str(path)!r}: give a file ending in "
                f"{' or '.join(allowed)} (the format follows the suffix)"
            )
        check_output_file(path, flag)
        for src in read:
            if _same_file(path, src):
                raise InvalidOption(
                    f"{flag} {str(path)!r} is an input of this command ({src}); "
                    "refusing to overwrite it: choose another file"
                )
        key = path.resolve()
        if key in seen:
            raise InvalidOption(f"--{seen[key]} and {flag} both write {str(path)!r}")
        seen[key] = kind


def _same_file(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


#: The longest video rendered: frames x pixels (the frames: :data:`MAX_FRAMES`).
MAX_VIDEO_PIXELS = 36_000 * 640 * 480  # 20 minutes at 30 fps of 640x480


def check_outputs(
    target: Target,
    options: RenderOptions | None = None,
    *,
    video: object = None,
    strip: object = None,
    cspace: object = None,
    picture: object = None,
) -> None:
    """Raise InvalidOption for outputs the target cannot have (before planning).

    Checks the kinds of output against the target, the memory an eager grid for
    ``cspace``/``picture`` needs, and the shortest replay any path could have
    (straight from start to goal) against the render limits (``options``: default
    :class:`RenderOptions`; its values were checked when it was made).
    """
    opts = RenderOptions() if options is None else options
    if (video is not None or strip is not None) and isinstance(target, MapTarget):
        raise InvalidOption("--video and --strip render an arm: they need an MJCF scene")
    if cspace is not None and (isinstance(target, MapTarget) or target.ndim != 3):
        raise InvalidOption("--cspace draws a 3-D C-space: it needs a scene with 3 joints")
    if picture is not None and target.ndim != 2:
        raise InvalidOption(
            f"--picture draws 2-D maps; this one has {target.ndim} dimensions "
            "(use --cspace for 3-D scenes)"
        )
    if (cspace is not None or picture is not None) and isinstance(target, SceneTarget):
        target.world.check_memory(what="--cspace" if cspace is not None else "--picture")
    if (video is not None or strip is not None) and isinstance(target, SceneTarget):
        check_render_length(
            [target.q_start_rad, target.q_goal_rad], fps=opts.fps,
            joint_speed_deg=opts.joint_speed_deg, width=opts.width, height=opts.height,
            video=video is not None, shortest=True,
        )  # fmt: skip


def check_render_length(
    waypoints_rad: Sequence[Any],
    *,
    fps: float,
    joint_speed_deg: float,
    width: int,
    height: int,
    video: bool,
    shortest: bool = False,
) -> int:
    """The frames a replay through these waypoints takes; InvalidOption above the limits.

    Args:
      shortest: The waypoints are only start and goal (before planning): the
        message says that any path takes at least this many frames.
    """
    import numpy as np

    wp = np.asarray(waypoints_rad, dtype=np.float64)
    seconds = float(np.abs(np.diff(wp, axis=0)).max(axis=1, initial=0.0).sum()) / math.radians(
        joint_speed_deg
    )
    span = seconds * fps  # inf or beyond int range for a tiny --joint-speed
    frames = math.floor(span) + 2 if span < 10 * MAX_FRAMES else 10 * MAX_FRAMES
    pixels = frames * width * height
    if frames > MAX_FRAMES or (video and pixels > MAX_VIDEO_PIXELS):
        least = "at least " if shortest else ""
        size = f" of {width}x{height}" if video else ""
        limit = (
            f"{MAX_FRAMES:,} frames"
            if frames > MAX_FRAMES
            else f"{MAX_VIDEO_PIXELS:,} frame pixels ({MAX_VIDEO_PIXELS // (width * height):,} "
            f"frames at {width}x{height})"
        )
        raise InvalidOption(
            f"the replay would take {least}{frames:,} frames{size} ({seconds:,.1f} s at "
            f"{fps:g} fps, {joint_speed_deg:g} deg/s), more than the limit of {limit}: "
            "lower --fps, raise --joint-speed, or make the video smaller"
        )
    return frames


def render_outputs(
    target: Target,
    result: PlanResult,
    options: RenderOptions | None = None,
    *,
    video: str | os.PathLike[str] | None = None,
    strip: str | os.PathLike[str] | None = None,
    cspace: str | os.PathLike[str] | None = None,
    picture: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """Render the requested outputs of one result; return the files written.

    Writes only the files it is given; none of them: nothing.

    Args:
      options: How the video and strip look and what they replay (default
        :class:`RenderOptions`). A video shows a still first and last pose of
        :data:`VIDEO_HOLD_S` each; without ``options.duration`` its motion lasts
        within :data:`VIDEO_BOUNDS_S` when ``options.bounds``.
      video, strip, cspace: Scenes: an MP4 or GIF of the motion, a Fig. 11-style
        strip (PNG), a Fig. 10-style C-space view (PNG, 3-D scenes).
      picture: 2-D: a Fig. 2-6 style picture of Obs, visited cells and path (PNG).
    """
    opts = RenderOptions() if options is None else options
    check_outputs(target, opts, video=video, strip=strip, cspace=cspace, picture=picture)
    written: list[Path] = []
    cells = {"path": result.path, "motion": result.motion, "refined": result.refined_path}[
        opts.show
    ]
    wants_arm = video is not None or strip is not None
    if wants_arm and not cells:
        hint = (
            " (plan with --refine / refine=True; under a time limit it may run out first)"
            if opts.show == "refined" and result.success
            else ""
        )
        raise InvalidOption(
            f"the result has no {opts.show} to replay (status {result.status.value}){hint}"
        )

    if wants_arm:
        hr.select_backend(opts.gl)
        assert isinstance(target, SceneTarget)  # check_outputs refused maps
        check_render_length(
            target.path_q_rad(list(cells)), fps=opts.fps, joint_speed_deg=opts.joint_speed_deg,
            width=opts.width, height=opts.height, video=video is not None,
        )  # fmt: skip
        traj = hr.grid_trajectory(
            target.grid,
            list(cells),
            joint_speed=math.radians(opts.joint_speed_deg),
            fps=opts.fps,
            q_start_rad=target.q_start_rad,
            q_goal_rad=target.q_goal_rad if result.success else None,
        )
        # The renderer takes arrays: the model, the hold pose and the joints' addresses.
        scene = target.scene
        model, adr, hold = scene.model, scene.qpos_adr, scene.hold_qpos
        # Frames on a segment that collides between cells are marked (never shown silently).
        from hdplan.mujoco.between import marked_frames

        marked = marked_frames(scene, traj.times, traj.waypoints_rad, traj.waypoint_times)
        if video is not None:
            seconds = _video_seconds(traj.duration, opts.duration, opts.bounds)
            video_traj = traj
            if traj.duration > 0 and seconds != traj.duration:
                video_traj = hr.grid_trajectory(
                    target.grid,
                    list(cells),
                    joint_speed=math.radians(opts.joint_speed_deg) * traj.duration / seconds,
                    fps=opts.fps,
                    q_start_rad=target.q_start_rad,
                    q_goal_rad=target.q_goal_rad if result.success else None,
                )
            video_marked = marked  # the re-timed video's frames, marked as its own
            if video_traj is not traj:
                times, rad = video_traj.times, video_traj.waypoints_rad
                video_marked = marked_frames(scene, times, rad, video_traj.waypoint_times)
            written.append(
                hr.render_motion_video(
                    model,
                    video_traj,
                    video,
                    hold_s=VIDEO_HOLD_S,
                    fps=opts.fps,
                    width=opts.width,
                    height=opts.height,
                    camera=opts.camera,
                    quality=opts.quality,
                    backend=opts.gl,
                    progress=opts.progress,
                    qpos_adr=adr,
                    hold_qpos=hold,
                    marked=video_marked,
                )
            )
        if strip is not None:
            image = hr.render_strip(
                model, traj, None, camera=opts.camera, backend=opts.gl, qpos_adr=adr, hold_qpos=hold
            )
            save_image(mark_frame(image, tint=0.0) if marked.any() else image, strip)
            written.append(Path(strip))
    if cspace is not None:
        assert isinstance(target, SceneTarget)  # check_outputs refused maps
        occ = target.full_occupancy(progress=opts.progress)
        hr.render_cspace(
            occ,
            cspace,
            path_cells=result.path,
            visited_cells=result.visited,
            refined_cells=result.refined_path,
            ranges_rad=target.grid.ranges,
            periodic=target.grid.periodic,
            joint_names=target.scene.joint_names,
            title=f"{target.name}: {result.planner} ({result.status.value})",
            closeup=True,
        )
        written.append(Path(cspace))
    if picture is not None:
        labels, periodic = picture_axes(target)
        save_result_picture(target.full_occupancy(progress=opts.progress), result, picture,
                            axis_labels=labels, periodic=periodic)  # fmt: skip
        written.append(Path(picture))
    return written


#: A video's motion lasts between these [s] unless its joint speed or duration is given.
VIDEO_BOUNDS_S = (4.0, 20.0)
#: The first and the last pose of a video are shown this long, still [s].
VIDEO_HOLD_S = 0.75


def _video_seconds(natural: float, duration: float | None, bounds: bool) -> float:
    """How long a video's motion lasts: ``duration``, else the natural length (at the
    joint speed asked for), within :data:`VIDEO_BOUNDS_S` when ``bounds``."""
    if duration is not None:
        return float(duration)
    if not bounds or natural <= 0:
        return natural
    lo, hi = VIDEO_BOUNDS_S
    return min(max(natural, lo), hi)


def picture_axes(target: Target) -> tuple[tuple[str, str], tuple[bool, bool]]:
    """The axis labels of a 2-D picture and which axes are circular: a map's rows and
    columns, or a 2-joint scene's joints with their ranges [deg]."""
    if isinstance(target, SceneTarget):
        grid = target.grid
        labels = []
        for i, name in enumerate(target.scene.joint_names[:2]):
            lo, hi = (math.degrees(float(v)) for v in grid.ranges[i])
            seam = ", circular" if grid.periodic[i] else ""
            labels.append(f"{name} [{lo:.4g}, {hi:.4g}] deg{seam}")
        periodic = (bool(grid.periodic[0]), bool(grid.periodic[1]))
        return (labels[0], labels[1]), periodic
    per = [bool(p) for p in getattr(target.world, "periodic", ()) or ()] + [False, False]
    return ("row", "column"), (per[0], per[1])


def save_result_picture(
    occupancy: npt.NDArray[np.bool_],
    result: PlanResult,
    path: str | os.PathLike[str],
    *,
    axis_labels: tuple[str, str] | None = ("row", "column"),
    periodic: tuple[bool, bool] = (False, False),
) -> npt.NDArray[np.uint8]:
    """A Fig. 2-6 style picture of one result on its 2-D map: Obs, the visited cells,
    the robot's motion (sensor-based planners only, coloured by how often it passed
    each cell) and the path, with axis labels and circular axes' seam crossings;
    returns the image."""
    return hr.save_map_picture(
        occupancy,
        result.path,
        result.visited,
        path,
        motion_cells=result.motion if _sensor_based(result.planner) else (),
        motion_heat=_sensor_based(result.planner),
        heat_width=hr.heat_width(occupancy.shape),
        scale=_picture_scale(occupancy.shape),
        axis_labels=axis_labels,
        periodic=periodic,
    )


def _sensor_based(planner: str) -> bool:
    """Whether a result's motion is a robot's real motion (not an executed path)."""
    spec = PLANNERS.get(planner)
    return spec is not None and spec.sensor_based


def _picture_scale(shape: Sequence[int]) -> int:
    """Pixels per cell so that a map picture is at least ~PICTURE_MIN_PX wide."""
    return max(1, PICTURE_MIN_PX // max(shape))
