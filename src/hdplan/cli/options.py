"""From parsed arguments to checked values, before any work: the target, the planner's
options, the rendering options (:class:`hdplan.render.options.RenderOptions`).

Every bad value raises :class:`hdplan.errors.InvalidOption` with one line naming its
flag; :func:`hdplan.cli.main` prints it and exits with status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

import hdplan.render as hr
from hdplan import maps
from hdplan.cli.common import (
    and_list,
    bare_outputs,
    equals_hint,
    flag_of,
    model_based,
    option_flags,
)
from hdplan.errors import HdplanError, InvalidOption, RenderError
from hdplan.grid import difference, make_periods
from hdplan.mujoco.cellmode import check_certify_depth
from hdplan.planners import PLANNERS
from hdplan.render import FreeCamera
from hdplan.render.options import RenderOptions
from hdplan.targets import DEFAULT_RESOLUTION, Target, load_target, resolve

# Start and goal farther apart than this many cells on an axis get a note before
# planning: any planner then needs at least as many checks (seconds per million).
LONG_WALK_CELLS = 1_000_000

# Rendering options and the outputs they shape (an option no output uses is refused).
RENDER_USERS = {
    "show": ("video", "strip", "view", "simulate"), "width": ("video",), "height": ("video",),
    "fps": ("video",), "joint_speed": ("video", "strip", "view"), "camera": ("video", "strip"),
    "duration": ("video",),
    "azimuth": ("video", "strip"), "elevation": ("video", "strip"),
    "distance": ("video", "strip"), "lookat": ("video", "strip"), "quality": ("video",),
    "gl": ("video", "strip"),
}  # fmt: skip


def load(args: argparse.Namespace, *, lazy: bool = True) -> Target:
    """The target the command's arguments name, its options checked first."""
    check_numbers(args)
    check_depth_flag(args)
    try:
        source = resolve(args.target)
    except HdplanError:
        if args.target is not None and bare_outputs:  # `plan --json out.json`
            raise InvalidOption(
                f"{args.target!r} is neither a file nor a shipped scene: {equals_hint(args.target)}"
            ) from None
        raise
    if maps.is_map_file(source):
        given = [f"--{k.replace('_', '-')}"
                 for k in ("resolution", "margin", "cache_dir", "cells", "wrap", "certify_depth")
                 if getattr(args, k) is not None]  # fmt: skip
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise InvalidOption(f"{', '.join(given)} {verb} to MJCF scenes, not to map files")
    if renders_arm(args):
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


def check_depth_flag(args: argparse.Namespace) -> None:
    """--certify-depth: with --cells certified, and a depth the certificate takes."""
    depth = getattr(args, "certify_depth", None)
    if depth is None:
        return
    if getattr(args, "cells", None) != "certified":
        raise InvalidOption("--certify-depth refines certified cells: add --cells certified")
    try:
        check_certify_depth(depth)
    except InvalidOption as e:
        raise InvalidOption(f"--certify-depth: {e}") from None


def warn(args: argparse.Namespace, target: Target) -> None:
    """The target's warnings, and a note when start and goal are very far apart."""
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


def renders_arm(args: argparse.Namespace) -> bool:
    return getattr(args, "video", None) is not None or getattr(args, "strip", None) is not None


def check_render_flags(args: argparse.Namespace) -> None:
    """Refuse rendering options that no requested output uses (they would be ignored)."""
    for name, users in RENDER_USERS.items():
        v = getattr(args, name, None)
        if v is None or v is False:
            continue
        if not any(getattr(args, u, None) not in (None, False) for u in users):
            flag = f"--{name.replace('_', '-')}"
            need = " or ".join(f"--{u}" for u in users)
            raise InvalidOption(f"{flag} shapes {need}, which this command does not write")


def check_numbers(args: argparse.Namespace) -> None:
    """The margin and the planners' limits and options (the rendering options are
    :func:`render_options`')."""
    margin = getattr(args, "margin", None)
    if margin is not None and not (math.isfinite(margin) and margin >= 0):
        raise InvalidOption(f"--margin must be a number >= 0 [m], got {margin}")
    check_limits(args)


def check_limits(args: argparse.Namespace) -> None:
    """--time-limit, --max-expansions and each planner option's value."""
    t = getattr(args, "time_limit", None)
    if t is not None and not (math.isfinite(t) and t > 0):
        raise InvalidOption(f"--time-limit must be a number of seconds > 0, got {t}")
    n = getattr(args, "max_expansions", None)
    if n is not None and not 1 <= n <= 1 << 62:
        raise InvalidOption(f"--max-expansions must be an integer >= 1 (at most 2^62), got {n}")
    # A planner option's value, checked before the work by the options class of
    # every planner that takes it (the message starts with the option's name).
    for name, takers in option_flags().items():
        value = getattr(args, name, None)
        if value is None:
            continue
        for spec, _ in takers:
            try:
                spec.options(**{name: value})
            except InvalidOption as exc:
                message = str(exc).removeprefix(name)
                raise InvalidOption(f"{flag_of(name)}{message}") from None


def planner_options(args: argparse.Namespace) -> dict[str, Any]:
    """The options of ``--planner`` that were given, checked against it."""
    spec = PLANNERS[args.planner]
    opts = {n: getattr(args, n) for n in spec.option_names if getattr(args, n, None) is not None}
    check_applies(args, [args.planner])
    if args.eager and spec.sensor_based:
        raise InvalidOption(
            f"--eager applies to the model-based planners {and_list(model_based())}; "
            f"{args.planner} senses the map as it moves"
        )
    if args.refine and not spec.sensor_based:
        sensor = [n for n, sp in PLANNERS.items() if sp.sensor_based]
        raise InvalidOption(
            f"--refine applies to the sensor-based planners {and_list(sensor)}; {args.planner} "
            "already returns the shortest path through what it knows"
        )
    return opts


def check_applies(args: argparse.Namespace, planners: Sequence[str]) -> None:
    """Raise for an option that none of the planners takes."""
    for name, takers in option_flags().items():
        users = [spec.name for spec, _ in takers]
        if getattr(args, name, None) is not None and not any(p in users for p in planners):
            raise InvalidOption(
                f"{flag_of(name)} is an option of {and_list(users)}, not of {', '.join(planners)}"
            )


def camera_option(args: argparse.Namespace) -> Any:
    """The camera option: a scene camera's name, a free camera, or None (default framing)."""
    free = {k: getattr(args, k, None) for k in ("azimuth", "elevation", "distance", "lookat")}
    if all(v is None for v in free.values()):
        return getattr(args, "camera", None)
    if args.camera is not None:
        raise InvalidOption("give either --camera or free-camera options, not both")
    try:
        return FreeCamera(**free)
    except RenderError as e:  # the message starts with the field's name
        raise InvalidOption(f"--{e}") from None


# The flags of the rendering options and their RenderOptions fields.
_RENDER_FIELDS = (
    ("show", "show"), ("width", "width"), ("height", "height"), ("fps", "fps"),
    ("joint_speed", "joint_speed_deg"), ("duration", "duration"), ("gl", "gl"),
)  # fmt: skip


def render_options(args: argparse.Namespace) -> RenderOptions:
    """The command's rendering options, checked once, before any work: the flags given
    (the others keep :class:`RenderOptions`' defaults), the camera
    (:func:`camera_option`), and the video's pace kept within its bounds unless
    --joint-speed is given."""
    given = {field: getattr(args, flag) for flag, field in _RENDER_FIELDS
             if getattr(args, flag, None) is not None}  # fmt: skip
    return RenderOptions(
        **given,
        bounds=getattr(args, "joint_speed", None) is None,
        camera=camera_option(args),
        quality=True if getattr(args, "quality", False) else None,
    )
