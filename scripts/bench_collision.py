"""Collision-checking throughput: hdplan's batched classifier against a bare MuJoCo loop.

    python scripts/bench_collision.py [--scene models/hd_arm/scene.xml] [--resolution 7]

Prints (1) configurations per second of ``Scene.in_collision_many`` (mujoco.batch on
all cores) and of a bare single-threaded ``mj_kinematics`` + ``mj_collision`` loop
over the same configurations, and their ratio; (2) the time to classify the whole
grid at the resolution, without the cache; (3) the share of the grid's cells that
HD-I checks when it plans lazily from the scene's start to its goal keyframe.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

import hdplan
from hdplan.mujoco.scene import Scene
from hdplan.reproduce.bench import bare_collision_loop

DEFAULT_SCENE = Path(__file__).resolve().parents[1] / "models" / "hd_arm" / "scene.xml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=DEFAULT_SCENE, help="MJCF scene file")
    parser.add_argument("--resolution", type=int, default=7, help="grid resolution l")
    parser.add_argument("--samples", type=int, default=1 << 17, help="random configurations")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    args = parser.parse_args()

    scene = Scene.from_file(args.scene)
    print(f"scene {scene.name} ({scene.path}), MuJoCo {mujoco.__version__}, {os.cpu_count()} CPUs")
    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    if affinity is not None:
        print(f"CPUs this process may use: {affinity}")

    rng = np.random.default_rng(0)
    lo, hi = scene.ranges[:, 0], scene.ranges[:, 1]
    q = lo + rng.random((args.samples, scene.ndim)) * (hi - lo)
    scene.in_collision_many(q[:1024])  # build the batch outside the timing

    def best(fn: Callable[[], np.ndarray]) -> tuple[float, np.ndarray]:
        times, out = [], np.empty(0)
        for _ in range(args.repeat):
            t = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t)
        return min(times), out

    t_batch, ours = best(lambda: scene.in_collision_many(q))
    bare_loop = bare_collision_loop(args.scene, scene.joint_names)
    t_loop, reference = best(lambda: bare_loop(q))
    same = np.array_equal(ours, reference)
    n = args.samples
    print(f"\n[1] {n:,} random configurations ({100 * ours.mean():.1f}% collide)")
    print(f"    hdplan (mujoco.batch, all cores): {n / t_batch:12,.0f} configs/s")
    print(f"    bare loop (1 thread, kin+coll):   {n / t_loop:12,.0f} configs/s")
    print(f"    ratio: {t_loop / t_batch:.2f}x; answers identical: {same}")

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        world = scene.world(args.resolution, lazy=False, cache_dir=tmp, progress=False)
        t_grid = time.perf_counter() - t
        occ = world.occupancy()
        t = time.perf_counter()
        scene.world(args.resolution, lazy=False, cache_dir=tmp, progress=False)
        t_cached = time.perf_counter() - t
    print(f"\n[2] eager grid {world.shape} = {world.ncells:,} cells, no cache")
    print(f"    classified in {t_grid:.2f} s ({world.ncells / t_grid:,.0f} configs/s);")
    print(f"    {100 * (~occ).mean():.1f}% free; loading it from the cache: {t_cached:.3f} s")

    lazy = scene.world(args.resolution)
    start = scene.cell(scene.keyframe("start"), args.resolution)
    goal = scene.cell(scene.keyframe("goal"), args.resolution)
    print(f"\n[3] planning lazily at resolution {args.resolution}, {start} -> {goal}")
    for planner in ("hdi", "bf", "astar"):
        world_p = lazy if planner == "hdi" else scene.world(args.resolution)
        result = hdplan.plan(world_p, start, goal, planner=planner)
        share = 100 * result.checks / world.ncells
        print(f"    {result.summary()}")
        print(f"      checked {result.checks:,} of {world.ncells:,} cells ({share:.2f}%)")


if __name__ == "__main__":
    main()
