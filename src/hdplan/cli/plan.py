"""``hdplan plan``, ``compare`` and ``render``: plan (with one planner or all that
apply), write the result and its videos and pictures, or re-render a saved result.

The default output folder, ``renders/<target>/`` (:data:`hdplan.cli.common.RENDERS`),
is this command line's choice; the library writes only the files it is given.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import hdplan.render as hr
from hdplan.cli.common import (
    DEFAULT,
    EXIT_NO_PATH,
    RENDERS,
    name_list,
    option_flags,
    progress_lines,
)
from hdplan.cli.options import (
    check_applies,
    check_render_flags,
    load,
    planner_options,
    render_options,
    renders_arm,
    warn,
)
from hdplan.cli.simulate import check_sim_args, check_sim_outputs, run_simulation, with_sim_columns
from hdplan.cli.view import check_view_args, serve_view
from hdplan.errors import InvalidOption, RenderError, UnknownName
from hdplan.files import write_text
from hdplan.planners import PLANNERS
from hdplan.targets import MapTarget, SceneTarget

if TYPE_CHECKING:
    from hdplan.render.options import RenderOptions
    from hdplan.targets import Target


def cmd_plan(args: argparse.Namespace) -> int:
    """``hdplan plan``: plan with one planner, print the result, write its outputs."""
    from hdplan.api import plan
    from hdplan.render.document import result_document, write_json
    from hdplan.render.outputs import default_output_dir, output_stem

    if args.planner not in PLANNERS:
        raise UnknownName("planner", args.planner, PLANNERS)
    planner_opts = planner_options(args)
    check_render_flags(args)
    options = render_options(args)
    check_view_args(args)
    if args.show == "refined" and not args.refine:
        raise InvalidOption("--show refined replays the learned path: add --refine")
    check_sim_args(args)
    target = load(args)
    warn(args, target)
    stem = default_output_dir(target.source, RENDERS) / output_stem(
        args.planner, target.settings.get("cells", "centre")
    )
    if args.simulate and args.json is None:
        args.json = DEFAULT  # the simulation is recorded in the result JSON
    outs = _chosen_outputs(args, stem, ("json", "video", "strip", "cspace", "picture"), options)
    _check_outputs(target, outs, target.inputs, options)
    sim_video = outs.pop("video", None) if args.simulate else None
    if args.simulate:
        check_sim_outputs(outs["json"], sim_video, target.inputs)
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
        refine_progress=progress_lines(args),
        **planner_opts,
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
            run_simulation(args, target, result, path, doc, sim_video, options)
        elif args.simulate:
            print("  not simulated: the result has no path (--show motion simulates the motion)")
    for p in _render(target, result, outs, options):
        print(f"wrote {p}")
    if args.view:
        serve_view(args, target, result, options.show, options.joint_speed_deg)
    return 0 if result.success else EXIT_NO_PATH


def _chosen_outputs(
    args: argparse.Namespace, stem: Path, kinds: Sequence[str], options: RenderOptions
) -> dict[str, Path]:
    """The file of each output option given: its own PATH, or its default from stem."""
    from hdplan.render.outputs import default_output_names

    defaults = default_output_names(stem, show=options.show)
    chosen = {}
    for kind in kinds:
        value = getattr(args, kind, None)
        if value is not None:
            chosen[kind] = defaults[kind] if value == DEFAULT else Path(value)
    return chosen


def _check_outputs(
    target: Target, outs: dict[str, Path], inputs: Sequence[Path], options: RenderOptions
) -> None:
    """Everything about the outputs that can be checked before planning."""
    from hdplan.render.outputs import check_output_paths, check_outputs

    check_outputs(target, options, video=outs.get("video"), strip=outs.get("strip"),
                  cspace=outs.get("cspace"), picture=outs.get("picture"))  # fmt: skip
    check_output_paths(outs, inputs)
    if isinstance(target, SceneTarget) and ("video" in outs or "strip" in outs):
        try:
            hr.check_camera_reach(target.scene.model, options.camera)
        except RenderError as e:
            raise InvalidOption(f"--{e}") from None


def _render(
    target: Target, result: Any, outs: dict[str, Path], options: RenderOptions
) -> list[Path]:
    from hdplan.render.outputs import render_outputs

    if not outs:
        return []
    return render_outputs(
        target,
        result,
        options,
        video=outs.get("video"),
        strip=outs.get("strip"),
        cspace=outs.get("cspace"),
        picture=outs.get("picture"),
    )


def cmd_compare(args: argparse.Namespace) -> int:
    """``hdplan compare``: every applicable planner (and OMPL's), one table."""
    from hdplan.planners import peers
    from hdplan.render.outputs import check_output_paths
    from hdplan.sweeps import compare as tables

    if args.planners is not None and not name_list(args.planners):
        raise InvalidOption(
            f"--planners {args.planners!r} names no planner; give some, e.g. "
            f"--planners {','.join(list(PLANNERS)[:3])}, or leave it out for all that apply"
        )
    peer_names = _peer_names(args)
    target = load(args)
    warn(args, target)
    if peer_names and isinstance(target, MapTarget):
        raise InvalidOption(
            "--peers plans with OMPL in an MJCF scene's joint space; "
            f"{target.source.name} is a map file"
        )
    check_sim_args(args)
    outs = {k: Path(getattr(args, k)) for k in ("markdown", "json", "csv") if getattr(args, k)}
    check_output_paths(outs, target.inputs)
    entries = (
        tables.entries_from_names(name_list(args.planners), target.ndim)
        if args.planners is not None
        else tables.default_entries(target.ndim)
    )
    check_applies(args, [e.planner for e in entries])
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
        options={n: getattr(args, n) for n in option_flags(compare=True)},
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
        extra = with_sim_columns(args, target, extra)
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
    from hdplan.planners import peers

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
        args.peer_time = peers.DEFAULT_TIME_LIMIT
    if args.peer_seed is None:
        args.peer_seed = peers.DEFAULT_SEED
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
    from hdplan.planners import peers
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


def cmd_render(args: argparse.Namespace) -> int:
    """``hdplan render``: re-render a saved result without planning again."""
    from hdplan.render.document import load_result

    check_render_flags(args)
    options = render_options(args)
    outs = _chosen_outputs(
        args, Path(args.result).with_suffix(""), ("video", "strip", "cspace", "picture"), options
    )
    if not outs:
        raise InvalidOption("nothing to render: give --video, --strip, --cspace or --picture")
    if renders_arm(args):
        hr.select_backend(args.gl)  # before loading the scene imports mujoco
    saved = load_result(args.result)
    target = saved.target
    _check_outputs(target, outs, (Path(args.result), *target.inputs), options)
    for warning in saved.warnings:
        print(f"hdplan render: warning: {warning}", file=sys.stderr)
    for note in saved.notes:
        print(f"hdplan render: note: {note}", file=sys.stderr)
    for p in _render(target, saved.result, outs, options):
        print(f"wrote {p}")
    return 0
