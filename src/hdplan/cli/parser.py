"""The ``hdplan`` parser: argparse with two-line usage errors and output options whose
PATH comes only after '=' (:func:`hdplan.cli.args.add_output_flag`), and its commands.

``scripts/gen_cli_reference.py`` writes docs/cli.md from :func:`build_parser`.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from typing import ClassVar, NoReturn

from hdplan.cli.args import (
    add_output_flag,
    certify_depth_arg,
    cluster_args,
    output_args,
    peer_args,
    planner_args,
    refine_arg,
    sim_args,
    target_args,
    view_args,
)
from hdplan.cli.common import EXIT_ERROR, bare_outputs, equals_hint, float_arg, int_arg, name_list
from hdplan.cli.plan import cmd_compare, cmd_plan, cmd_render
from hdplan.cli.scenes import cmd_sample, cmd_scenes
from hdplan.cli.simulate import cmd_simulate
from hdplan.cli.sweep import add_sweep_parser
from hdplan.cli.view import cmd_view
from hdplan.cli.worker import add_worker_parser
from hdplan.planners import PLANNERS
from hdplan.targets import DEFAULT_RESOLUTION


class Parser(argparse.ArgumentParser):
    """argparse, with usage errors in two lines instead of the whole usage text, and
    output options whose PATH comes only after '=' (see :func:`add_output_flag`)."""

    _argv: ClassVar[list[str]] = []  # the arguments parsed last (for the '=' hint)

    def error(self, message: str) -> NoReturn:
        if message.startswith("unrecognized arguments") and bare_outputs:
            stray = message.partition(": ")[2].split()
            message += f" ({equals_hint(stray[0] if stray else 'PATH')})"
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
        Parser._argv = argv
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
                    bare_outputs.append(full)  # for the hint when a stray argument is left
            out.append(tok)
        return out


def build_parser() -> argparse.ArgumentParser:
    """The ``hdplan`` parser with every command; a command's ``run`` is its function."""
    p = Parser(
        prog="hdplan",
        description="Sensor-based path planning (HD-I, Class1, BF, A*) for robot arms in "
        "MuJoCo scenes and on 2-D/3-D maps (Noborio, Maeda, Urakawa, IROS 1999).",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    plan = sub.add_parser("plan", help="plan with one planner and write its outputs")
    target_args(plan)
    plan.add_argument("--planner", default="hdi", help=f"{', '.join(PLANNERS)} (default hdi)")
    planner_args(plan)
    output_args(plan)
    add_output_flag(plan, "--json", "result JSON")
    plan.add_argument(
        "--view", action="store_true", help="then replay it in MuJoCo Studio's web viewer"
    )
    view_args(plan)
    refine_arg(plan)
    sim_args(plan)
    plan.set_defaults(run=cmd_plan)

    cmp_ = sub.add_parser("compare", help="run every applicable planner and print the table")
    target_args(cmp_)
    cmp_.add_argument(
        "--planners", help="comma-separated subset, e.g. bf,astar,hdi (default: all that apply)"
    )
    planner_args(cmp_, compare=True)
    cmp_.add_argument("--markdown", metavar="PATH", help="also write the table as Markdown")
    cmp_.add_argument("--json", metavar="PATH", help="also write the table as JSON")
    cmp_.add_argument("--csv", metavar="PATH", help="also write the table as CSV")
    peer_args(cmp_)
    refine_arg(cmp_)
    sim_args(cmp_, what="add the simulated execution times T_motion_s and T_path_s")
    cmp_.set_defaults(run=cmd_compare)

    sample = sub.add_parser("sample", help="classify a scene's whole grid into the cache")
    sample.add_argument("scene", nargs="?", help="MJCF scene or shipped scene name")
    sample.add_argument("--resolution", "-l", type=int_arg, default=DEFAULT_RESOLUTION)
    sample.add_argument(
        "--joints", type=name_list, help="planning joints, comma-separated, or 'all'"
    )
    sample.add_argument("--hold", help="keyframe holding the other joints (default start)")
    sample.add_argument("--margin", type=float_arg, default=0.0, help="clearance margin [m]")
    sample.add_argument(
        "--cells", choices=("centre", "certified"), default="centre",
        help="centre: classify cell centres; certified: also whole cells, both counts shown",
    )  # fmt: skip
    certify_depth_arg(sample)
    sample.add_argument("--cache-dir", help="cache folder (default $HDPLAN_CACHE or ~/.cache)")
    cluster_args(sample, default="classify here with mujoco.batch on all cores")
    sample.set_defaults(run=cmd_sample)

    sweep = add_sweep_parser(sub)

    render = sub.add_parser("render", help="re-render a saved result without planning again")
    render.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    output_args(render)
    render.set_defaults(run=cmd_render)

    view = sub.add_parser(
        "view", help="replay a saved result in MuJoCo Studio's web viewer (a browser)"
    )
    view.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    view.add_argument("--show", choices=("path", "motion", "refined", "simulation"),
                      default="path", help="what to replay in a loop (default path; "
                      "simulation: the rollout 'hdplan simulate' recorded)")  # fmt: skip
    view.add_argument("--joint-speed", type=float_arg, default=90.0, help="replay speed [deg/s]")
    view_args(view)
    view.set_defaults(run=cmd_view)

    simulate = sub.add_parser(
        "simulate", help="execute a saved result with MuJoCo's physics (docs/simulation.md)"
    )
    simulate.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    simulate.add_argument("--show", choices=("path", "motion"), default="path",
                          help="the shortcut path (default) or the sensing motion")  # fmt: skip
    sim_args(simulate, flag=False)
    add_output_flag(simulate, "--video", "MP4 or GIF of the physics rollout, in real time")
    add_output_flag(simulate, "--plot", "joint angles, velocities, tracking error against time")
    for flag, kind, what in (("--width", int, "video width [px] (default 640)"),
                             ("--height", int, "video height [px] (default 480)"),
                             ("--fps", float, "video frame rate [1/s] (default 30)")):  # fmt: skip
        simulate.add_argument(flag, type=kind, help=what)
    simulate.add_argument("--camera", help="a camera of the scene (default: free camera)")
    simulate.add_argument("--quality", action="store_true", help="shadows, multisampling")
    simulate.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end")
    simulate.set_defaults(run=cmd_simulate)

    scenes = sub.add_parser(
        "scenes",
        help="list the shipped scenes, or a scene file's hinges, ranges and keyframes",
    )
    scenes.add_argument(
        "file", nargs="?", metavar="FILE",
        help="an MJCF scene (or shipped scene name): list its hinges, ranges [deg], "
        "keyframes and which joints would be planned or held",
    )  # fmt: skip
    scenes.add_argument(
        "--joints", type=name_list, help="planning joints, comma-separated, or 'all'"
    )
    scenes.add_argument("--hold", help="keyframe holding the other joints (default start)")
    scenes.add_argument("--wrap", type=name_list, help="joints of range 360 deg: continuous")
    scenes.set_defaults(run=cmd_scenes)

    add_worker_parser(sub)

    for sp in (plan, cmp_, sample, sweep, render, view, simulate, scenes):
        sp.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
        )
    return p
