"""``hdplan simulate`` and ``plan --simulate``: execute a result with MuJoCo's physics
(:mod:`hdplan.motion.simulate`, docs/simulation.md), record and render the rollout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import hdplan.render as hr
from hdplan import maps
from hdplan.cli.common import DEFAULT, EXIT_NO_PATH
from hdplan.cli.options import render_options
from hdplan.errors import InvalidOption
from hdplan.targets import SceneTarget, resolve

if TYPE_CHECKING:
    from hdplan.render.options import RenderOptions
    from hdplan.targets import Target


def sim_values(args: argparse.Namespace) -> tuple[float, float, float]:
    """--vmax [deg/s], --amax [deg/s^2] and --tracking-tol [deg], defaults filled in."""
    from hdplan.motion.trajectory import DEFAULT_AMAX_DEG_S2, DEFAULT_VMAX_DEG_S

    vmax = DEFAULT_VMAX_DEG_S if args.vmax is None else args.vmax
    amax = DEFAULT_AMAX_DEG_S2 if args.amax is None else args.amax
    tol = 5.0 if args.tracking_tol is None else args.tracking_tol
    return vmax, amax, tol


def check_sim_args(args: argparse.Namespace) -> None:
    """The simulation's options, before any work."""
    simulating = getattr(args, "simulate", True)
    given = [f"--{k.replace('_', '-')}" for k in ("vmax", "amax", "tracking_tol")
             if getattr(args, k, None) is not None]  # fmt: skip
    if given and not simulating:
        raise InvalidOption(f"{', '.join(given)} shape the simulation: add --simulate")
    if not simulating:
        return
    from hdplan.motion.trajectory import check_limit_options  # only when simulating

    vmax, amax, tol = sim_values(args)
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


def check_sim_outputs(json_path: Path, video: Path | None, inputs: Sequence[Path]) -> None:
    """The rollout's files (npz, video, time plot) against the inputs and each other."""
    from hdplan.motion.simulate import check_simulation_output, npz_path_for, plot_path_for

    npz = npz_path_for(json_path)
    check_simulation_output(npz)
    outs: dict[str, Path] = {"json": json_path}
    if video is not None:
        outs["video"] = video
        outs["strip"] = plot_path_for(video)  # the time plot (a picture), beside the video
    check_plot_paths(outs, [*inputs, npz])


def check_plot_paths(outs: dict[str, Path], inputs: Sequence[Path]) -> None:
    """check_output_paths, the time plot (checked as a picture, kind "strip") named so."""
    from hdplan.render.outputs import check_output_paths

    try:
        check_output_paths(outs, inputs)
    except InvalidOption as e:
        raise InvalidOption(str(e).replace("--strip", "--plot")) from None


def run_simulation(
    args: argparse.Namespace, target: Target, result: Any, json_path: Path,
    doc: dict[str, Any], video: Path | None, options: RenderOptions,
) -> Any:  # fmt: skip
    """Simulate, record (npz, JSON), render the rollout; print what was written."""
    from hdplan.motion import simulate as sim

    assert isinstance(target, SceneTarget)  # check_sim_args refused maps
    vmax, amax, tol = sim_values(args)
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
        target, run, video=video, plot=plot_path, fps=options.fps, width=options.width,
        height=options.height, camera=options.camera, quality=options.quality, gl=options.gl,
    )  # fmt: skip
    for p in written:
        print(f"wrote {p}")
    return run


def cmd_simulate(args: argparse.Namespace) -> int:
    """``hdplan simulate``: execute a saved result with MuJoCo's physics."""
    from hdplan.render.document import load_result

    options = render_options(args)
    check_sim_args(args)
    result_path = Path(args.result)
    video = None
    if args.video is not None:
        video = (
            result_path.with_name(result_path.stem + "_sim.mp4")
            if args.video == DEFAULT else Path(args.video)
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
        result_path.with_name(result_path.stem + "_sim.png") if args.plot == DEFAULT
        else Path(args.plot)
    )  # fmt: skip
    check_sim_outputs(result_path, video, saved.target.inputs)
    if plot is not None:
        check_plot_paths({"strip": plot}, [*saved.target.inputs, result_path])
    doc = json.loads(result_path.read_text())
    args.plot = None if plot is None else str(plot)
    run = run_simulation(args, saved.target, saved.result, result_path, doc, video, options)
    return 0 if run.success else EXIT_NO_PATH


def with_sim_columns(args: argparse.Namespace, target: Target, extra: Any) -> Any:
    """``compare --simulate``: the table's extra columns with the simulated times."""
    from hdplan.motion.simulate import simulation_columns

    assert isinstance(target, SceneTarget)  # check_sim_args refused maps
    vmax, amax, _ = sim_values(args)
    sim_cols = simulation_columns(target, vmax_deg_s=vmax, amax_deg_s2=amax)

    def columns(result: Any) -> dict[str, Any]:
        return {**(extra(result) if extra is not None else {}), **sim_cols(result)}

    return columns
