"""The ``hdplan`` command: plan, compare, sample, render, view, scenes.

Every bad input ends with a one- or two-line message on stderr and exit status 2,
without a traceback (``--debug`` shows one).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar, NoReturn

import hdplan.render as hr
from hdplan import maps
from hdplan.api import plan
from hdplan.errors import HdplanError, InvalidOption, RenderError, UnknownName
from hdplan.files import check_output_file, regular_file_or_none, write_text
from hdplan.grid import difference, make_periods
from hdplan.kernels import cache as kernel_cache
from hdplan.mujoco.cellmode import DEFAULT_LEAF_BITS, check_certify_depth
from hdplan.numtext import parse_float, parse_int
from hdplan.planners import PLANNERS, PlannerSpec, peers
from hdplan.planners.base import option_fields
from hdplan.planners.peers import DEFAULT_SEED, DEFAULT_TIME_LIMIT, PEER_NAMES
from hdplan.render import FreeCamera
from hdplan.render.backend import VALID_BACKENDS
from hdplan.render.outputs import (
    check_output_paths,
    check_outputs,
    default_output_dir,
    default_output_names,
    load_result,
    output_stem,
    render_outputs,
    result_document,
    write_json,
)
from hdplan.targets import (
    DEFAULT_RESOLUTION,
    MapTarget,
    SceneTarget,
    Target,
    load_target,
    models_dir,
    resolve,
    scene_name,
    shipped_scenes,
)
from hdplan.view import server as view
from hdplan.view.server import LOOPBACK, check_address

EXIT_ERROR = 2
EXIT_NO_PATH = 1
RENDERS = Path("renders")
# Start and goal farther apart than this many cells on an axis get a note before
# planning: any planner then needs at least as many checks (seconds per million).
LONG_WALK_CELLS = 1_000_000

# Output options take their PATH only after '=' (`--json=out.json`); a bare `--json`
# writes the default file. So `hdplan plan --json mine.xml` plans mine.xml: an output
# option never swallows the positional input that follows it.
_DEFAULT = ""  # an output flag given without a path: use its default file
_bare_output_given = False  # for the hint when a bare flag leaves a stray argument
_bare_outputs: list[str] = []  # the bare output flags given, in order (for the hints)


def main(argv: Sequence[str] | None = None) -> int:
    global _bare_output_given
    _bare_output_given = False
    _bare_outputs.clear()
    _escape_unencodable()
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_ERROR
    kernel_cache.announce_compilation(_progress(args))
    try:
        _check_environment()
        return int(args.run(args))
    except KeyboardInterrupt:
        print("hdplan: interrupted", file=sys.stderr)
        return 130
    except (HdplanError, OSError) as e:
        if args.debug:
            raise
        # One line, whatever the message (a library's may hold several).
        text = "; ".join(line.strip() for line in str(e).splitlines() if line.strip())
        print(f"hdplan {args.command}: error: {text}", file=sys.stderr)
        return EXIT_ERROR


def _escape_unencodable() -> None:
    """Print what the terminal's encoding cannot show as escapes (``\\xe8``), not fail
    (``PYTHONIOENCODING=ascii`` and a scene named in Unicode)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="backslashreplace")


# MUJOCO_GL values MuJoCo's Python bindings accept besides the back ends' names.
_GL_SWITCHES = ("", "disable", "disabled", "off", "false", "0", "enable", "enabled", "on",
                "true", "1")  # fmt: skip


def _check_environment() -> None:
    """Refuse environment variables that would break a library on import, mid-run."""
    gl = os.environ.get("MUJOCO_GL")
    if gl is not None and gl.strip().lower() not in (*VALID_BACKENDS, *_GL_SWITCHES):
        raise InvalidOption(
            f"MUJOCO_GL={gl!r} is not an OpenGL back end MuJoCo knows; set it to one of "
            f"{', '.join(VALID_BACKENDS)} (or disable), or unset it"
        )
    import hdplan

    threads = hdplan._REFUSED_ENV.get("NUMBA_NUM_THREADS", os.environ.get("NUMBA_NUM_THREADS"))
    if threads is not None and threads.strip():
        try:
            ok = parse_int(threads) >= 1
        except ValueError:
            ok = False
        if not ok:
            raise InvalidOption(
                f"NUMBA_NUM_THREADS={threads!r} must be a whole number of threads >= 1; "
                "set it so, or unset it"
            )


# -- the parser -----------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors in two lines instead of the whole usage text, and
    output options whose PATH comes only after '=' (see :func:`_add_output_flag`)."""

    _argv: ClassVar[list[str]] = []  # the arguments parsed last (for the '=' hint)

    def error(self, message: str) -> NoReturn:
        if message.startswith("unrecognized arguments") and _bare_output_given:
            stray = message.partition(": ")[2].split()
            message += f" ({_equals_hint(stray[0] if stray else 'PATH')})"
        expected = re.fullmatch(r"argument (--[\w-]+)(?:/-\w)?: expected one argument", message)
        if expected:
            flag = expected.group(1)
            after = self._argv[self._argv.index(flag) + 1 :] if flag in self._argv else []
            if after and after[0].startswith("-"):
                message += f" (a value that starts with '-' goes after '=': {flag}={after[0]})"
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\nsee '{self.prog} -h'\n")

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        argv = list(sys.argv[1:] if args is None else args)
        _Parser._argv = argv
        return super().parse_known_args(self._bind_output_flags(argv), namespace)

    def _bind_output_flags(self, argv: list[str]) -> list[str]:
        """A bare output flag (or an abbreviation of one) becomes ``FLAG=``: it then
        takes no following argument, and its value "" means "the default file"."""
        flags = {s: a for a in self._actions if getattr(a, "equals_only", False)
                 for s in a.option_strings}  # fmt: skip
        if not flags:
            return argv
        every = [s for a in self._actions for s in a.option_strings]
        out: list[str] = []
        for i, tok in enumerate(argv):
            if tok == "--":
                return out + argv[i:]
            if tok.startswith("--") and "=" not in tok:
                full = tok if tok in every else None
                if full is None and self.allow_abbrev:
                    matches = {s for s in every if s.startswith(tok)}
                    full = matches.pop() if len(matches) == 1 else None
                if full in flags:
                    tok = f"{full}="
                    global _bare_output_given
                    _bare_output_given = True
                    _bare_outputs.append(full)
            out.append(tok)
        return out


def _equals_hint(path: str) -> str:
    """ "output options take their file after '=': --video=out/x.mp4", naming the bare
    output option the path is for (by its suffix), else the last one given."""
    from hdplan.render.outputs import OUTPUT_SUFFIXES

    suffix = Path(path).suffix.lower()
    fits = [f for f in _bare_outputs if suffix in OUTPUT_SUFFIXES.get(f.removeprefix("--"), ())]
    flag = (fits or _bare_outputs or ["--json"])[-1]
    return f"output options take their file after '=': {flag}={path}"


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="hdplan",
        description="Sensor-based path planning (HD-I, Class1, BF, A*) for robot arms in "
        "MuJoCo scenes and on 2-D/3-D maps (Noborio, Maeda, Urakawa, IROS 1999).",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    plan = sub.add_parser("plan", help="plan with one planner and write its outputs")
    _target_args(plan)
    plan.add_argument("--planner", default="hdi", help=f"{', '.join(PLANNERS)} (default hdi)")
    _planner_args(plan)
    _output_args(plan)
    _add_output_flag(plan, "--json", "result JSON")
    plan.add_argument(
        "--view", action="store_true", help="then replay it in MuJoCo Studio's web viewer"
    )
    _view_args(plan)
    _refine_arg(plan)
    _sim_args(plan)
    plan.set_defaults(run=_cmd_plan)

    cmp_ = sub.add_parser("compare", help="run every applicable planner and print the table")
    _target_args(cmp_)
    cmp_.add_argument(
        "--planners", help="comma-separated subset, e.g. bf,astar,hdi (default: all that apply)"
    )
    _planner_args(cmp_, compare=True)
    cmp_.add_argument("--markdown", metavar="PATH", help="also write the table as Markdown")
    cmp_.add_argument("--json", metavar="PATH", help="also write the table as JSON")
    cmp_.add_argument("--csv", metavar="PATH", help="also write the table as CSV")
    _peer_args(cmp_)
    _refine_arg(cmp_)
    _sim_args(cmp_, what="add the simulated execution times T_motion_s and T_path_s")
    cmp_.set_defaults(run=_cmd_compare)

    sample = sub.add_parser("sample", help="classify a scene's whole grid into the cache")
    sample.add_argument("scene", nargs="?", help="MJCF scene or shipped scene name")
    sample.add_argument("--resolution", "-l", type=_int, default=DEFAULT_RESOLUTION)
    sample.add_argument("--joints", type=_names, help="planning joints, comma-separated, or 'all'")
    sample.add_argument("--hold", help="keyframe holding the other joints (default start)")
    sample.add_argument("--margin", type=_float, default=0.0, help="clearance margin [m]")
    sample.add_argument(
        "--cells", choices=("centre", "certified"), default="centre",
        help="centre: classify cell centres; certified: also whole cells, both counts shown",
    )  # fmt: skip
    _certify_depth_arg(sample)
    sample.add_argument("--cache-dir", help="cache folder (default $HDPLAN_CACHE or ~/.cache)")
    _cluster_args(sample, default="classify here with mujoco.batch on all cores")
    sample.set_defaults(run=_cmd_sample)

    sweep = _sweep_parser(sub)

    render = sub.add_parser("render", help="re-render a saved result without planning again")
    render.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    _output_args(render)
    render.set_defaults(run=_cmd_render)

    view = sub.add_parser(
        "view", help="replay a saved result in MuJoCo Studio's web viewer (a browser)"
    )
    view.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    view.add_argument("--show", choices=("path", "motion", "refined", "simulation"),
                      default="path", help="what to replay in a loop (default path; "
                      "simulation: the rollout 'hdplan simulate' recorded)")  # fmt: skip
    view.add_argument("--joint-speed", type=_float, default=90.0, help="replay speed [deg/s]")
    _view_args(view)
    view.set_defaults(run=_cmd_view)

    simulate = sub.add_parser(
        "simulate", help="execute a saved result with MuJoCo's physics (docs/simulation.md)"
    )
    simulate.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    simulate.add_argument("--show", choices=("path", "motion"), default="path",
                          help="the shortcut path (default) or the sensing motion")  # fmt: skip
    _sim_args(simulate, flag=False)
    _add_output_flag(simulate, "--video", "MP4 or GIF of the physics rollout, in real time")
    _add_output_flag(simulate, "--plot", "joint angles, velocities, tracking error against time")
    for flag, kind, what in (("--width", int, "video width [px] (default 640)"),
                             ("--height", int, "video height [px] (default 480)"),
                             ("--fps", float, "video frame rate [1/s] (default 30)")):  # fmt: skip
        simulate.add_argument(flag, type=kind, help=what)
    simulate.add_argument("--camera", help="a camera of the scene (default: free camera)")
    simulate.add_argument("--quality", action="store_true", help="shadows, multisampling")
    simulate.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end")
    simulate.set_defaults(run=_cmd_simulate)

    scenes = sub.add_parser(
        "scenes",
        help="list the shipped scenes, or a scene file's hinges, ranges and keyframes",
    )
    scenes.add_argument(
        "file", nargs="?", metavar="FILE",
        help="an MJCF scene (or shipped scene name): list its hinges, ranges [deg], "
        "keyframes and which joints would be planned or held",
    )  # fmt: skip
    scenes.add_argument("--joints", type=_names, help="planning joints, comma-separated, or 'all'")
    scenes.add_argument("--hold", help="keyframe holding the other joints (default start)")
    scenes.add_argument("--wrap", type=_names, help="joints of range 360 deg: continuous")
    scenes.set_defaults(run=_cmd_scenes)

    for sp in (plan, cmp_, sample, sweep, render, view, simulate, scenes):
        sp.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
        )
    return p


def _int(text: str) -> int:
    return parse_int(text)


def _float(text: str) -> float:
    return parse_float(text)


# argparse names the type in its message: "invalid int value: '٣'".
_int.__name__, _float.__name__ = "int", "float"


def _point(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (parse_float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'x,y,z' in metres, got {text!r}") from None
    return (x, y, z)


def _camera(args: argparse.Namespace) -> Any:
    """The camera option: a scene camera's name, a free camera, or None (default framing)."""
    free = {k: getattr(args, k) for k in ("azimuth", "elevation", "distance", "lookat")}
    if all(v is None for v in free.values()):
        return args.camera
    if args.camera is not None:
        raise InvalidOption("give either --camera or free-camera options, not both")
    try:
        return FreeCamera(**free)
    except RenderError as e:  # the message starts with the field's name
        raise InvalidOption(f"--{e}") from None


# Rendering options, their defaults, and the outputs they shape.
_RENDER_DEFAULTS: dict[str, Any] = {
    "show": "path", "width": 640, "height": 480, "fps": 30.0, "joint_speed": 90.0,
}  # fmt: skip
_RENDER_USERS = {
    "show": ("video", "strip", "view", "simulate"), "width": ("video",), "height": ("video",),
    "fps": ("video",), "joint_speed": ("video", "strip", "view"), "camera": ("video", "strip"),
    "duration": ("video",),
    "azimuth": ("video", "strip"), "elevation": ("video", "strip"),
    "distance": ("video", "strip"), "lookat": ("video", "strip"), "quality": ("video",),
    "gl": ("video", "strip"),
}  # fmt: skip


def _render_option(args: argparse.Namespace, name: str) -> Any:
    v = getattr(args, name, None)
    return _RENDER_DEFAULTS[name] if v is None else v


def _names(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _target_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "target",
        nargs="?",
        metavar="SCENE_OR_MAP",
        help="MJCF scene, map file (.map, .3dmap, image), or shipped scene name "
        "(default: the shipped default scene)",
    )
    p.add_argument(
        "--resolution", "-l", type=_int,
        help=f"scenes: 2^l cells per joint (default {DEFAULT_RESOLUTION})",
    )  # fmt: skip
    p.add_argument(
        "--joints", type=_names,
        help="scenes: planning joints, comma-separated, or 'all' for every hinge "
        "(default: the first three hinges)",
    )  # fmt: skip
    p.add_argument("--hold", help="scenes: keyframe that holds the other joints (default start)")
    p.add_argument(
        "--wrap", type=_names, metavar="JOINTS",
        help="scenes: planning joints whose range is exactly 360 deg to treat as continuous "
        "(circular; unlimited hinges are continuous anyway)",
    )  # fmt: skip
    p.add_argument(
        "--start",
        help="scenes: keyframe or joint values in degrees 'a,b,c' (default keyframe start); "
        "maps: cell indices in array order (2-D: row,col)",
    )
    p.add_argument("--goal", help="as --start (default keyframe goal)")
    p.add_argument("--scenario", type=_int, help="maps: problem N of the .scen/.3dscen beside it")
    p.add_argument("--margin", type=_float, help="scenes: clearance margin [m] (default 0)")
    p.add_argument(
        "--cells", choices=("centre", "certified"),
        help="scenes: a cell is Free when its centre is (centre, default) or when the "
        "whole cell is (certified: motions between Free cells are collision free)",
    )  # fmt: skip
    _certify_depth_arg(p)
    p.add_argument("--cache-dir", help="scenes: cache of eager grids")


def _certify_depth_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--certify-depth", type=int, metavar="K",
        help="certified cells: split a cell that fails the certificate into its 2^m "
        f"children, K levels down (default: the deepest with at most 2^{DEFAULT_LEAF_BITS} "
        "pieces a cell, at least 1; 0: never)",
    )  # fmt: skip


def _planner_args(p: argparse.ArgumentParser, *, compare: bool = False) -> None:
    _option_args(p, compare=compare)
    p.add_argument(
        "--corner-cutting",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="allow diagonal moves past Obs corners (the paper's map; default on). "
        "--no-corner-cutting is Moving AI's rule",
    )
    p.add_argument(
        "--eager", action="store_true", help=f"{'/'.join(_model_based())}: classify the grid first"
    )
    p.add_argument("--max-expansions", type=_int, help="stop after this many expansions")
    p.add_argument("--time-limit", type=_float, help="stop after this many seconds")


def _option_flags(*, compare: bool = False) -> dict[str, list[tuple[PlannerSpec, Any]]]:
    """Every planner option that is a flag, with the planners that take it and their
    fields, in registry order (:attr:`hdplan.PlannerSpec.options`). ``compare``: the
    flags of ``hdplan compare``, which runs every value of an option with ``compare``
    values (Class1's directions) instead."""
    out: dict[str, list[tuple[PlannerSpec, Any]]] = {}
    for spec in PLANNERS.values():
        for f in option_fields(spec.options):
            if not (compare and f.metadata["compare"]):
                out.setdefault(f.name, []).append((spec, f))
    return out


def _option_args(p: argparse.ArgumentParser, *, compare: bool = False, lists: bool = False) -> None:
    """The planner options' flags, from the planners' options classes; ``lists``: a
    comma-separated list of values each (sweeps)."""
    for name, takers in _option_flags(compare=compare).items():
        helps: dict[str, list[str]] = {}
        for spec, f in takers:
            helps.setdefault(f.metadata["help"], []).append(spec.name)
        text = "; ".join(f"{'/'.join(names)}: {h}" for h, names in helps.items())
        first = takers[0][1]
        defaults = {repr(f.default) for _, f in takers}
        if lists:
            kind = {int: _ints, float: _floats}.get(first.metadata["type"], _names)
            runs = first.metadata["compare"]
            text += f", comma-separated (default {','.join(runs)})" if runs else ", comma-separated"
            p.add_argument(_flag(name), dest=name, type=kind, metavar="LIST", help=text)
            continue
        if first.default is not None and len(defaults) == 1:
            text += f" (default {first.default})"
        choices = first.metadata["choices"] or None
        kind1 = {int: _int, float: _float}.get(first.metadata["type"], first.metadata["type"])
        p.add_argument(_flag(name), dest=name, type=kind1, choices=choices, help=text)


def _flag(option: str) -> str:
    return "--" + option.replace("_", "-")


def _model_based() -> list[str]:
    return [n for n, spec in PLANNERS.items() if not spec.sensor_based]


def _and(names: Sequence[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    return " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)


def _peer_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--peers", action="store_true",
        help="scenes: add OMPL's planners (the extra hdplan[peers]) with the same collision "
        "check, joint ranges, start and goal",
    )  # fmt: skip
    p.add_argument(
        "--peer-planners", type=_names,
        help=f"OMPL planners for --peers, comma-separated (default all: {','.join(PEER_NAMES)})",
    )  # fmt: skip
    p.add_argument("--peer-time", type=_float,
                   help=f"OMPL planning budget [s] (default {DEFAULT_TIME_LIMIT:g})")  # fmt: skip
    p.add_argument("--peer-seed", type=_int,
                   help=f"OMPL random seed >= 1 (default {DEFAULT_SEED})")  # fmt: skip
    p.add_argument(
        "--peer-simplify", action=argparse.BooleanOptionalAction,
        help="simplify OMPL's paths (default on)",
    )  # fmt: skip


def _add_output_flag(p: argparse.ArgumentParser, flag: str, what: str) -> None:
    """An output option: bare for its default file, ``FLAG=PATH`` for another one.

    The PATH is taken only after '=' so that the option never swallows the
    positional input after it (``plan --json mine.xml`` plans mine.xml).
    """
    action = p.add_argument(
        flag, nargs="?", const=_DEFAULT, metavar="=PATH",
        help=f"{what}; bare: the default file, {flag}=PATH: another one",
    )  # fmt: skip
    action.equals_only = True  # type: ignore[attr-defined]


def _view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--host",
        help="viewer: IP address to listen on (default 127.0.0.1, this machine only; "
        "0.0.0.0: every interface, and anyone who can reach the port controls the viewer)",
    )
    p.add_argument(
        "--port", type=_port_arg, help="viewer: TCP port (default: a free one from 8080)"
    )


def _port_arg(text: str) -> int:
    try:
        return view.parse_port(text)
    except InvalidOption as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _refine_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--refine", action="store_true",
        help="after a sensor-based planner reaches the goal, also report P_refined: the "
        "shortest path through the cells the robot sensed as Free (no new checks; "
        "within --time-limit, if given)",
    )  # fmt: skip


def _output_args(p: argparse.ArgumentParser) -> None:
    for flag, what in (
        ("--video", "MP4 or GIF of the arm's motion"),
        ("--strip", "Fig. 11 strip of ghosted poses (PNG, JPEG, SVG or PDF)"),
        ("--cspace", "Fig. 10 C-space view (PNG, JPEG, SVG or PDF)"),
        ("--picture", "2-D maps: Fig. 2-6 picture (PNG, JPEG, SVG or PDF)"),
    ):
        _add_output_flag(p, flag, what)
    p.add_argument("--show", choices=("path", "motion", "refined"),
                   help="what the video and strip replay: the selected path (default), the "
                   "whole motion, or the learned path (plan: needs --refine)")  # fmt: skip
    p.add_argument(
        "--width", type=_int, help=f"video width [px] (default {_RENDER_DEFAULTS['width']})"
    )
    p.add_argument("--height", type=_int,
                   help=f"video height [px] (default {_RENDER_DEFAULTS['height']})")  # fmt: skip
    p.add_argument("--fps", type=_float, help="video frame rate [1/s] (default 30)")
    p.add_argument("--joint-speed", type=_float,
                   help="replay speed [deg/s] (default 90; a video's motion then lasts "
                   "4 to 20 s, sped up or slowed down)")  # fmt: skip
    p.add_argument("--duration", type=_float, metavar="S",
                   help="video: the motion lasts S seconds (between a still first and "
                   "last pose)")  # fmt: skip
    p.add_argument("--camera", help="a camera of the scene (default: free camera on the arm)")
    p.add_argument("--azimuth", type=_float, help="free camera: azimuth [deg]")
    p.add_argument("--elevation", type=_float, help="free camera: elevation [deg], < 0 looks down")
    p.add_argument("--distance", type=_float, help="free camera: distance to the look-at point [m]")
    p.add_argument("--lookat", type=_point, help="free camera: look-at point 'x,y,z' [m]")
    p.add_argument("--quality", action="store_true", help="shadows, reflections, multisampling")
    p.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end (default auto)")


# -- commands --------------------------------------------------------------------------


def _load(args: argparse.Namespace, *, lazy: bool = True) -> Target:
    _check_positive(args)
    _check_certify_depth(args)
    try:
        source = resolve(args.target)
    except HdplanError:
        if args.target is not None and _bare_outputs:  # `plan --json out.json`
            raise InvalidOption(
                f"{args.target!r} is neither a file nor a shipped scene: "
                f"{_equals_hint(args.target)}"
            ) from None
        raise
    if maps.is_map_file(source):
        given = [f"--{k.replace('_', '-')}"
                 for k in ("resolution", "margin", "cache_dir", "cells", "wrap", "certify_depth")
                 if getattr(args, k) is not None]  # fmt: skip
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise InvalidOption(f"{', '.join(given)} {verb} to MJCF scenes, not to map files")
    if _renders_arm(args):
        hr.select_backend(args.gl)  # before anything imports mujoco
    return load_target(
        args.target,
        resolution=DEFAULT_RESOLUTION if args.resolution is None else args.resolution,
        joints=args.joints,
        hold=args.hold,
        start=args.start,
        goal=args.goal,
        scenario=args.scenario,
        lazy=lazy,
        margin=0.0 if args.margin is None else args.margin,
        cache_dir=args.cache_dir,
        cells=args.cells or "centre",
        wrap=args.wrap or (),
        certify_depth=args.certify_depth,
    )


def _check_certify_depth(args: argparse.Namespace) -> None:
    depth = getattr(args, "certify_depth", None)
    if depth is None:
        return
    if getattr(args, "cells", None) != "certified":
        raise InvalidOption("--certify-depth refines certified cells: add --cells certified")
    try:
        check_certify_depth(depth)
    except InvalidOption as e:
        raise InvalidOption(f"--certify-depth: {e}") from None


def _warn(args: argparse.Namespace, target: Target) -> None:
    for w in target.warnings:
        print(f"hdplan {args.command}: warning: {w}", file=sys.stderr)
    shape = tuple(target.world.shape)
    periods = make_periods(shape, getattr(target.world, "periodic", ()) or ())
    walk = max(abs(x) for x in difference(target.start, target.goal, periods))
    if walk > LONG_WALK_CELLS and getattr(args, "time_limit", None) is None:
        print(
            f"hdplan {args.command}: note: start and goal are {walk:,} cells apart on one "
            f"axis of the {'x'.join(map(str, shape))} grid; every planner senses or expands "
            "at least that many cells, so this runs for a long time. A lower --resolution, "
            "or --time-limit S (it stops with a status), keeps it short",
            file=sys.stderr,
        )


def _renders_arm(args: argparse.Namespace) -> bool:
    return getattr(args, "video", None) is not None or getattr(args, "strip", None) is not None


def _check_render_options(args: argparse.Namespace) -> None:
    """Refuse rendering options that no requested output uses (they would be ignored)."""
    for name, users in _RENDER_USERS.items():
        v = getattr(args, name, None)
        if v is None or v is False:
            continue
        if not any(getattr(args, u, None) not in (None, False) for u in users):
            flag = f"--{name.replace('_', '-')}"
            need = " or ".join(f"--{u}" for u in users)
            raise InvalidOption(f"{flag} shapes {need}, which this command does not write")


def _check_positive(args: argparse.Namespace) -> None:
    for name in ("width", "height", "fps", "joint_speed", "duration"):
        v = getattr(args, name, None)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InvalidOption(f"--{name.replace('_', '-')} must be a number > 0, got {v}")
    for name in ("width", "height"):
        v = getattr(args, name, None)
        if v is not None and v > _MAX_SIDE:
            raise InvalidOption(f"--{name} must be at most {_MAX_SIDE} pixels, got {v}")
    margin = getattr(args, "margin", None)
    if margin is not None and not (math.isfinite(margin) and margin >= 0):
        raise InvalidOption(f"--margin must be a number >= 0 [m], got {margin}")
    _check_limits(args)


def _check_limits(args: argparse.Namespace) -> None:
    t = getattr(args, "time_limit", None)
    if t is not None and not (math.isfinite(t) and t > 0):
        raise InvalidOption(f"--time-limit must be a number of seconds > 0, got {t}")
    n = getattr(args, "max_expansions", None)
    if n is not None and not 1 <= n <= 1 << 62:
        raise InvalidOption(f"--max-expansions must be an integer >= 1 (at most 2^62), got {n}")
    # A planner option's value, checked before the work by the options class of
    # every planner that takes it (the message starts with the option's name).
    for name, takers in _option_flags().items():
        value = getattr(args, name, None)
        if value is None:
            continue
        for spec, _ in takers:
            try:
                spec.options(**{name: value})
            except InvalidOption as exc:
                message = str(exc).removeprefix(name)
                raise InvalidOption(f"{_flag(name)}{message}") from None


_MAX_SIDE = 8192  # the largest video side [px] (MuJoCo's off-screen buffer grows with it)


def _planner_options(args: argparse.Namespace) -> dict[str, Any]:
    spec = PLANNERS[args.planner]
    opts = {n: getattr(args, n) for n in spec.option_names if getattr(args, n, None) is not None}
    _check_applies(args, [args.planner])
    if args.eager and spec.sensor_based:
        raise InvalidOption(
            f"--eager applies to the model-based planners {_and(_model_based())}; "
            f"{args.planner} senses the map as it moves"
        )
    if args.refine and not spec.sensor_based:
        sensor = [n for n, sp in PLANNERS.items() if sp.sensor_based]
        raise InvalidOption(
            f"--refine applies to the sensor-based planners {_and(sensor)}; {args.planner} "
            "already returns the shortest path through what it knows"
        )
    return opts


def _check_applies(args: argparse.Namespace, planners: Sequence[str]) -> None:
    """Raise for an option that none of the planners takes."""
    for name, takers in _option_flags().items():
        users = [spec.name for spec, _ in takers]
        if getattr(args, name, None) is not None and not any(p in users for p in planners):
            raise InvalidOption(
                f"{_flag(name)} is an option of {_and(users)}, not of {', '.join(planners)}"
            )


def _cmd_plan(args: argparse.Namespace) -> int:
    if args.planner not in PLANNERS:
        raise UnknownName("planner", args.planner, PLANNERS)
    opts = _planner_options(args)
    _check_render_options(args)
    camera = _camera(args)
    _check_view_args(args)
    if args.show == "refined" and not args.refine:
        raise InvalidOption("--show refined replays the learned path: add --refine")
    _check_sim_args(args)
    target = _load(args)
    _warn(args, target)
    stem = default_output_dir(target.source, RENDERS) / output_stem(
        args.planner, target.settings.get("cells", "centre")
    )
    if args.simulate and args.json is None:
        args.json = _DEFAULT  # the simulation is recorded in the result JSON
    outs = _chosen_outputs(args, stem, ("json", "video", "strip", "cspace", "picture"))
    _check_outputs(args, target, outs, target.inputs)
    sim_video = outs.pop("video", None) if args.simulate else None
    if args.simulate:
        _check_sim_outputs(outs["json"], sim_video, target.inputs)
    if args.view and isinstance(target, MapTarget):
        raise InvalidOption("--view replays an arm: it needs an MJCF scene, not a map")
    result = plan(
        target.world,
        target.start,
        target.goal,
        planner=args.planner,
        corner_cutting=args.corner_cutting,
        eager=args.eager,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
        refine=args.refine,
        refine_progress=_progress(args),
        **opts,
    )
    print(target.describe())
    print(result.summary())
    if not result.success:
        print(f"  {result.message}")
    elif args.refine and result.P_refined is None:
        print("  no learned path: --time-limit ran out before it was found")
    if args.refine and result.refine_time is not None:
        found = "" if result.P_refined is None else f"P_refined={result.P_refined:.1f} "
        print(f"  refine: {found}time={result.refine_time:.3f}s (apart from planning)")
    between = None
    if isinstance(target, SceneTarget):
        from hdplan.mujoco.between import between_warning, check_between  # imports mujoco

        between = check_between(target, result)
        if between.colliding:
            print(f"hdplan plan: warning: {between_warning(target, between)}", file=sys.stderr)
    if "json" in outs:
        path = outs.pop("json")
        doc = result_document(target, result, relative_to=path.parent, between=between)
        write_json(path, doc)
        print(f"wrote {path}")
        if args.simulate and (result.success or args.show == "motion") and result.motion:
            _simulate(args, target, result, path, doc, sim_video, camera)
        elif args.simulate:
            print("  not simulated: the result has no path (--show motion simulates the motion)")
    for p in _render(args, target, result, outs, camera):
        print(f"wrote {p}")
    if args.view:
        _view(args, target, result)
    return 0 if result.success else EXIT_NO_PATH


def _progress(args: argparse.Namespace) -> Any:
    """Progress lines of a long step, on stderr."""

    def say(line: str) -> None:
        print(f"hdplan {args.command}: {line}", file=sys.stderr, flush=True)

    return say


def _chosen_outputs(args: argparse.Namespace, stem: Path, kinds: Sequence[str]) -> dict[str, Path]:
    """The file of each output option given: its own PATH, or its default from stem."""
    defaults = default_output_names(stem, show=_render_option(args, "show"))
    chosen = {}
    for kind in kinds:
        value = getattr(args, kind, None)
        if value is not None:
            chosen[kind] = defaults[kind] if value == _DEFAULT else Path(value)
    return chosen


def _check_outputs(
    args: argparse.Namespace, target: Target, outs: dict[str, Path], inputs: Sequence[Path]
) -> None:
    """Everything about the outputs that can be checked before planning."""
    check_outputs(
        target, video=outs.get("video"), strip=outs.get("strip"), cspace=outs.get("cspace"),
        picture=outs.get("picture"), show=_render_option(args, "show"),
        fps=_render_option(args, "fps"), joint_speed_deg=_render_option(args, "joint_speed"),
        width=_render_option(args, "width"), height=_render_option(args, "height"),
    )  # fmt: skip
    check_output_paths(outs, inputs)
    camera = _camera(args)
    if isinstance(target, SceneTarget) and ("video" in outs or "strip" in outs):
        try:
            hr.check_camera_reach(target.scene.model, camera)
        except RenderError as e:
            raise InvalidOption(f"--{e}") from None


def _render(
    args: argparse.Namespace, target: Target, result: Any, outs: dict[str, Path], camera: Any
) -> list[Path]:
    if not outs:
        return []
    return render_outputs(
        target,
        result,
        show=_render_option(args, "show"),
        width=_render_option(args, "width"),
        height=_render_option(args, "height"),
        fps=_render_option(args, "fps"),
        joint_speed_deg=_render_option(args, "joint_speed"),
        camera=camera,
        quality=True if args.quality else None,
        gl=args.gl,
        video_duration=getattr(args, "duration", None),
        video_bounds=getattr(args, "joint_speed", None) is None,
        video=outs.get("video"),
        strip=outs.get("strip"),
        cspace=outs.get("cspace"),
        picture=outs.get("picture"),
    )


def _cmd_compare(args: argparse.Namespace) -> int:
    from hdplan.sweeps import compare as tables  # here: the sweeps load only when used

    if args.planners is not None and not _names(args.planners):
        raise InvalidOption(
            f"--planners {args.planners!r} names no planner; give some, e.g. "
            f"--planners {','.join(list(PLANNERS)[:3])}, or leave it out for all that apply"
        )
    peer_names = _peer_names(args)
    target = _load(args)
    _warn(args, target)
    if peer_names and isinstance(target, MapTarget):
        raise InvalidOption(
            "--peers plans with OMPL in an MJCF scene's joint space; "
            f"{target.source.name} is a map file"
        )
    _check_sim_args(args)
    outs = {k: Path(getattr(args, k)) for k in ("markdown", "json", "csv") if getattr(args, k)}
    check_output_paths(outs, target.inputs)
    entries = (
        tables.entries_from_names(_names(args.planners), target.ndim)
        if args.planners is not None
        else tables.default_entries(target.ndim)
    )
    _check_applies(args, [e.planner for e in entries])
    results: list[tuple[tables.Entry, tables.Result]] = []
    results += tables.compare(
        target.world,
        target.start,
        target.goal,
        entries,
        corner_cutting=args.corner_cutting,
        eager=args.eager,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
        refine=args.refine,
        options={n: getattr(args, n) for n in _option_flags(compare=True)},
    )
    extra = None
    if peer_names:
        results += _run_peers(args, target, peer_names)
        assert isinstance(target, SceneTarget)
        extra = peers.grid_columns(
            target.scene, target.resolution, start_rad=target.q_start_rad,
            goal_rad=target.q_goal_rad,
        )  # fmt: skip
    if args.simulate:
        extra = _with_sim_columns(args, target, extra)
    print(target.describe())
    print(tables.format_text(results, extra=extra))
    for line in tables.legend(results, extra=extra):
        print(line)
    for flag, fmt in (("markdown", tables.format_markdown), ("json", tables.format_json),
                      ("csv", tables.format_csv)):  # fmt: skip
        if flag in outs:
            print(f"wrote {write_text(outs[flag], fmt(results, extra=extra))}")
    return 0 if all(r.success for _, r in results) else EXIT_NO_PATH


def _peer_names(args: argparse.Namespace) -> list[str]:
    """The OMPL planners asked for (none without --peers), checked before planning."""
    if not args.peers:
        given = [f for f, v in (("--peer-planners", args.peer_planners),
                                ("--peer-time", args.peer_time), ("--peer-seed", args.peer_seed),
                                ("--" + "no-" * (args.peer_simplify is False) + "peer-simplify",
                                 args.peer_simplify))
                 if v is not None]  # fmt: skip
        if given:
            raise InvalidOption(f"{given[0]} applies with --peers: add --peers or leave it out")
        return []
    if args.peer_time is None:
        args.peer_time = DEFAULT_TIME_LIMIT
    if args.peer_seed is None:
        args.peer_seed = DEFAULT_SEED
    if args.peer_simplify is None:
        args.peer_simplify = True
    names = list(peers.PEER_NAMES) if args.peer_planners is None else args.peer_planners
    if not names:
        raise InvalidOption(f"no OMPL planner named; choose from {', '.join(peers.PEER_NAMES)}")
    for n in names:
        peers.peer(n)
    peers.check_options(args.peer_time, args.peer_seed, peers.MOTION_RESOLUTION)
    peers.require_ompl()
    return names


def _run_peers(args: argparse.Namespace, target: Target, names: Sequence[str]) -> list[Any]:
    from hdplan.sweeps import compare as tables

    assert isinstance(target, SceneTarget)
    out = []
    for n in names:
        r = peers.plan_peer(
            target.scene, target.q_start_rad, target.q_goal_rad, planner=n,
            time_limit=args.peer_time, simplify=args.peer_simplify, seed=args.peer_seed,
            resolution=target.resolution,
        )  # fmt: skip
        out.append((tables.Entry(r.label, f"ompl:{n}"), r))
    return out


def _cmd_sample(args: argparse.Namespace) -> int:
    # Local: hdplan.mujoco.scene imports mujoco, which reads MUJOCO_GL once.
    from hdplan.mujoco.scene import Scene
    from hdplan.sweeps.cluster import classify_on_cluster, dask_client

    path = resolve(args.scene)
    if maps.is_map_file(path):
        raise InvalidOption(
            f"sample classifies the C-space of an MJCF scene; {path.name} is a map file, "
            "whose cells are already known"
        )
    _check_positive(args)
    _check_certify_depth(args)
    on_cluster = args.workers is not None or args.scheduler is not None
    if on_cluster:
        _check_cluster_args(args)
    scene = Scene.from_file(path, joints=args.joints, hold=args.hold, margin=args.margin)
    modes = ("centre",) if args.cells == "centre" else ("centre", "certified")
    grids = {}
    for mode in modes:
        world = scene.world(args.resolution, lazy=True, cache_dir=args.cache_dir, cells=mode,
                            certify_depth=args.certify_depth)  # fmt: skip
        world.progress_lines = True  # progress on stderr when it is not a terminal, too
        t0 = time.perf_counter()
        if not on_cluster:
            occ = world.occupancy()
        else:
            with dask_client(scheduler=args.scheduler, workers=args.workers) as client:
                occ = world.occupancy(classify=lambda w: classify_on_cluster(w, client))
        dt = time.perf_counter() - t0
        grids[mode] = occ
        obs = int(occ.sum())
        how = (
            "from the cache" if world.cache_hit else f"{world.classified} configurations classified"
        )
        label = "" if len(modes) == 1 else f" {mode + ' cells:':<16}"
        print(f"{path.name}:{label} {occ.shape} cells, {occ.size - obs} Free, {obs} Obs "
              f"({100 * obs / occ.size:.1f}% Obs); {how} in {dt:.2f} s")  # fmt: skip
        if world.cache_saved or world.cache_hit:
            print(f"cache: {world.cache_path}")
        else:
            print(f"cache: not written ({world.cache_error})", file=sys.stderr)
    if len(modes) == 2:
        centre_free = int((~grids["centre"]).sum())
        lost = int((grids["certified"] & ~grids["centre"]).sum())
        share = 100 * lost / centre_free if centre_free else 0.0
        print(f"certified calls {lost} of the {centre_free} centre-Free cells Obs ({share:.1f}%)")
    return 0


# -- sweep ------------------------------------------------------------------------------


def _cluster_args(p: argparse.ArgumentParser, *, default: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786"
    )
    g.add_argument(
        "--workers",
        type=_int,
        metavar="N",
        help=f"a local Dask cluster of N worker processes (default: {default})",
    )


def _check_cluster_args(args: argparse.Namespace) -> None:
    from hdplan.sweeps import check_workers
    from hdplan.sweeps.cluster import check_scheduler

    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    if args.workers is not None and args.workers < 0:
        raise InvalidOption(f"--workers must be >= 0, got {args.workers}")
    if getattr(args, "batch", None) is not None and args.batch < 1:
        raise InvalidOption(f"--batch must be >= 1, got {args.batch}")
    if args.workers == 0 and args.command == "sample":
        raise InvalidOption("--workers must be >= 1 (leave it out to classify here)")
    check_workers(args.workers)


def _floats(text: str) -> list[float]:
    try:
        return [parse_float(v) for v in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def _ints(text: str) -> list[int]:
    try:
        return [parse_int(v) for v in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def _sweep_parser(sub: Any) -> argparse.ArgumentParser:
    sw = sub.add_parser(
        "sweep",
        help="every combination of targets, problems, planners and options, on Dask",
        description="Run every combination of targets, problems, planners and options on a "
        "Dask cluster; one JSON line per run in --out, appended as results arrive. A rerun "
        "runs only what is missing. '--summary RESULTS.jsonl' summarises a results file.",
    )
    sw.add_argument(
        "targets",
        nargs="*",
        metavar="TARGET",
        help="map files, MJCF scenes, shipped scene names, globs ('maps/*.png')",
    )
    sw.add_argument("--summary", metavar="RESULTS", help="only summarise this results file")
    sw.add_argument("--out", "-o", metavar="RESULTS.jsonl", help="results file (JSON Lines)")
    sw.add_argument(
        "--planners",
        type=_names,
        default=["bf", "astar", "hdi"],
        help="comma-separated registry names (default bf,astar,hdi)",
    )
    sw.add_argument(
        "--scenarios",
        metavar="all|A:B|N",
        help="maps: the .scen beside each map: all, buckets A to B, or a seeded sample of N",
    )
    sw.add_argument(
        "--pairs",
        type=_int,
        default=0,
        metavar="N",
        help="N seeded random collision-free start/goal pairs per target",
    )
    sw.add_argument("--seed", type=_int, default=0, help="seed of --pairs and of a sample")
    sw.add_argument(
        "--min-distance",
        type=_float,
        default=0.0,
        metavar="D",
        help="pairs: least start-goal distance [cells]",
    )
    sw.add_argument(
        "--min-hits",
        type=_int,
        default=0,
        metavar="K",
        help="pairs: the straight start-goal segment enters Obs at least K times",
    )
    sw.add_argument(
        "--keyframes",
        type=_names,
        default=[],
        metavar="START:GOAL,...",
        help="scenes: keyframe pairs (default start:goal without other problems)",
    )
    _option_args(sw, lists=True)  # e.g. --alpha 0.03,0.1; Class1 runs both directions
    sw.add_argument(
        "--peer-seeds", dest="seed_grid", type=_ints, metavar="LIST",
        help="OMPL planners (rrtconnect, bitstar, aorrtc, prmstar; scenes): their random "
        "seeds, e.g. 1,2,3 (default 1); their budget is --time-limit (default 1 s)",
    )  # fmt: skip
    sw.add_argument(
        "--corner-cutting",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="diagonal moves past Obs corners (default on)",
    )
    sw.add_argument(
        "--resolution",
        "-l",
        type=_int,
        default=DEFAULT_RESOLUTION,
        help=f"scenes: 2^l cells per joint (default {DEFAULT_RESOLUTION})",
    )
    sw.add_argument("--joints", type=_names, help="scenes: planning joints, comma-separated")
    sw.add_argument("--hold", help="scenes: keyframe that holds the other joints")
    sw.add_argument("--margin", type=_float, default=0.0, help="scenes: clearance margin [m]")
    sw.add_argument(
        "--eager", action="store_true", help=f"{'/'.join(_model_based())}: classify the grid first"
    )
    sw.add_argument("--max-expansions", type=_int, help="stop a run after this many expansions")
    sw.add_argument("--time-limit", type=_float, help="stop a run after this many seconds")
    sw.add_argument("--cache-dir", help="scenes: cache of classified grids")
    sw.add_argument(
        "--batch", type=_int, metavar="K", help="runs per Dask task (default: sized to ~0.5 s)"
    )
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _cluster_args(sw, default="one per usable core; 0: in this process, without Dask")
    sw.set_defaults(run=_cmd_sweep)
    return sw


def _cmd_sweep(args: argparse.Namespace) -> int:
    from hdplan.sweeps import read_rows, sweep
    from hdplan.sweeps.summary import summarize, summary_paths, write_summary

    if args.summary is not None:
        if args.targets or args.out:
            raise InvalidOption("--summary RESULTS only summarises; give no targets or --out")
        kind = regular_file_or_none(args.summary)
        if kind is not None:
            raise InvalidOption(f"--summary {args.summary} is {kind}, not a results file")
        if not Path(args.summary).is_file():
            raise InvalidOption(f"--summary {args.summary}: no such results file")
        for p in summary_paths(Path(args.summary)).values():
            check_output_file(p, "--summary's output")
        read = read_rows(args.summary)
        if read.dropped:
            print(f"{args.summary}: {read.dropped} left out (damaged last line)")
        summary = summarize(read.rows)
        print(summary.markdown())
        for p in write_summary(args.summary, summary):
            print(f"wrote {p}")
        return 0
    if not args.targets:
        raise InvalidOption("name at least one target (map, scene, glob), or give --summary")
    if not args.out:
        raise InvalidOption("give --out RESULTS.jsonl: the sweep's results file")
    _check_cluster_args(args)
    grid = {k: getattr(args, k) for k in _option_flags() if getattr(args, k) is not None}
    if args.seed_grid is not None:
        grid["seed"] = args.seed_grid
    report = sweep(
        args.targets,
        out=args.out,
        planners=args.planners,
        options=grid,
        scenarios=args.scenarios,
        pairs=args.pairs,
        seed=args.seed,
        min_distance=args.min_distance,
        min_hits=args.min_hits,
        keyframes=args.keyframes,
        corner_cutting=args.corner_cutting,
        resolution=args.resolution,
        joints=args.joints,
        hold=args.hold,
        margin=args.margin,
        eager=args.eager,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
        cache_dir=args.cache_dir,
        scheduler=args.scheduler,
        workers=args.workers,
        batch=args.batch,
        progress=False if args.no_progress else None,
        log=print,
    )
    where = f"{report.workers} Dask workers" if report.workers else "this process"
    redo = f"; redid {report.redone}" if report.redone else ""
    print(
        f"{report.out}: {report.total} runs, {report.skipped} already there, "
        f"{report.ran} run now on {where} in {report.wall_time:.1f} s{redo}"
    )
    rows = read_rows(report.out).rows
    summary = summarize(rows)
    print(summary.markdown())

    print("wrote " + ", ".join(str(p) for p in summary_paths(Path(report.out)).values()))
    bad = sum(1 for r in rows if r.get("status") == "error")
    return EXIT_NO_PATH if bad else 0


def _cmd_render(args: argparse.Namespace) -> int:
    _check_positive(args)
    _check_render_options(args)
    camera = _camera(args)
    outs = _chosen_outputs(
        args, Path(args.result).with_suffix(""), ("video", "strip", "cspace", "picture")
    )
    if not outs:
        raise InvalidOption("nothing to render: give --video, --strip, --cspace or --picture")
    if _renders_arm(args):
        hr.select_backend(args.gl)  # before loading the scene imports mujoco
    saved = load_result(args.result)
    target = saved.target
    _check_outputs(args, target, outs, (Path(args.result), *target.inputs))
    for warning in saved.warnings:
        print(f"hdplan render: warning: {warning}", file=sys.stderr)
    for note in saved.notes:
        print(f"hdplan render: note: {note}", file=sys.stderr)
    for p in _render(args, target, saved.result, outs, camera):
        print(f"wrote {p}")
    return 0


def _check_view_args(args: argparse.Namespace) -> None:
    given = [f"--{k}" for k in ("host", "port") if getattr(args, k) is not None]
    if given and not getattr(args, "view", True):
        raise InvalidOption(f"{' and '.join(given)} apply to the viewer: add --view")

    check_address(args.host or LOOPBACK, args.port or 0)


def _cmd_view(args: argparse.Namespace) -> int:
    _check_positive(args)
    _check_view_args(args)
    saved = load_result(args.result, scene_only="view replays an arm in a scene")
    for warning in saved.warnings:
        print(f"hdplan view: warning: {warning}", file=sys.stderr)
    for note in saved.notes:
        print(f"hdplan view: note: {note}", file=sys.stderr)
    playback = None
    if args.show == "simulation":
        from hdplan.motion import simulate as sim

        data = sim.load_simulation_npz(sim.npz_path_for(args.result))
        playback = sim.playback_from_npz(data)
    _view(args, saved.target, saved.result, playback)
    return 0


def _view(args: argparse.Namespace, target: Target, result: Any, playback: Any = None) -> None:
    """Replay in the web viewer until Ctrl-C (``playback``: a simulated rollout's)."""
    show, joint_speed = _render_option(args, "show"), _render_option(args, "joint_speed")
    if playback is None:
        playback = view.playback_from_result(target, result, show=show, joint_speed_deg=joint_speed)
    marks = view.colliding_marks(target, playback)
    model = view.viewer_model(target, playback, reached_goal=result.success)
    host = view.check_address(args.host or view.LOOPBACK, args.port or 0)
    token = view.new_token()  # every request must carry it: the printed URL does

    def ready(address: str, port: int) -> None:
        if not view.is_loopback(address):
            print(
                f"hdplan view: warning: listening on {address}: anyone who can reach port "
                f"{port} controls the viewer (no authentication, no encryption)",
                file=sys.stderr,
            )
        if marks:  # once it serves: a viewer that fails to start says only why
            when = ", ".join(f"{t:.1f} s" for t, _ in marks[: view.MAX_MARKS])
            print(
                f"hdplan view: warning: {len(marks)} segment(s) of this {show} collide "
                f"between cells, from {when} (keyframes collides_1...; plan with --cells "
                "certified)",
                file=sys.stderr,
            )
        where = "this machine only" if view.is_loopback(address) else f"all of {address}"
        pace = "in real time" if show == "simulation" else f"at {joint_speed:g} deg/s"
        print(
            f"hdplan view: {target.source.name}, {result.planner} {show} "
            f"({playback.duration:.1f} s {pace}) at "
            f"{view.url_for(address, port, token)} ({where}; Ctrl-C stops)",
            flush=True,
        )

    view.serve(
        model,
        playback,
        host=host,
        port=args.port or 0,
        title=f"hdplan: {target.name} {result.planner}",
        token=token,
        on_ready=ready,
    )
    print("hdplan view: stopped", flush=True)


# -- simulation (hdplan.motion.simulate, docs/simulation.md) ---------------------------------------


def _sim_args(p: argparse.ArgumentParser, *, flag: bool = True, what: str = "") -> None:
    if flag:
        p.add_argument(
            "--simulate", action="store_true",
            help=what or "scenes: then execute the path with MuJoCo's physics (the arm's "
            "actuators, gravity on): writes 'simulation' into the result JSON and "
            "<stem>.sim.npz beside it; with --video, the video and a time plot show the rollout",
        )  # fmt: skip
    p.add_argument("--vmax", type=_float, help="simulation: joint speed limit [deg/s] (default 90)")
    p.add_argument(
        "--amax", type=_float, help="simulation: joint acceleration limit [deg/s^2] (default 180)"
    )
    p.add_argument("--tracking-tol", type=_float,
                   help="simulation: stop when a joint is this far from its reference [deg] "
                   "(default 5)")  # fmt: skip


def _sim_values(args: argparse.Namespace) -> tuple[float, float, float]:
    from hdplan.motion.trajectory import DEFAULT_AMAX_DEG_S2, DEFAULT_VMAX_DEG_S

    vmax = DEFAULT_VMAX_DEG_S if args.vmax is None else args.vmax
    amax = DEFAULT_AMAX_DEG_S2 if args.amax is None else args.amax
    tol = 5.0 if args.tracking_tol is None else args.tracking_tol
    return vmax, amax, tol


def _check_sim_args(args: argparse.Namespace) -> None:
    """The simulation's options, before any work."""
    simulating = getattr(args, "simulate", True)
    given = [f"--{k.replace('_', '-')}" for k in ("vmax", "amax", "tracking_tol")
             if getattr(args, k, None) is not None]  # fmt: skip
    if given and not simulating:
        raise InvalidOption(f"{', '.join(given)} shape the simulation: add --simulate")
    if not simulating:
        return
    from hdplan.motion.trajectory import check_limit_options  # only when simulating

    vmax, amax, tol = _sim_values(args)
    check_limit_options(vmax, amax)
    if not (math.isfinite(tol) and tol > 0):
        raise InvalidOption(f"--tracking-tol must be a number > 0 [deg], got {tol}")
    target = getattr(args, "target", None)
    if maps.is_map_file(resolve(target)) if hasattr(args, "target") else False:
        raise InvalidOption(
            f"--simulate executes an arm with MuJoCo's physics: it needs an MJCF scene, "
            f"not the map {resolve(target).name}"
        )
    if getattr(args, "show", None) == "refined":
        raise InvalidOption("--simulate follows the path or the motion, not --show refined")


def _check_sim_outputs(json_path: Path, video: Path | None, inputs: Sequence[Path]) -> None:
    from hdplan.motion.simulate import check_simulation_output, npz_path_for, plot_path_for

    npz = npz_path_for(json_path)
    check_simulation_output(npz)
    outs: dict[str, Path] = {"json": json_path}
    if video is not None:
        outs["video"] = video
        outs["strip"] = plot_path_for(video)  # the time plot (a picture), beside the video
    _check_plot_paths(outs, [*inputs, npz])


def _check_plot_paths(outs: dict[str, Path], inputs: Sequence[Path]) -> None:
    """check_output_paths, the time plot (checked as a picture, kind "strip") named so."""
    try:
        check_output_paths(outs, inputs)
    except InvalidOption as e:
        raise InvalidOption(str(e).replace("--strip", "--plot")) from None


def _simulate(
    args: argparse.Namespace, target: Target, result: Any, json_path: Path,
    doc: dict[str, Any], video: Path | None, camera: Any,
) -> Any:  # fmt: skip
    """Simulate, record (npz, JSON), render the rollout; print what was written."""
    from hdplan.motion import simulate as sim

    assert isinstance(target, SceneTarget)  # _check_sim_args refused maps
    vmax, amax, tol = _sim_values(args)
    show = "motion" if getattr(args, "show", None) == "motion" else "path"
    run = sim.simulate(target, result, show=show, vmax_deg_s=vmax, amax_deg_s2=amax,
                       tracking_tol_deg=tol)  # fmt: skip
    print(run.summary())
    if not run.success:
        print(f"  {run.info['message']}")
    for p in sim.record_simulation(target, run, json_path=json_path, doc=doc):
        print(f"wrote {p}")
    plot = getattr(args, "plot", None)
    plot_path = (
        Path(plot) if plot else (json_path.with_name(json_path.stem + "_sim.png")
                                 if plot is not None else None)
    )  # fmt: skip
    if video is not None and plot_path is None:
        plot_path = sim.plot_path_for(video)
    written = sim.render_simulation(
        target, run, video=video, plot=plot_path, fps=_render_option(args, "fps"),
        width=_render_option(args, "width"), height=_render_option(args, "height"),
        camera=camera, quality=True if getattr(args, "quality", False) else None,
        gl=getattr(args, "gl", None),
    )  # fmt: skip
    for p in written:
        print(f"wrote {p}")
    return run


def _cmd_simulate(args: argparse.Namespace) -> int:
    _check_positive(args)
    _check_sim_args(args)
    result_path = Path(args.result)
    video = None
    if args.video is not None:
        video = (
            result_path.with_name(result_path.stem + "_sim.mp4")
            if args.video == _DEFAULT else Path(args.video)
        )  # fmt: skip
        hr.select_backend(args.gl)  # before loading the scene imports mujoco
    elif any(getattr(args, k) is not None for k in ("width", "height", "fps", "camera", "gl")) \
            or args.quality:  # fmt: skip
        raise InvalidOption("--width, --height, --fps, --camera, --quality and --gl shape "
                            "--video, which this command was not asked to write")  # fmt: skip
    saved = load_result(args.result, scene_only="simulate runs an arm in a scene")
    for warning in saved.warnings:
        print(f"hdplan simulate: warning: {warning}", file=sys.stderr)
    plot = None if args.plot is None else (
        result_path.with_name(result_path.stem + "_sim.png") if args.plot == _DEFAULT
        else Path(args.plot)
    )  # fmt: skip
    _check_sim_outputs(result_path, video, saved.target.inputs)
    if plot is not None:
        _check_plot_paths({"strip": plot}, [*saved.target.inputs, result_path])
    doc = json.loads(result_path.read_text())
    args.plot = None if plot is None else str(plot)
    run = _simulate(args, saved.target, saved.result, result_path, doc, video, args.camera)
    return 0 if run.success else EXIT_NO_PATH


def _with_sim_columns(args: argparse.Namespace, target: Target, extra: Any) -> Any:
    from hdplan.motion.simulate import simulation_columns

    assert isinstance(target, SceneTarget)  # _check_sim_args refused maps
    vmax, amax, _ = _sim_values(args)
    sim_cols = simulation_columns(target, vmax_deg_s=vmax, amax_deg_s2=amax)

    def columns(result: Any) -> dict[str, Any]:
        return {**(extra(result) if extra is not None else {}), **sim_cols(result)}

    return columns


def _cmd_scenes(args: argparse.Namespace) -> int:
    import mujoco

    from hdplan.mujoco.mjcf import route_mujoco_log

    route_mujoco_log()  # MuJoCo's warnings into the cache folder, not this one

    if args.file is not None:
        # Local: hdplan.mujoco.info imports mujoco, which reads MUJOCO_GL once.
        from hdplan.mujoco.info import describe_scene

        print(describe_scene(resolve(args.file), joints=args.joints, hold=args.hold,
                             wrap=args.wrap or ()))  # fmt: skip
        return 0
    if args.joints or args.hold or args.wrap:
        raise InvalidOption("--joints, --hold and --wrap need a scene FILE to describe")
    scenes = shipped_scenes()
    if not scenes:
        print(f"no scenes under {models_dir()}")
        return EXIT_ERROR
    width = max(len(scene_name(p)) for p in scenes)  # one column for any name length
    for i, path in enumerate(scenes):
        model = mujoco.MjModel.from_xml_path(str(path))
        keys = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(model.nkey)]
        default = "  (default)" if i == 0 else ""
        rel = (
            path.relative_to(models_dir().parent)
            if path.is_relative_to(models_dir().parent)
            else path
        )
        print(f"{scene_name(path):<{width}}  {rel}{default}")
        print(f"{'':<{width}}  keyframes: {', '.join(k for k in keys if k) or '(none)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
