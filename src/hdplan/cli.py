"""The ``hdplan`` command: plan, compare, sample, render, scenes.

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

from hdplan.errors import HdplanError, InvalidOption
from hdplan.targets import DEFAULT_RESOLUTION, Target

EXIT_ERROR = 2
EXIT_NO_PATH = 1
RENDERS = Path("renders")

_DEFAULT = object()  # an output flag given without a path: use its default under renders/


def main(argv: Sequence[str] | None = None) -> int:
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
    """argparse, with usage errors in two lines instead of the whole usage text."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_ERROR, f"{self.prog}: error: {message}\nsee '{self.prog} -h'\n")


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
    plan.add_argument("--planner", default="hdi", help="bf, astar, class1, hdi (default hdi)")
    plan.add_argument(
        "--direction", choices=("cw", "ccw"), help="class1 tracing direction (default cw)"
    )
    _planner_args(plan)
    _output_args(plan)
    plan.add_argument("--json", nargs="?", const=_DEFAULT, metavar="PATH", help="result JSON")
    plan.set_defaults(run=_cmd_plan)

    cmp_ = sub.add_parser("compare", help="run every applicable planner and print the table")
    _target_args(cmp_)
    cmp_.add_argument(
        "--planners", help="comma-separated subset, e.g. bf,astar,hdi (default: all that apply)"
    )
    _planner_args(cmp_)
    cmp_.add_argument("--markdown", metavar="PATH", help="also write the table as Markdown")
    cmp_.add_argument("--json", metavar="PATH", help="also write the table as JSON")
    cmp_.add_argument("--csv", metavar="PATH", help="also write the table as CSV")
    cmp_.set_defaults(run=_cmd_compare)

    sample = sub.add_parser("sample", help="classify a scene's whole grid into the cache")
    sample.add_argument("scene", nargs="?", help="MJCF scene or shipped scene name")
    sample.add_argument("--resolution", "-l", type=int, default=DEFAULT_RESOLUTION)
    sample.add_argument("--joints", type=_names, help="planning joints, comma-separated")
    sample.add_argument("--hold", help="keyframe holding the other joints (default start)")
    sample.add_argument("--margin", type=float, default=0.0, help="clearance margin [m]")
    sample.add_argument("--cache-dir", help="cache folder (default $HDPLAN_CACHE or ~/.cache)")
    _cluster_args(sample, default="classify here with mujoco.batch on all cores")
    sample.set_defaults(run=_cmd_sample)

    sweep = _sweep_parser(sub)

    render = sub.add_parser("render", help="re-render a saved result without planning again")
    render.add_argument("result", help="a JSON written by 'hdplan plan --json'")
    _output_args(render)
    render.set_defaults(run=_cmd_render)

    scenes = sub.add_parser("scenes", help="list the shipped scenes and their keyframes")
    scenes.set_defaults(run=_cmd_scenes)

    for sp in (plan, cmp_, sample, sweep, render, scenes):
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
    from hdplan.render import FreeCamera

    return FreeCamera(**free)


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
    p.add_argument("--joints", type=_names, help="scenes: planning joints, comma-separated")
    p.add_argument("--hold", help="scenes: keyframe that holds the other joints (default start)")
    p.add_argument(
        "--start",
        help="scenes: keyframe or joint values in degrees 'a,b,c' (default keyframe start); "
        "maps: cell indices in array order (2-D: row,col)",
    )
    p.add_argument("--goal", help="as --start (default keyframe goal)")
    p.add_argument("--scenario", type=int, help="maps: problem N of the .scen/.3dscen beside it")
    p.add_argument("--margin", type=float, help="scenes: clearance margin [m] (default 0)")
    p.add_argument("--cache-dir", help="scenes: cache of eager grids")


def _planner_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alpha", type=float, help="hdi: weight of moving cost (0 < alpha < 1)")
    p.add_argument("--lookahead", type=int, help="hdi/class1: free steps needed to leave")
    p.add_argument(
        "--corner-cutting",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="allow diagonal moves past Obs corners (the paper's map; default on). "
        "--no-corner-cutting is Moving AI's rule",
    )
    p.add_argument("--eager", action="store_true", help="bf/astar: classify the grid first")
    p.add_argument("--max-expansions", type=int, help="stop after this many expansions")
    p.add_argument("--time-limit", type=float, help="stop after this many seconds")


def _output_args(p: argparse.ArgumentParser) -> None:
    for flag, what in (
        ("--video", "MP4 or GIF of the arm's motion"),
        ("--strip", "Fig. 11 strip of ghosted poses (PNG)"),
        ("--cspace", "Fig. 10 C-space view (PNG)"),
        ("--picture", "2-D maps: Fig. 2-6 picture (PNG)"),
    ):
        p.add_argument(
            flag, nargs="?", const=_DEFAULT, metavar="PATH", help=f"{what}; default under renders/"
        )
    p.add_argument("--show", choices=("path", "motion"), default="path",
                   help="what the video and strip replay (default path)")  # fmt: skip
    p.add_argument("--width", type=int, default=640, help="video width [px]")
    p.add_argument("--height", type=int, default=480, help="video height [px]")
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate [1/s]")
    p.add_argument("--joint-speed", type=float, default=90.0, help="replay speed [deg/s]")
    p.add_argument("--camera", help="a camera of the scene (default: free camera on the arm)")
    p.add_argument("--azimuth", type=float, help="free camera: azimuth [deg]")
    p.add_argument("--elevation", type=float, help="free camera: elevation [deg], < 0 looks down")
    p.add_argument("--distance", type=float, help="free camera: distance to the look-at point [m]")
    p.add_argument("--lookat", type=_point, help="free camera: look-at point 'x,y,z' [m]")
    p.add_argument("--quality", action="store_true", help="shadows, reflections, multisampling")
    p.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end (default auto)")


# -- commands --------------------------------------------------------------------------


def _load(args: argparse.Namespace, *, lazy: bool = True) -> Target:
    from hdplan import maps
    from hdplan.targets import load_target, resolve

    _check_positive(args)
    if maps.is_map_file(resolve(args.target)):
        given = [f"--{k.replace('_', '-')}" for k in ("resolution", "margin", "cache_dir")
                 if getattr(args, k) is not None]  # fmt: skip
        if given:
            verb = "applies" if len(given) == 1 else "apply"
            raise InvalidOption(f"{', '.join(given)} {verb} to MJCF scenes, not to map files")
    if _renders_arm(args):
        import hdplan.render as hr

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
    )


def _renders_arm(args: argparse.Namespace) -> bool:
    return getattr(args, "video", None) is not None or getattr(args, "strip", None) is not None


def _check_positive(args: argparse.Namespace) -> None:
    for name in ("width", "height", "fps", "joint_speed"):
        v = getattr(args, name, None)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise InvalidOption(f"--{name.replace('_', '-')} must be a number > 0, got {v}")


def _planner_options(args: argparse.Namespace) -> dict[str, Any]:
    from hdplan.planners import PLANNERS

    opts: dict[str, Any] = {}
    if args.planner == "hdi" and args.alpha is not None:
        opts["alpha"] = args.alpha
    if args.planner in ("hdi", "class1") and args.lookahead is not None:
        opts["lookahead"] = args.lookahead
    if args.planner == "class1" and args.direction is not None:
        opts["direction"] = args.direction
    _check_applies(args, [args.planner])
    if args.direction is not None and args.planner != "class1":
        raise InvalidOption(f"--direction is an option of class1, not of {args.planner}")
    if args.eager and PLANNERS[args.planner].sensor_based:
        raise InvalidOption(
            f"--eager applies to the model-based planners bf and astar; {args.planner} "
            "senses the map as it moves"
        )
    return opts


def _check_applies(args: argparse.Namespace, planners: Sequence[str]) -> None:
    """Raise for an option that none of the planners takes."""
    for flag, value, users in (
        ("--alpha", args.alpha, ("hdi",)),
        ("--lookahead", args.lookahead, ("hdi", "class1")),
    ):
        if value is not None and not any(p in users for p in planners):
            raise InvalidOption(
                f"{flag} is an option of {' and '.join(users)}, not of {', '.join(planners)}"
            )


def _cmd_plan(args: argparse.Namespace) -> int:
    from hdplan.api import plan
    from hdplan.outputs import result_document, write_json
    from hdplan.planners import PLANNERS

    if args.planner not in PLANNERS:
        from hdplan.errors import UnknownName

        raise UnknownName("planner", args.planner, PLANNERS)
    opts = _planner_options(args)
    camera = _camera(args)
    target = _load(args)
    _check_outputs(args, target)
    result = plan(
        target.world,
        target.start,
        target.goal,
        planner=args.planner,
        corner_cutting=args.corner_cutting,
        eager=args.eager,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
        **opts,
    )
    print(target.describe())
    print(result.summary())
    if not result.success:
        print(f"  {result.message}")
    stem = RENDERS / target.name / result.planner
    if args.json is not None:
        path = _out(args.json, stem.with_suffix(".json"))
        write_json(path, result_document(target, result, relative_to=path.parent))
        print(f"wrote {path}")
    for p in _render(args, target, result, stem, camera):
        print(f"wrote {p}")
    return 0 if result.success else EXIT_NO_PATH


def _out(value: object, default: Path) -> Path:
    return default if value is _DEFAULT else Path(str(value))


def _check_outputs(args: argparse.Namespace, target: Target) -> None:
    from hdplan.outputs import check_outputs

    check_outputs(
        target, video=args.video, strip=args.strip, cspace=args.cspace, picture=args.picture,
        show=args.show,
    )  # fmt: skip


def _render(
    args: argparse.Namespace, target: Target, result: Any, stem: Path, camera: Any
) -> list[Path]:
    from hdplan.outputs import render_outputs

    outs = {
        "video": (args.video, stem.with_suffix(".mp4")),
        "strip": (args.strip, stem.with_name(stem.name + "_strip.png")),
        "cspace": (args.cspace, stem.with_name(stem.name + "_cspace.png")),
        "picture": (args.picture, stem.with_name(stem.name + "_map.png")),
    }
    chosen = {k: _out(v, d) for k, (v, d) in outs.items() if v is not None}
    if not chosen:
        return []
    return render_outputs(
        target,
        result,
        show=args.show,
        width=args.width,
        height=args.height,
        fps=args.fps,
        joint_speed_deg=args.joint_speed,
        camera=camera,
        quality=True if args.quality else None,
        gl=args.gl,
        video=chosen.get("video"),
        strip=chosen.get("strip"),
        cspace=chosen.get("cspace"),
        picture=chosen.get("picture"),
    )


def _cmd_compare(args: argparse.Namespace) -> int:
    from hdplan import tables
    from hdplan.files import write_text

    target = _load(args)
    entries = (
        tables.entries_from_names(_names(args.planners), target.ndim)
        if args.planners
        else tables.default_entries(target.ndim)
    )
    _check_applies(args, [e.planner for e in entries])
    results = tables.compare(
        target.world,
        target.start,
        target.goal,
        entries,
        corner_cutting=args.corner_cutting,
        eager=args.eager,
        alpha=args.alpha,
        lookahead=args.lookahead,
        max_expansions=args.max_expansions,
        time_limit=args.time_limit,
    )
    print(target.describe())
    print(tables.format_text(results))
    for flag, fmt in (("markdown", tables.format_markdown), ("json", tables.format_json),
                      ("csv", tables.format_csv)):  # fmt: skip
        path = getattr(args, flag)
        if path:
            print(f"wrote {write_text(path, fmt(results))}")
    return 0 if all(r.success for _, r in results) else EXIT_NO_PATH


def _cmd_sample(args: argparse.Namespace) -> int:
    from hdplan import maps
    from hdplan.scene import Scene
    from hdplan.targets import resolve

    path = resolve(args.scene)
    if maps.is_map_file(path):
        raise InvalidOption(
            f"sample classifies the C-space of an MJCF scene; {path.name} is a map file, "
            "whose cells are already known"
        )
    scene = Scene.from_file(path, joints=args.joints, hold=args.hold, margin=args.margin)
    world = scene.world(args.resolution, lazy=True, cache_dir=args.cache_dir)
    t0 = time.perf_counter()
    if args.workers is None and args.scheduler is None:
        occ = world.occupancy()
    else:
        from hdplan.cluster import classify_on_cluster, dask_client

        _check_cluster_args(args)
        with dask_client(scheduler=args.scheduler, workers=args.workers) as client:
            occ = world.occupancy(classify=lambda w: classify_on_cluster(w, client))
    dt = time.perf_counter() - t0
    obs = int(occ.sum())
    how = "from the cache" if world.cache_hit else f"{world.classified} configurations classified"
    print(f"{path.name}: {occ.shape} cells, {occ.size - obs} Free, {obs} Obs "
          f"({100 * obs / occ.size:.1f}% Obs); {how} in {dt:.2f} s")  # fmt: skip
    print(f"cache: {world.cache_path}")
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
    sw.add_argument("--alpha", type=_floats, metavar="LIST", help="hdi: alphas, e.g. 0.03,0.1")
    sw.add_argument("--lookahead", type=_ints, metavar="LIST", help="hdi/class1: lookaheads")
    sw.add_argument(
        "--direction", type=_names, metavar="LIST", help="class1: cw, ccw or both (default cw,ccw)"
    )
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
    sw.add_argument("--eager", action="store_true", help="bf/astar: classify the grid first")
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
    from hdplan.sweep_summary import summarize, write_summary
    from hdplan.sweeps import read_rows, sweep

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
    grid = {
        k: getattr(args, k)
        for k in ("alpha", "lookahead", "direction")
        if getattr(args, k) is not None
    }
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
    from hdplan.sweep_summary import summary_paths

    print("wrote " + ", ".join(str(p) for p in summary_paths(Path(report.out)).values()))
    bad = sum(1 for r in rows if r.get("status") == "error")
    return EXIT_NO_PATH if bad else 0


def _cmd_render(args: argparse.Namespace) -> int:
    from hdplan.outputs import read_result
    from hdplan.targets import load_target

    _check_positive(args)
    doc, result = read_result(args.result)
    src = doc.get("source", {})
    if _renders_arm(args):
        import hdplan.render as hr

        hr.select_backend(args.gl)
    if src.get("kind") == "scene":
        target = load_target(
            src["path"],
            resolution=int(src["resolution"]),
            joints=src.get("joints"),
            hold=src.get("hold"),
            start=src.get("start"),
            goal=src.get("goal"),
            margin=float(src.get("margin", 0.0)),
        )
    else:
        start, goal = (",".join(str(v) for v in doc[k]) for k in ("start", "goal"))
        target = load_target(src["path"], start=start, goal=goal)
    stem = Path(args.result).with_suffix("")
    written = _render(args, target, result, stem, _camera(args))
    if not written:
        raise InvalidOption("nothing to render: give --video, --strip, --cspace or --picture")
    for p in written:
        print(f"wrote {p}")
    return 0


def _cmd_scenes(args: argparse.Namespace) -> int:
    import mujoco

    from hdplan.targets import models_dir, shipped_scenes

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
        print(f"{path.stem:<14} {rel}{default}")
        print(f"{'':<14} keyframes: {', '.join(k for k in keys if k) or '(none)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
