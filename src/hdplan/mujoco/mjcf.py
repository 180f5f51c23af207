"""MJCF files in: compiling one, MuJoCo's messages about it, what its XML declares.

:meth:`hdplan.Scene.from_file` compiles a scene through :func:`compile_file`, which
refuses, with one line that says what to fix, a path that is no MJCF file, XML that
MuJoCo cannot compile, and keyframes that MuJoCo would pad with zeros. MuJoCo's
warnings while compiling are collected (:func:`mujoco_warnings`) rather than
printed, and its log file goes into the cache folder (:func:`route_mujoco_log`).
The compiled model cannot tell some declarations apart (``range="0 0"`` and no
range at all): :func:`declared_joint_attrs` reads them from the XML.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from xml.etree import ElementTree

import mujoco

from hdplan.errors import SceneError
from hdplan.files import default_cache_dir, regular_file_or_none

__all__ = [
    "MUJOCO_DEFAULT_LOG",
    "check_keyframe_sizes",
    "check_mjcf_suffix",
    "compile_file",
    "declared_joint_attrs",
    "limited_false",
    "mujoco_message",
    "mujoco_warnings",
    "route_mujoco_log",
]


def compile_file(path: str | os.PathLike[str]) -> tuple[Path, mujoco.MjModel, tuple[str, ...]]:
    """Compile an MJCF scene file. Includes and mesh files resolve relative to the file.

    Args:
      path: The MJCF (.xml) file, e.g. ``models/hd_arm/scene.xml``.

    Returns:
      (the file's absolute path, the compiled model, MuJoCo's warnings while
      compiling as ``"MuJoCo: ..."`` lines, each once).

    Raises:
      SceneError: The file does not exist, is no MJCF file, or MuJoCo cannot
        compile it.
    """
    # Absolute, so that the model (which records its asset paths) and hence the
    # cache key are the same from any working directory.
    p = Path(path).expanduser().resolve()
    kind = regular_file_or_none(p)
    if kind is not None and kind != "a folder":
        raise SceneError(
            f"scene file {str(p)!r} is {kind}, not a regular file: give an MJCF (.xml) file"
        )
    if not p.is_file():
        hint = (
            f"it is a directory; pass an MJCF file inside it, e.g. {p / 'scene.xml'}"
            if p.is_dir()
            else "check the path (relative paths start at the current directory "
            f"{Path.cwd()}), e.g. models/hd_arm/scene.xml"
        )
        raise SceneError(f"scene file {str(p)!r} does not exist: {hint}")
    check_mjcf_suffix(p)
    try:
        with mujoco_warnings() as caught:
            model = mujoco.MjModel.from_xml_path(str(p))
    except ValueError as exc:
        raise SceneError(
            f"MuJoCo cannot load the MJCF file {str(p)!r}: {mujoco_message(exc)}; fix "
            "the XML there, or check that every included file and mesh exists relative "
            "to the scene file"
        ) from exc
    with mujoco_warnings():  # the NaN warning again, for the spec
        check_keyframe_sizes(p, model)
    return p, model, tuple(f"MuJoCo: {w.strip()}" for w in dict.fromkeys(caught))


def check_mjcf_suffix(path: Path) -> None:
    """Refuse a file that is neither a map hdplan reads nor, by its suffix, an MJCF scene."""
    from hdplan.maps import MAP_SUFFIXES

    if path.suffix.lower() in _NOT_MJCF:
        raise SceneError(
            f"{path.name}: {path.suffix} is no map format hdplan reads, nor an MJCF scene "
            f"(.xml); maps are {', '.join(MAP_SUFFIXES)} (convert the image to .png)"
        )


# Suffixes of files that are no MJCF scene: images hdplan does not read as maps.
_NOT_MJCF = (".webp", ".svg", ".ico", ".heic", ".avif", ".jp2", ".psd", ".npy", ".npz", ".json")


def mujoco_message(exc: BaseException) -> str:
    """MuJoCo's multi-line compile error in one line: the error, its element and line.

    ``"Error: unknown attribute\nElement 'joint', line 3\n"`` becomes
    ``"unknown attribute (element 'joint', line 3)"``.
    """
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    head = lines[0].removeprefix("Error:").strip()
    where = "; ".join(lines[1:])
    if where:
        where = where[0].lower() + where[1:]
    return f"{head} ({where})" if where else head


@contextlib.contextmanager
def mujoco_warnings() -> Iterator[list[str]]:
    """MuJoCo's warnings (printed on stderr by default) collected into a list instead."""
    caught: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    try:
        yield caught
    finally:
        mujoco.set_mju_user_warning(previous)


def check_keyframe_sizes(path: Path, model: mujoco.MjModel) -> None:
    """Refuse keyframes that give fewer qpos values than the model has (MuJoCo pads
    them with zeros without a word, which would silently move the other joints)."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception:  # the model compiled; a spec that does not parse is not our check
        return
    for key in spec.keys:
        given = len(key.qpos)
        if 0 < given < model.nq:
            raise SceneError(
                f"keyframe {key.name!r} of {path.name} gives {given} qpos values, the model "
                f"has nq = {model.nq}: write all {model.nq} (MuJoCo would fill the rest "
                "with zeros)"
            )


def declared_joint_attrs(path: Path) -> dict[str, dict[str, str]]:
    """The ``range`` and ``limited`` attributes written on each named ``<joint>`` of an
    MJCF file and the files it includes (what the compiled model cannot tell apart:
    ``range="0 0"`` and no range). Unreadable files give what was read."""
    out: dict[str, dict[str, str]] = {}
    todo: list[Path] = [path]
    seen: set[Path] = set()
    while todo and len(seen) < 64:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        try:
            root = ElementTree.parse(f).getroot()
        except (OSError, ElementTree.ParseError):
            continue
        for el in root.iter():
            if el.tag == "joint" and el.get("name"):
                attrs = {k: v for k, v in el.attrib.items() if k in ("range", "limited")}
                out.setdefault(str(el.get("name")), attrs)
            elif el.tag == "include" and el.get("file"):
                for base in (f.parent, path.parent):
                    cand = base / str(el.get("file"))
                    if cand.is_file():
                        todo.append(cand)
                        break
    return out


def limited_false(path: Path | None, name: str, declared: Mapping[str, str]) -> bool:
    """Whether joint ``name`` says limited="false", on itself or through its defaults
    (MjSpec resolves the default classes)."""
    if path is not None:
        try:
            with mujoco_warnings():
                joint = mujoco.MjSpec.from_file(str(path)).joint(name)
        except Exception:  # the model compiled; a spec that does not parse is not our check
            joint = None
        if joint is not None:
            return bool(joint.limited == mujoco.mjtLimited.mjLIMITED_FALSE)
    return declared.get("limited", "").strip().lower() == "false"


#: MuJoCo's own default log file: MUJOCO_LOG.TXT in the current folder.
MUJOCO_DEFAULT_LOG = "MUJOCO_LOG.TXT"


def route_mujoco_log() -> Path | None:
    """Point MuJoCo's log file (``mjLogConfig.logfile``, by default MUJOCO_LOG.TXT in
    the current folder) into the cache folder: ``<cache>/MUJOCO_LOG.TXT``.

    Only while it is MuJoCo's default, so that a program that chose its own log file
    keeps it. Returns the log file now used, or None where it stays MuJoCo's choice
    (the cache folder cannot be made, or another file was chosen).
    """
    config = mujoco.MjLogConfig.get()
    if config.logfile != MUJOCO_DEFAULT_LOG:
        return None if config.logfile != str(_routed_log()) else _routed_log()
    path = _routed_log()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    config.logfile = str(path)
    config.set()
    return path


def _routed_log() -> Path:
    return (default_cache_dir() / MUJOCO_DEFAULT_LOG).resolve()
