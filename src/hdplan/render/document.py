"""The result file: the JSON document a planning run writes, and its one reader.

:func:`result_document` records a result with its grid and its source (portably:
relative path, sha256, the compiled model's sha256); :func:`load_result` reads it
back, checks it (:func:`check_result_schema`) and rebuilds the target it was
planned on, with warnings when the source changed since.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdplan.errors import InvalidOption
from hdplan.files import read_regular, write_text
from hdplan.grid import in_grid
from hdplan.mujoco.versions import mujoco_version
from hdplan.planners import PLANNERS
from hdplan.result import PlanResult
from hdplan.targets import SceneTarget, Target, load_target, models_dir

if TYPE_CHECKING:
    from hdplan.mujoco.between import BetweenCells

FORMAT = "hdplan-result/1"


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
