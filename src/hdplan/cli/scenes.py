"""``hdplan scenes`` and ``sample``: list the shipped scenes or describe one, and
classify a scene's whole grid into the cache (here, or on a Dask cluster).
"""

from __future__ import annotations

import argparse
import sys
import time

from hdplan import maps
from hdplan.cli.common import EXIT_ERROR
from hdplan.cli.options import check_depth_flag, check_numbers
from hdplan.cli.sweep import check_cluster_args
from hdplan.errors import InvalidOption
from hdplan.targets import models_dir, resolve, scene_name, shipped_scenes


def cmd_scenes(args: argparse.Namespace) -> int:
    """``hdplan scenes [FILE]``: the shipped scenes and their keyframes, or one scene's
    hinges, ranges and keyframes."""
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


def cmd_sample(args: argparse.Namespace) -> int:
    """``hdplan sample``: classify a scene's whole grid into the cache."""
    # Local: hdplan.mujoco.scene imports mujoco, which reads MUJOCO_GL once.
    from hdplan.mujoco.scene import Scene

    path = resolve(args.scene)
    if maps.is_map_file(path):
        raise InvalidOption(
            f"sample classifies the C-space of an MJCF scene; {path.name} is a map file, "
            "whose cells are already known"
        )
    check_numbers(args)
    check_depth_flag(args)
    on_cluster = args.workers is not None or args.scheduler is not None
    if on_cluster:
        check_cluster_args(args)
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
            from hdplan.sweeps.cluster import classify_on_cluster, dask_client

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
