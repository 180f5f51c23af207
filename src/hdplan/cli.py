"""The ``hdplan`` command: plan, compare, sample, render, view, scenes.

Every bad input ends with a one- or two-line message on stderr and exit status 2,
without a traceback (``--debug`` shows one).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import hdplan.render as hr
from hdplan import maps, peers, tables, view
from hdplan.api import plan
from hdplan.between import between_warning, check_between
from hdplan.certify import DEFAULT_LEAF_BITS, check_certify_depth
from hdplan.cluster import classify_on_cluster, dask_client
from hdplan.errors import HdplanError, InvalidOption, UnknownName
from hdplan.files import write_text
from hdplan.grid import difference, make_periods
from hdplan.outputs import (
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
from hdplan.peers import DEFAULT_SEED, DEFAULT_TIME_LIMIT, PEER_NAMES
from hdplan.planners import PLANNERS, PlannerSpec
from hdplan.planners.base import option_fields
from hdplan.render import FreeCamera
from hdplan.sweep_summary import summarize, summary_paths, write_summary
from hdplan.sweeps import read_rows, sweep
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
from hdplan.view import LOOPBACK, check_address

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


def main(argv: Sequence[str] | None = None) -> int:
    global _bare_output_given
    _bare_output_given = False
    parser = _parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_ERROR
    try:
        return int(args.run(args))
    except KeyboardInterrupt:
        print("hdplan: interrupted", file=sys.stderr)
        return 130
    except (HdplanError, OSError) as e:
        if args.debug:
            raise
        print(f"hdplan {args.command}: error: {e}", file=sys.stderr)
        return EXIT_ERROR


# -- the parser -----------------------------------------------------------------------


class _Parser(argparse.ArgumentParser):
    """argparse, with usage errors in two lines instead of the whole usage text, and
    output options whose PATH comes only after '=' (see :func:`_add_output_flag`)."""

    def error(self, message: str) -> NoReturn:
        if message.startswith("unrecognized arguments") and _bare_output_given:
            message += " (output options take their file after '=': --json=PATH)"
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\nsee '{self.prog} -h'\n")

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        argv = list(sys.argv[1:] if args is None else args)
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
            out.append(tok)
        return out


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
    cmp_.set_defaults(run=_cmd_compare)

    sample = sub.add_parser("sample", help="classify a scene's whole grid into the cache")
    sample.add_argument("scene", nargs="?", help="MJCF scene or shipped scene name")
    sample.add_argument("--resolution", "-l", type=int, default=DEFAULT_RESOLUTION)
    sample.add_argument("--joints", type=_names, help="planning joints, comma-separated, or 'all'")
    sample.add_argument("--hold", help="keyframe holding the other joints (default start)")
    sample.add_argument("--margin", type=float, default=0.0, help="clearance margin [m]")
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
    view.add_argument("--show", choices=("path", "motion", "refined"), default="path",
                      help="what to replay in a loop (default path)")  # fmt: skip
    view.add_argument("--joint-speed", type=float, default=90.0, help="replay speed [deg/s]")
    _view_args(view)
    view.set_defaults(run=_cmd_view)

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

    for sp in (plan, cmp_, sample, sweep, render, view, scenes):
        sp.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
        )
    return p


def _point(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(","))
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

    return FreeCamera(**free)


# Rendering options, their defaults, and the outputs they shape.
_RENDER_DEFAULTS: dict[str, Any] = {
    "show": "path", "width": 640, "height": 480, "fps": 30.0, "joint_speed": 90.0,
}  # fmt: skip
_RENDER_USERS = {
    "show": ("video", "strip", "view"), "width": ("video",), "height": ("video",),
    "fps": ("video",), "joint_speed": ("video", "strip", "view"), "camera": ("video", "strip"),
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
        "--resolution", "-l", type=int,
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
    p.add_argument("--scenario", type=int, help="maps: problem N of the .scen/.3dscen beside it")
    p.add_argument("--margin", type=float, help="scenes: clearance margin [m] (default 0)")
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
    p.add_argument("--max-expansions", type=int, help="stop after this many expansions")
    p.add_argument("--time-limit", type=float, help="stop after this many seconds")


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
        p.add_argument(
            _flag(name), dest=name, type=first.metadata["type"], choices=choices, help=text
        )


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
    p.add_argument("--peer-time", type=float, default=DEFAULT_TIME_LIMIT,
                   help=f"OMPL planning budget [s] (default {DEFAULT_TIME_LIMIT:g})")  # fmt: skip
    p.add_argument("--peer-seed", type=int, default=DEFAULT_SEED,
                   help=f"OMPL random seed >= 1 (default {DEFAULT_SEED})")  # fmt: skip
    p.add_argument(
        "--peer-simplify", action=argparse.BooleanOptionalAction, default=True,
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
    p.add_argument("--port", type=int, help="viewer: TCP port (default: a free one from 8080)")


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
        "--width", type=int, help=f"video width [px] (default {_RENDER_DEFAULTS['width']})"
    )
    p.add_argument("--height", type=int,
                   help=f"video height [px] (default {_RENDER_DEFAULTS['height']})")  # fmt: skip
    p.add_argument("--fps", type=float, help="video frame rate [1/s] (default 30)")
    p.add_argument("--joint-speed", type=float, help="replay speed [deg/s] (default 90)")
    p.add_argument("--camera", help="a camera of the scene (default: free camera on the arm)")
    p.add_argument("--azimuth", type=float, help="free camera: azimuth [deg]")
    p.add_argument("--elevation", type=float, help="free camera: elevation [deg], < 0 looks down")
    p.add_argument("--distance", type=float, help="free camera: distance to the look-at point [m]")
    p.add_argument("--lookat", type=_point, help="free camera: look-at point 'x,y,z' [m]")
    p.add_argument("--quality", action="store_true", help="shadows, reflections, multisampling")
    p.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end (default auto)")


# -- commands --------------------------------------------------------------------------


def _load(args: argparse.Namespace, *, lazy: bool = True) -> Target:
    _check_positive(args)
    _check_certify_depth(args)
    if maps.is_map_file(resolve(args.target)):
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
    for name in ("width", "height", "fps", "joint_speed"):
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
    if n is not None and n < 1:
        raise InvalidOption(f"--max-expansions must be an integer >= 1, got {n}")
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
    target = _load(args)
    _warn(args, target)
    stem = default_output_dir(target.source, RENDERS) / output_stem(
        args.planner, target.settings.get("cells", "centre")
    )
    outs = _chosen_outputs(args, stem, ("json", "video", "strip", "cspace", "picture"))
    _check_outputs(args, target, outs, target.inputs)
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
        **opts,
    )
    print(target.describe())
    print(result.summary())
    if not result.success:
        print(f"  {result.message}")
    elif args.refine and result.P_refined is None:
        print("  no learned path: --time-limit ran out before it was found")
    between = None
    if isinstance(target, SceneTarget):
        between = check_between(target, result)
        if between.colliding:
            print(f"hdplan plan: warning: {between_warning(target, between)}", file=sys.stderr)
    if "json" in outs:
        path = outs.pop("json")
        doc = result_document(target, result, relative_to=path.parent, between=between)
        write_json(path, doc)
        print(f"wrote {path}")
    for p in _render(args, target, result, outs, camera):
        print(f"wrote {p}")
    if args.view:
        _view(args, target, result)
    return 0 if result.success else EXIT_NO_PATH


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
        video=outs.get("video"),
        strip=outs.get("strip"),
        cspace=outs.get("cspace"),
        picture=outs.get("picture"),
    )


def _cmd_compare(args: argparse.Namespace) -> int:
    peer_names = _peer_names(args)
    target = _load(args)
    _warn(args, target)
    if peer_names and isinstance(target, MapTarget):
        raise InvalidOption(
            "--peers plans with OMPL in an MJCF scene's joint space; "
            f"{target.source.name} is a map file"
        )
    outs = {k: Path(getattr(args, k)) for k in ("markdown", "json", "csv") if getattr(args, k)}
    check_output_paths(outs, target.inputs)
    entries = (
        tables.entries_from_names(_names(args.planners), target.ndim)
        if args.planners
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
    print(target.describe())
    print(tables.format_text(results, extra=extra))
    for flag, fmt in (("markdown", tables.format_markdown), ("json", tables.format_json),
                      ("csv", tables.format_csv)):  # fmt: skip
        if flag in outs:
            print(f"wrote {write_text(outs[flag], fmt(results, extra=extra))}")
    return 0 if all(r.success for _, r in results) else EXIT_NO_PATH


def _peer_names(args: argparse.Namespace) -> list[str]:
    """The OMPL planners asked for (none without --peers), checked before planning."""
    if not args.peers:
        given = [f for f, v in (("--peer-planners", args.peer_planners),) if v is not None]
        if given:
            raise InvalidOption(f"{given[0]} applies with --peers")
        return []
    names = list(peers.PEER_NAMES) if args.peer_planners is None else args.peer_planners
    if not names:
        raise InvalidOption(f"no OMPL planner named; choose from {', '.join(peers.PEER_NAMES)}")
    for n in names:
        peers.peer(n)
    peers.check_options(args.peer_time, args.peer_seed, peers.MOTION_RESOLUTION)
    peers.require_ompl()
    return names


def _run_peers(args: argparse.Namespace, target: Target, names: Sequence[str]) -> list[Any]:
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
    # Local: hdplan.scene imports mujoco, which reads MUJOCO_GL once.
    from hdplan.scene import Scene

    path = resolve(args.scene)
    if maps.is_map_file(path):
        raise InvalidOption(
            f"sample classifies the C-space of an MJCF scene; {path.name} is a map file, "
            "whose cells are already known"
        )
    _check_positive(args)
    _check_certify_depth(args)
    scene = Scene.from_file(path, joints=args.joints, hold=args.hold, margin=args.margin)
    modes = ("centre",) if args.cells == "centre" else ("centre", "certified")
    on_cluster = args.workers is not None or args.scheduler is not None
    if on_cluster:
        _check_cluster_args(args)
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
        type=int,
        metavar="N",
        help=f"a local Dask cluster of N worker processes (default: {default})",
    )


def _check_cluster_args(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 0:
        raise InvalidOption(f"--workers must be >= 0, got {args.workers}")
    if getattr(args, "batch", None) is not None and args.batch < 1:
        raise InvalidOption(f"--batch must be >= 1, got {args.batch}")
    if args.workers == 0 and args.command == "sample":
        raise InvalidOption("--workers must be >= 1 (leave it out to classify here)")


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in _names(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def _ints(text: str) -> list[int]:
    try:
        return [int(v) for v in _names(text)]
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
        type=int,
        default=0,
        metavar="N",
        help="N seeded random collision-free start/goal pairs per target",
    )
    sw.add_argument("--seed", type=int, default=0, help="seed of --pairs and of a sample")
    sw.add_argument(
        "--min-distance",
        type=float,
        default=0.0,
        metavar="D",
        help="pairs: least start-goal distance [cells]",
    )
    sw.add_argument(
        "--min-hits",
        type=int,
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
        type=int,
        default=DEFAULT_RESOLUTION,
        help=f"scenes: 2^l cells per joint (default {DEFAULT_RESOLUTION})",
    )
    sw.add_argument("--joints", type=_names, help="scenes: planning joints, comma-separated")
    sw.add_argument("--hold", help="scenes: keyframe that holds the other joints")
    sw.add_argument("--margin", type=float, default=0.0, help="scenes: clearance margin [m]")
    sw.add_argument(
        "--eager", action="store_true", help=f"{'/'.join(_model_based())}: classify the grid first"
    )
    sw.add_argument("--max-expansions", type=int, help="stop a run after this many expansions")
    sw.add_argument("--time-limit", type=float, help="stop a run after this many seconds")
    sw.add_argument("--cache-dir", help="scenes: cache of classified grids")
    sw.add_argument(
        "--batch", type=int, metavar="K", help="runs per Dask task (default: sized to ~0.5 s)"
    )
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    _cluster_args(sw, default="one per usable core; 0: in this process, without Dask")
    sw.set_defaults(run=_cmd_sweep)
    return sw


def _cmd_sweep(args: argparse.Namespace) -> int:
    if args.summary is not None:
        if args.targets or args.out:
            raise InvalidOption("--summary RESULTS only summarises; give no targets or --out")
        if not Path(args.summary).is_file():
            raise InvalidOption(f"--summary {args.summary}: no such results file")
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
    _view(args, saved.target, saved.result)
    return 0


def _view(args: argparse.Namespace, target: Target, result: Any) -> None:
    """Replay in the web viewer until Ctrl-C."""
    show, joint_speed = _render_option(args, "show"), _render_option(args, "joint_speed")
    playback = view.playback_from_result(target, result, show=show, joint_speed_deg=joint_speed)
    marks = view.colliding_marks(target, playback)
    model = view.viewer_model(target, playback, reached_goal=result.success)
    host = view.check_address(args.host or view.LOOPBACK, args.port or 0)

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
        print(
            f"hdplan view: {target.source.name}, {result.planner} {show} "
            f"({playback.duration:.1f} s at {joint_speed:g} deg/s) at "
            f"{view.url_for(address, port)} ({where}; Ctrl-C stops)",
            flush=True,
        )

    view.serve(
        model,
        playback,
        host=host,
        port=args.port or 0,
        title=f"hdplan: {target.name} {result.planner}",
        on_ready=ready,
    )
    print("hdplan view: stopped", flush=True)


def _cmd_scenes(args: argparse.Namespace) -> int:
    import mujoco

    if args.file is not None:
        # Local: hdplan.scene_info imports mujoco, which reads MUJOCO_GL once.
        from hdplan.scene_info import describe_scene

        print(describe_scene(resolve(args.file), joints=args.joints, hold=args.hold,
                             wrap=args.wrap or ()))  # fmt: skip
        return 0
    if args.joints or args.hold or args.wrap:
        raise InvalidOption("--joints, --hold and --wrap need a scene FILE to describe")
    scenes = shipped_scenes()
    if not scenes:
        print(f"no scenes under {models_dir()}")
        return EXIT_ERROR
    for i, path in enumerate(scenes):
        model = mujoco.MjModel.from_xml_path(str(path))
        keys = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, k) for k in range(model.nkey)]
        default = "  (default)" if i == 0 else ""
        rel = (
            path.relative_to(models_dir().parent)
            if path.is_relative_to(models_dir().parent)
            else path
        )
        print(f"{scene_name(path):<14} {rel}{default}")
        print(f"{'':<14} keyframes: {', '.join(k for k in keys if k) or '(none)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
