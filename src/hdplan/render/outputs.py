"""What a planning run leaves behind: the JSON document, videos, pictures.

Every file is written to a temporary name beside its final one and moved into
place when complete, so a re-run never half-overwrites a good file.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

import hdplan.render as hr
from hdplan.errors import InvalidOption
from hdplan.files import check_output_file, read_regular, write_text
from hdplan.grid import in_grid
from hdplan.mujoco.versions import mujoco_version
from hdplan.planners import PLANNERS
from hdplan.render._files import PICTURE_SUFFIXES, save_image
from hdplan.render.motion import mark_frame
from hdplan.render.video import VIDEO_SUFFIXES
from hdplan.result import PlanResult
from hdplan.targets import MapTarget, SceneTarget, Target, load_target, models_dir, scene_name

if TYPE_CHECKING:
    from hdplan.mujoco.between import BetweenCells
    from hdplan.render import CameraSpec

FORMAT = "hdplan-result/1"

# What a video or strip can replay: the selected path, the whole motion, the learned path.
SHOW = ("path", "motion", "refined")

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


def file_sha256(path: str | os.PathLike[str]) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def result_document(
    target: Target,
    result: PlanResult,
    *,
    relative_to: str | os.PathLike[str] | None = None,
    between: BetweenCells | None = None,
) -> dict[str, Any]:
    """The result's ``to_dict()`` plus the grid, the source and the path in joint values.

    The source is recorded portably: its path relative to the document's folder
    (``relative_to``; default the current folder), its sha256, for a shipped model
    also its path under ``models/``, and for a scene the sha256 of the compiled
    collision model. Never an absolute path of the machine that wrote it.

    Args:
      relative_to: The folder the document will be written to: the source file's
        path is stored relative to it, so that a folder of results and models can
        move (:func:`load_result` resolves it back).
      between: Scenes: what :func:`hdplan.mujoco.between.check_between` found on the
        result's motions (``between_cells``); None: checked now.
    """
    doc = result.to_dict()
    doc["format"] = FORMAT
    doc["mujoco"] = mujoco_version()  # what compiled the model and checked the cells
    doc["grid"] = target.grid_info()
    source = target.source.resolve()
    folder = Path("." if relative_to is None else relative_to).resolve()
    info: dict[str, Any] = {
        "kind": target.kind,
        "path": Path(os.path.relpath(source, folder)).as_posix(),
        "sha256": file_sha256(source),
    }
    models = models_dir().resolve()
    if source.is_relative_to(models):
        info["shipped"] = source.relative_to(models).as_posix()
    if isinstance(target, SceneTarget):
        info["model_sha256"] = hashlib.sha256(target.scene.collision_model_bytes()).hexdigest()
    doc["source"] = {**info, **target.settings}
    doc["path_q_rad"] = target.path_q_rad(result.path)
    if result.refined_path:
        doc["refined_path_q_rad"] = target.path_q_rad(result.refined_path)
    if isinstance(target, SceneTarget):
        doc["q_start_rad"] = target.q_start_rad.tolist()
        doc["q_goal_rad"] = target.q_goal_rad.tolist()
        from hdplan.mujoco.between import check_between  # imports mujoco: MUJOCO_GL is set by now

        found = check_between(target, result) if between is None else between
        doc["between_cells"] = found.to_dict()
    return doc


def write_json(path: str | os.PathLike[str], doc: dict[str, Any]) -> Path:
    return write_text(path, json.dumps(doc, indent=1) + "\n")


@dataclasses.dataclass(frozen=True)
class SavedResult:
    """A result read back from the JSON file ``hdplan plan --json`` wrote.

    Attributes:
      path: The file.
      result: The result.
      target: The target it was planned on, rebuilt from its source file.
      warnings: What changed since it was written (the source file, its compiled
        model): the replay may then show collisions.
      notes: What differs but changes nothing the replay shows: a result made with
        another MuJoCo version, from the same scene file (one line).
    """

    path: Path
    result: PlanResult
    target: Target
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


def load_result(path: str | os.PathLike[str], *, scene_only: str | None = None) -> SavedResult:
    """Read a result file: the one reader of the format :func:`result_document` writes.

    Args:
      path: A JSON written by ``hdplan plan --json``.
      scene_only: Why the caller needs a result planned on a scene (e.g. "view
        replays an arm in a scene"): a result planned on a map is then refused with
        this reason, before its map is read. None: either kind.

    Raises:
      InvalidOption: The file is missing, not a result, incomplete or edited (its
        grid or cells do not fit its source), or a map result with ``scene_only``.
    """
    doc, result = _read_document(path)
    if scene_only is not None and doc.get("source", {}).get("kind") != "scene":
        raise InvalidOption(f"{path} was planned on a map: {scene_only}")
    target = _result_target(doc)
    warnings, notes = _check_result(doc, result, target)
    return SavedResult(Path(path), result, target, tuple(warnings), tuple(notes))


#: The largest result file read [bytes], and the deepest nesting of its JSON.
MAX_RESULT_BYTES = 64 * 2**20
MAX_RESULT_DEPTH = 8


def _depth_above(doc: Any, limit: int) -> bool:
    """Whether the JSON value nests lists and objects more than ``limit`` deep."""
    level = [doc]
    for _ in range(limit):
        nxt: list[Any] = []
        for v in level:
            if isinstance(v, dict):
                nxt += [x for x in v.values() if isinstance(x, dict | list)]
            elif isinstance(v, list):
                nxt += [x for x in v if isinstance(x, dict | list)]
        if not nxt:
            return False
        level = nxt
    return True


def _read_document(path: str | os.PathLike[str]) -> tuple[dict[str, Any], PlanResult]:
    """The JSON document and its result, the source path resolved beside the file."""
    p = Path(path)
    data = read_regular(p, max_bytes=MAX_RESULT_BYTES, what="result file")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:  # ValueError: also a 5000-digit number
        raise InvalidOption(f"{p} is not a JSON result file ({e})") from None
    except RecursionError:
        doc = None  # nested too deep for the parser: said below
    if doc is None or _depth_above(doc, MAX_RESULT_DEPTH):
        raise InvalidOption(
            f"{p} is nested deeper than the {MAX_RESULT_DEPTH} levels an hdplan result has; "
            "it is not a result written by 'hdplan plan --json'"
        )
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InvalidOption(f"{p} is not an hdplan result (written by 'hdplan plan --json')")
    check_result_schema(doc, p)
    source = doc["source"]
    if isinstance(source.get("path"), str):  # relative to the document's folder
        beside = (p.parent / source["path"]).resolve()
        shipped = source.get("shipped")
        if not beside.exists() and isinstance(shipped, str) and (models_dir() / shipped).exists():
            beside = models_dir() / shipped  # a shipped model, wherever this clone is
        elif not beside.exists() and isinstance(source.get("abs_path"), str):
            beside = Path(source["abs_path"])  # written before results were portable
        source["path"] = str(beside)
    try:
        return doc, PlanResult.from_dict(doc)
    except (KeyError, ValueError, TypeError) as e:
        raise InvalidOption(
            f"{p} is not a complete hdplan result ({type(e).__name__}: {e})"
        ) from None


# The fields of a result document and their kinds (check_result_schema).
_INT_FIELDS = ("N", "checks", "hits", "expansions")
_REAL_FIELDS = ("S", "S_lb", "S_route", "P", "wall_time")
_CELL_LISTS = ("path", "motion", "visited", "hit_nodes", "leave_nodes", "refined_path")
# The largest cell index a result may hold (cells are numbered in 64 bits).
_MAX_INDEX = 1 << 62


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_real(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check_result_schema(doc: Mapping[str, Any], path: str | os.PathLike[str] = "result") -> None:
    """Raise unless a result document has every field of the right type, its cells are
    lists of integers of the grid's dimension, and its shape, grid and planner agree.

    Raises:
      InvalidOption: Naming the first field that is wrong.
    """

    def bad(what: str) -> InvalidOption:
        return InvalidOption(
            f"{path} is not a complete hdplan result: {what}; is the file edited? Plan again "
            "with 'hdplan plan --json=PATH'"
        )

    src = doc.get("source")
    if not isinstance(src, dict):
        raise bad("no 'source' object (the scene or map it was planned on)")
    if src.get("kind") not in ("scene", "map"):
        raise bad(f"source.kind must be 'scene' or 'map', got {src.get('kind')!r}")
    if not isinstance(src.get("path"), str):
        raise bad(f"source.path must be a file name (a string), got {src.get('path')!r}")
    shape = doc.get("shape")
    if not (isinstance(shape, list) and len(shape) >= 2
            and all(_is_int(n) and 1 <= n <= _MAX_INDEX for n in shape)):  # fmt: skip
        raise bad(f"shape must be a list of 2 or more sizes >= 1, got {shape!r}")
    grid = doc.get("grid")
    if grid is not None:
        if not isinstance(grid, dict):
            raise bad("grid must be an object")
        if grid.get("shape") != shape:
            raise bad(f"grid.shape {grid.get('shape')!r} contradicts shape {shape!r}")
        if grid.get("kind", src["kind"]) != src["kind"]:
            raise bad(f"grid.kind {grid.get('kind')!r} contradicts source.kind {src['kind']!r}")
    planner = doc.get("planner")
    if not isinstance(planner, str) or planner not in PLANNERS:
        raise bad(f"planner {planner!r} is not one of {', '.join(PLANNERS)}")
    if not PLANNERS[planner].applies_to(len(shape)):
        raise bad(f"planner {planner!r} does not plan on a {len(shape)}-D grid")
    options = doc.get("options", {})
    if not isinstance(options, dict) or set(options) - set(PLANNERS[planner].option_names):
        raise bad(f"options {options!r} are not options of {planner}")
    for k in _INT_FIELDS:
        if not (_is_int(doc.get(k)) and 0 <= doc[k] <= _MAX_INDEX):
            raise bad(f"{k} must be an integer >= 0, got {doc.get(k)!r}")
    for k in _REAL_FIELDS:
        if not (_is_real(doc.get(k)) and doc[k] >= 0):
            raise bad(f"{k} must be a finite number >= 0, got {doc.get(k)!r}")
    if doc.get("P_refined") is not None and not _is_real(doc["P_refined"]):
        raise bad(f"P_refined must be a number or null, got {doc['P_refined']!r}")
    for k in ("success", "corner_cutting"):
        if k in doc and not isinstance(doc[k], bool):
            raise bad(f"{k} must be true or false, got {doc[k]!r}")

    def is_cell(c: object) -> bool:
        return (isinstance(c, list) and len(c) == len(shape)
                and all(_is_int(x) and abs(x) <= _MAX_INDEX for x in c))  # fmt: skip

    for k in ("start", "goal"):
        if not is_cell(doc.get(k)):
            raise bad(f"{k} must be a cell of {len(shape)} integers, got {doc.get(k)!r}")
    for k in _CELL_LISTS:
        cells = doc.get(k, [])
        if not isinstance(cells, list):
            raise bad(f"{k} must be a list of cells")
        for i, c in enumerate(cells):
            if not is_cell(c):
                text = repr(c) if len(repr(c)) <= 60 else repr(c)[:57] + "..."
                raise bad(f"{k} cell {i} must be {len(shape)} integers, got {text}")


#: The longest replay rendered: frames (strip and video), and frames x pixels (video).
MAX_FRAMES = 100_000
MAX_VIDEO_PIXELS = 36_000 * 640 * 480  # 20 minutes at 30 fps of 640x480


def check_outputs(
    target: Target,
    *,
    video: object = None,
    strip: object = None,
    cspace: object = None,
    picture: object = None,
    show: str = "path",
    fps: float = 30.0,
    joint_speed_deg: float = 90.0,
    width: int = 640,
    height: int = 480,
) -> None:
    """Raise InvalidOption for outputs the target cannot have (before planning).

    Checks the kinds of output against the target, the memory an eager grid for
    ``cspace``/``picture`` needs, and the shortest replay any path could have
    (straight from start to goal) against the render limits.
    """
    if show not in SHOW:
        raise InvalidOption(f"show must be one of {', '.join(map(repr, SHOW))}, got {show!r}")
    if (video is not None or strip is not None) and isinstance(target, MapTarget):
        raise InvalidOption("--video and --strip render an arm: they need an MJCF scene")
    if cspace is not None and (isinstance(target, MapTarget) or target.ndim != 3):
        raise InvalidOption("--cspace draws a 3-D C-space: it needs a scene with 3 joints")
    if picture is not None and target.ndim != 2:
        raise InvalidOption(
            f"--picture draws 2-D maps; this one has {target.ndim} dimensions "
            "(use --cspace for 3-D scenes)"
        )
    for name, v in (("fps", fps), ("joint_speed", joint_speed_deg)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InvalidOption(f"--{name.replace('_', '-')} must be a number > 0, got {v!r}")
    if (cspace is not None or picture is not None) and isinstance(target, SceneTarget):
        target.world.check_memory(what="--cspace" if cspace is not None else "--picture")
    if (video is not None or strip is not None) and isinstance(target, SceneTarget):
        check_render_length(
            [target.q_start_rad, target.q_goal_rad], fps=fps, joint_speed_deg=joint_speed_deg,
            width=width, height=height, video=video is not None, shortest=True,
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


def _result_target(doc: Mapping[str, Any]) -> Target:
    """Rebuild the target a result document was planned on."""
    src = doc["source"]
    if src.get("kind") == "scene":
        res = src.get("resolution")
        if isinstance(res, bool) or not isinstance(res, int):
            raise InvalidOption(
                f"the result's resolution must be an integer, got {res!r}; "
                "is the file edited? Plan again with 'hdplan plan --json'"
            )
        margin = src.get("margin", 0.0)
        if not isinstance(margin, int | float) or not math.isfinite(margin) or margin < 0:
            raise InvalidOption(f"the result's margin must be a number >= 0, got {margin!r}")
        for k in ("start", "goal", "hold"):
            if src.get(k) is not None and not isinstance(src[k], str):
                raise InvalidOption(f"the result's source {k} must be a string, got {src[k]!r}")
        joints = src.get("joints")
        if joints is not None and not (
            isinstance(joints, list) and all(isinstance(j, str) for j in joints)
        ):
            raise InvalidOption(f"the result's joints must be a list of names, got {joints!r}")
        cells = src.get("cells", "centre")
        if cells not in ("centre", "certified"):
            raise InvalidOption(
                f"the result's cells must be 'centre' or 'certified', got {cells!r}"
            )
        wrap = src.get("wrap") or []
        if not (isinstance(wrap, list) and all(isinstance(j, str) for j in wrap)):
            raise InvalidOption(f"the result's wrap must be a list of joint names, got {wrap!r}")
        depth = src.get("certify_depth")
        if depth is not None and (isinstance(depth, bool) or not isinstance(depth, int)):
            raise InvalidOption(f"the result's certify_depth must be an integer, got {depth!r}")
        return load_target(
            src["path"],
            resolution=res,
            joints=joints,
            hold=src.get("hold"),
            start=src.get("start"),
            goal=src.get("goal"),
            margin=float(margin),
            cells=cells,
            wrap=wrap,
            # written before refinement: certified meant depth 0
            certify_depth=(0 if depth is None else depth) if cells == "certified" else None,
        )
    start, goal = (",".join(str(v) for v in doc[k]) for k in ("start", "goal"))
    return load_target(src["path"], start=start, goal=goal)


def _check_result(
    doc: Mapping[str, Any], result: PlanResult, target: Target
) -> tuple[list[str], list[str]]:
    """Check a result read from a file against the target it names.

    Raises:
      InvalidOption: The result cannot have come from this target: its grid has
        another shape, a cell lies outside it, or consecutive cells of its path or
        motion are not neighbours.

    Returns:
      Warnings: the source file or its compiled model changed since the result
      was written (the replay may then show collisions); and notes: the result was
      made with another MuJoCo version. The compiled model's bytes (MJB) differ
      between MuJoCo versions, so they are compared only under the same version;
      under another one a scene file that is unchanged gets a one-line note.
    """
    shape = tuple(int(n) for n in target.world.shape)
    if tuple(result.shape) != shape:
        raise InvalidOption(
            f"the result was planned on a grid of shape {tuple(result.shape)}, its source "
            f"gives {shape}; plan again with 'hdplan plan --json'"
        )
    for what, cells in (("path", result.path), ("motion", result.motion),
                        ("visited", result.visited)):  # fmt: skip
        for i, c in enumerate(cells):
            if len(c) != len(shape) or not in_grid(c, shape):
                raise InvalidOption(f"the result's {what} cell {i}, {c}, lies outside {shape}")
        if what == "visited":
            continue
        for i in range(1, len(cells)):
            a, b = cells[i - 1], cells[i]
            if max(abs(x - y) for x, y in zip(a, b, strict=True)) > 1:
                raise InvalidOption(
                    f"the result's {what} jumps from {a} to {b} (cells {i - 1} and {i} are "
                    "not neighbours): the file was edited or is damaged"
                )
    warnings: list[str] = []
    notes: list[str] = []
    src = doc.get("source", {})
    file_changed = isinstance(src.get("sha256"), str) and src["sha256"] != file_sha256(
        target.source
    )
    if file_changed:
        warnings.append(f"{target.source} changed since the result was written")
    made_with = doc.get("mujoco")
    now_version = mujoco_version()
    other_version = isinstance(made_with, str) and made_with != now_version
    if isinstance(target, SceneTarget) and isinstance(src.get("model_sha256"), str):
        now = hashlib.sha256(target.scene.collision_model_bytes()).hexdigest()
        if now != src["model_sha256"] and not other_version:
            unnamed = (
                "" if isinstance(made_with, str)
                else " (the result names no MuJoCo version: another version also differs)"
            )  # fmt: skip
            warnings.append(
                f"the compiled model of {target.source.name} changed since the result was "
                f"written; the replay may pass through obstacles{unnamed}"
            )
    if other_version and not file_changed:
        notes.append(
            f"made with MuJoCo {made_with}, re-rendered with {now_version}: same scene file "
            "(compiled models are compared only under one MuJoCo version)"
        )
    return warnings, notes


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
    video_duration: float | None = None,
    video_bounds: bool = True,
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
      video_duration: The video's motion lasts this long [s] (the joints' speed
        scaled to it), between a still first and last pose of
        :data:`VIDEO_HOLD_S` each. None: at ``joint_speed_deg``, within
        :data:`VIDEO_BOUNDS_S` when ``video_bounds``.
      video_bounds: Without ``video_duration``: speed the replay up or slow it down
        so that the motion lasts between the bounds :data:`VIDEO_BOUNDS_S` (False:
        exactly ``joint_speed_deg``, as a user who gave ``--joint-speed`` asked).
    """
    if video_duration is not None and not (
        isinstance(video_duration, int | float) and math.isfinite(video_duration)
        and 0 < video_duration * fps <= MAX_FRAMES
    ):  # fmt: skip
        raise InvalidOption(
            f"--duration must be a number of seconds > 0 and at most {MAX_FRAMES:,} frames "
            f"at {fps:g} fps, got {video_duration!r}"
        )
    check_outputs(
        target, video=video, strip=strip, cspace=cspace, picture=picture, show=show, fps=fps,
        joint_speed_deg=joint_speed_deg, width=width, height=height,
    )  # fmt: skip
    written: list[Path] = []
    cells = {"path": result.path, "motion": result.motion, "refined": result.refined_path}[show]
    wants_arm = video is not None or strip is not None
    if wants_arm and not cells:
        hint = (
            " (plan with --refine / refine=True; under a time limit it may run out first)"
            if show == "refined" and result.success
            else ""
        )
        raise InvalidOption(
            f"the result has no {show} to replay (status {result.status.value}){hint}"
        )

    if wants_arm:
        hr.select_backend(gl)
        assert isinstance(target, SceneTarget)  # check_outputs refused maps
        check_render_length(
            target.path_q_rad(list(cells)), fps=fps, joint_speed_deg=joint_speed_deg,
            width=width, height=height, video=video is not None,
        )  # fmt: skip
        traj = hr.grid_trajectory(
            target.grid,
            list(cells),
            joint_speed=math.radians(joint_speed_deg),
            fps=fps,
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
            seconds = _video_seconds(traj.duration, video_duration, video_bounds)
            video_traj = traj
            if traj.duration > 0 and seconds != traj.duration:
                video_traj = hr.grid_trajectory(
                    target.grid,
                    list(cells),
                    joint_speed=math.radians(joint_speed_deg) * traj.duration / seconds,
                    fps=fps,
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
                    fps=fps,
                    width=width,
                    height=height,
                    camera=camera,
                    quality=quality,
                    backend=gl,
                    progress=progress,
                    qpos_adr=adr,
                    hold_qpos=hold,
                    marked=video_marked,
                )
            )
        if strip is not None:
            image = hr.render_strip(
                model, traj, None, camera=camera, backend=gl, qpos_adr=adr, hold_qpos=hold
            )
            save_image(mark_frame(image, tint=0.0) if marked.any() else image, strip)
            written.append(Path(strip))
    if cspace is not None:
        assert isinstance(target, SceneTarget)  # check_outputs refused maps
        occ = target.full_occupancy(progress=progress)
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
        save_result_picture(target.full_occupancy(progress=progress), result, picture,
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
