"""The argument groups the ``hdplan`` commands share: the target, the planners and
their options, the outputs and how they look, the viewer, OMPL, the simulation, Dask.

:mod:`hdplan.cli.parser` assembles them into the commands (docs/cli.md is generated
from the result).
"""

from __future__ import annotations

import argparse

from hdplan.cli.common import (
    DEFAULT,
    flag_of,
    float_arg,
    float_list,
    int_arg,
    int_list,
    model_based,
    name_list,
    option_flags,
    point_arg,
)
from hdplan.errors import InvalidOption
from hdplan.mujoco.cellmode import DEFAULT_LEAF_BITS
from hdplan.planners.peers import DEFAULT_SEED, DEFAULT_TIME_LIMIT, PEER_NAMES
from hdplan.render.options import RenderOptions
from hdplan.targets import DEFAULT_RESOLUTION


def target_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "target",
        nargs="?",
        metavar="SCENE_OR_MAP",
        help="MJCF scene, map file (.map, .3dmap, image), or shipped scene name "
        "(default: the shipped default scene)",
    )
    p.add_argument(
        "--resolution", "-l", type=int_arg,
        help=f"scenes: 2^l cells per joint (default {DEFAULT_RESOLUTION})",
    )  # fmt: skip
    p.add_argument(
        "--joints", type=name_list,
        help="scenes: planning joints, comma-separated, or 'all' for every hinge "
        "(default: the first three hinges)",
    )  # fmt: skip
    p.add_argument("--hold", help="scenes: keyframe that holds the other joints (default start)")
    p.add_argument(
        "--wrap", type=name_list, metavar="JOINTS",
        help="scenes: planning joints whose range is exactly 360 deg to treat as continuous "
        "(circular; unlimited hinges are continuous anyway)",
    )  # fmt: skip
    p.add_argument(
        "--start",
        help="scenes: keyframe or joint values in degrees 'a,b,c' (default keyframe start); "
        "maps: cell indices in array order (2-D: row,col)",
    )
    p.add_argument("--goal", help="as --start (default keyframe goal)")
    p.add_argument(
        "--scenario", type=int_arg, help="maps: problem N of the .scen/.3dscen beside it"
    )
    p.add_argument("--margin", type=float_arg, help="scenes: clearance margin [m] (default 0)")
    p.add_argument(
        "--cells", choices=("centre", "certified"),
        help="scenes: a cell is Free when its centre is (centre, default) or when the "
        "whole cell is (certified: motions between Free cells are collision free)",
    )  # fmt: skip
    certify_depth_arg(p)
    p.add_argument("--cache-dir", help="scenes: cache of eager grids")


def certify_depth_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--certify-depth", type=int, metavar="K",
        help="certified cells: split a cell that fails the certificate into its 2^m "
        f"children, K levels down (default: the deepest with at most 2^{DEFAULT_LEAF_BITS} "
        "pieces a cell, at least 1; 0: never)",
    )  # fmt: skip


def planner_args(p: argparse.ArgumentParser, *, compare: bool = False) -> None:
    option_args(p, compare=compare)
    p.add_argument(
        "--corner-cutting",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="allow diagonal moves past Obs corners (the paper's map; default on). "
        "--no-corner-cutting is Moving AI's rule",
    )
    p.add_argument(
        "--eager", action="store_true", help=f"{'/'.join(model_based())}: classify the grid first"
    )
    p.add_argument("--max-expansions", type=int_arg, help="stop after this many expansions")
    p.add_argument("--time-limit", type=float_arg, help="stop after this many seconds")


def option_args(p: argparse.ArgumentParser, *, compare: bool = False, lists: bool = False) -> None:
    """The planner options' flags, from the planners' options classes; ``lists``: a
    comma-separated list of values each (sweeps)."""
    for name, takers in option_flags(compare=compare).items():
        helps: dict[str, list[str]] = {}
        for spec, f in takers:
            helps.setdefault(f.metadata["help"], []).append(spec.name)
        text = "; ".join(f"{'/'.join(names)}: {h}" for h, names in helps.items())
        first = takers[0][1]
        defaults = {repr(f.default) for _, f in takers}
        if lists:
            kind = {int: int_list, float: float_list}.get(first.metadata["type"], name_list)
            runs = first.metadata["compare"]
            text += f", comma-separated (default {','.join(runs)})" if runs else ", comma-separated"
            p.add_argument(flag_of(name), dest=name, type=kind, metavar="LIST", help=text)
            continue
        if first.default is not None and len(defaults) == 1:
            text += f" (default {first.default})"
        choices = first.metadata["choices"] or None
        kind1 = {int: int_arg, float: float_arg}.get(first.metadata["type"], first.metadata["type"])
        p.add_argument(flag_of(name), dest=name, type=kind1, choices=choices, help=text)


def peer_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--peers", action="store_true",
        help="scenes: add OMPL's planners (the extra hdplan[peers]) with the same collision "
        "check, joint ranges, start and goal",
    )  # fmt: skip
    p.add_argument(
        "--peer-planners", type=name_list,
        help=f"OMPL planners for --peers, comma-separated (default all: {','.join(PEER_NAMES)})",
    )  # fmt: skip
    p.add_argument("--peer-time", type=float_arg,
                   help=f"OMPL planning budget [s] (default {DEFAULT_TIME_LIMIT:g})")  # fmt: skip
    p.add_argument("--peer-seed", type=int_arg,
                   help=f"OMPL random seed >= 1 (default {DEFAULT_SEED})")  # fmt: skip
    p.add_argument(
        "--peer-simplify", action=argparse.BooleanOptionalAction,
        help="simplify OMPL's paths (default on)",
    )  # fmt: skip


def add_output_flag(p: argparse.ArgumentParser, flag: str, what: str) -> None:
    """An output option: bare for its default file, ``FLAG=PATH`` for another one.

    The PATH is taken only after '=' so that the option never swallows the
    positional input after it (``plan --json mine.xml`` plans mine.xml).
    """
    action = p.add_argument(
        flag, nargs="?", const=DEFAULT, metavar="=PATH",
        help=f"{what}; bare: the default file, {flag}=PATH: another one",
    )  # fmt: skip
    action.equals_only = True  # type: ignore[attr-defined]


def view_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--host",
        help="viewer: IP address to listen on (default 127.0.0.1, this machine only; "
        "0.0.0.0: every interface, and anyone who can reach the port controls the viewer)",
    )
    p.add_argument("--port", type=port_arg, help="viewer: TCP port (default: a free one from 8080)")


def port_arg(text: str) -> int:
    from hdplan.view.server import parse_port

    try:
        return parse_port(text)
    except InvalidOption as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def refine_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--refine", action="store_true",
        help="after a sensor-based planner reaches the goal, also report P_refined: the "
        "shortest path through the cells the robot sensed as Free (no new checks; "
        "within --time-limit, if given)",
    )  # fmt: skip


def output_args(p: argparse.ArgumentParser) -> None:
    for flag, what in (
        ("--video", "MP4 or GIF of the arm's motion"),
        ("--strip", "Fig. 11 strip of ghosted poses (PNG, JPEG, SVG or PDF)"),
        ("--cspace", "Fig. 10 C-space view (PNG, JPEG, SVG or PDF)"),
        ("--picture", "2-D maps: Fig. 2-6 picture (PNG, JPEG, SVG or PDF)"),
    ):
        add_output_flag(p, flag, what)
    p.add_argument("--show", choices=("path", "motion", "refined"),
                   help="what the video and strip replay: the selected path (default), the "
                   "whole motion, or the learned path (plan: needs --refine)")  # fmt: skip
    p.add_argument(
        "--width", type=int_arg, help=f"video width [px] (default {RenderOptions.width})"
    )
    p.add_argument("--height", type=int_arg,
                   help=f"video height [px] (default {RenderOptions.height})")  # fmt: skip
    p.add_argument("--fps", type=float_arg, help="video frame rate [1/s] (default 30)")
    p.add_argument("--joint-speed", type=float_arg,
                   help="replay speed [deg/s] (default 90; a video's motion then lasts "
                   "4 to 20 s, sped up or slowed down)")  # fmt: skip
    p.add_argument("--duration", type=float_arg, metavar="S",
                   help="video: the motion lasts S seconds (between a still first and "
                   "last pose)")  # fmt: skip
    p.add_argument("--camera", help="a camera of the scene (default: free camera on the arm)")
    p.add_argument("--azimuth", type=float_arg, help="free camera: azimuth [deg]")
    p.add_argument(
        "--elevation", type=float_arg, help="free camera: elevation [deg], < 0 looks down"
    )
    p.add_argument(
        "--distance", type=float_arg, help="free camera: distance to the look-at point [m]"
    )
    p.add_argument("--lookat", type=point_arg, help="free camera: look-at point 'x,y,z' [m]")
    p.add_argument("--quality", action="store_true", help="shadows, reflections, multisampling")
    p.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end (default auto)")


def sim_args(p: argparse.ArgumentParser, *, flag: bool = True, what: str = "") -> None:
    if flag:
        p.add_argument(
            "--simulate", action="store_true",
            help=what or "scenes: then execute the path with MuJoCo's physics (the arm's "
            "actuators, gravity on): writes 'simulation' into the result JSON and "
            "<stem>.sim.npz beside it; with --video, the video and a time plot show the rollout",
        )  # fmt: skip
    p.add_argument(
        "--vmax", type=float_arg, help="simulation: joint speed limit [deg/s] (default 90)"
    )
    p.add_argument(
        "--amax",
        type=float_arg,
        help="simulation: joint acceleration limit [deg/s^2] (default 180)",
    )
    p.add_argument("--tracking-tol", type=float_arg,
                   help="simulation: stop when a joint is this far from its reference [deg] "
                   "(default 5)")  # fmt: skip


def cluster_args(p: argparse.ArgumentParser, *, default: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--scheduler", metavar="ADDRESS", help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786"
    )
    g.add_argument(
        "--workers",
        type=int_arg,
        metavar="N",
        help=f"a local Dask cluster of N worker processes (default: {default})",
    )
