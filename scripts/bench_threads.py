"""Compiled checks on every core: the threshold, 6-joint HD-I against a bare loop, scaling.

    nice -n 10 python scripts/bench_threads.py [--level 7] [--repeat 2] [--threads 1 2 4]

Every ratio is measured baseline and candidate in the same run (the machine may be
loaded: the load average is printed before each part):

1. Threshold (:data:`hdplan.batching.THREADS_MIN_CELLS`): ``check_cells`` on n
   seeded cells of the default scene and of arm6 (all joints) at l = 7, on one
   thread and on ``check_on_threads`` with 2 threads; best and median of many calls.
2. HD-I lazy with six joints at ``--level`` (arm6, all joints; the 6-joint capsule
   arm of ``scripts/bench_speed.py``): planning time with the compiled checks on all
   usable cores, on one thread, and a bare single-thread MuJoCo loop
   (:func:`hdplan.reproduce.bench.bare_collision_loop`) over exactly the cells the
   planner sensed; the two runs are compared field by field.
3. Scaling over ``--threads``: the compiled checks alone (the sensed cells of [2] in
   728-cell batches, as HD-I asks them) and HD-I itself.

``--ur5e`` adds [2] and [3] on the Menagerie-style UR5e of the tests
(``tests/menagerie.py``: included robot file, visual meshes, collision capsules and
one convex mesh, welded base), all six joints planned.

numba's pool is started with max(4, usable cores) threads (unless NUMBA_NUM_THREADS
is set) and each row lowers it with ``numba.set_num_threads``.
"""

from __future__ import annotations

import os

# numba's pool size is read when numba is first imported (below)
os.environ.setdefault("NUMBA_NUM_THREADS", str(max(4, len(os.sched_getaffinity(0)))))

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

from bench_speed import capsule_arm_xml, hdi_run, same
from hdplan.api import plan
from hdplan.batching import THREADS_MIN_CELLS
from hdplan.mujoco import native
from hdplan.mujoco.scene import Scene
from hdplan.reproduce.bench import bare_collision_loop, best_of
from hdplan.targets import load_target

REPO = Path(__file__).resolve().parents[1]
CORES = len(os.sched_getaffinity(0))


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (5 min {five:.2f}) on {CORES} usable cores"


def _interleaved(
    ck: native.CompiledChecker, cells: np.ndarray, reps: int
) -> dict[str, list[float]]:
    """Times [s] of check_cells (the kernels' loop, one thread: "one") and of
    check_on_threads on two ("two"), call by call in turn (both see the same load)."""
    n = len(cells)
    out = np.zeros(n, dtype=np.bool_)
    times: dict[str, list[float]] = {"one": [], "two": []}
    for _ in range(reps):
        t0 = time.perf_counter()
        native.check_cells(ck.ints, ck.floats, ck.qpos, ck.occ, cells, n, out)
        times["one"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        native.check_on_threads(ck.ints, ck.floats, cells, n, out, 2)
        times["two"].append(time.perf_counter() - t0)
    return times


def bench_threshold(sizes: list[int]) -> None:
    print(f"[1] check_cells, 1 thread against check_on_threads on 2; {load()}")
    print(
        "    scene        n   1 thr best[us]  med[us]   2 thr best[us]  med[us]"
        "  best ratio  med ratio"
    )
    for name, path, kw in [
        ("default", REPO / "models/hd_arm/scene.xml", {}),
        ("arm6", REPO / "models/arm6/scene.xml", {"joints": "all"}),
    ]:
        scene = Scene.from_file(path, **kw)
        grid = scene.grid(7)
        ck = native.make_checker(scene, grid, threads=2)
        assert ck is not None
        rng = np.random.default_rng(0)
        for n in sizes:
            cells = rng.integers(0, grid.cells_per_axis, size=(n, scene.ndim))
            times = _interleaved(ck, cells, max(20, 20000 // n))
            b1, m1 = min(times["one"]) * 1e6, float(np.median(times["one"])) * 1e6
            b2, m2 = min(times["two"]) * 1e6, float(np.median(times["two"])) * 1e6
            print(
                f"    {name:8s} {n:5d}  {b1:14.1f}  {m1:7.1f}  {b2:15.1f}  {m2:7.1f}"
                f"  {b2 / b1:10.2f}  {m2 / m1:9.2f}"
            )
    print(f"    THREADS_MIN_CELLS = {THREADS_MIN_CELLS}")


def hdi_rows(name: str, spec: str, lev: int, repeat: int, threads: list[int]) -> None:
    target = load_target(spec, resolution=lev, joints="all")
    scene = target.scene
    assert scene is not None and scene.path is not None

    def run(k: int) -> tuple[Any, Any]:
        numba.set_num_threads(k)
        world = scene.world(lev)
        return hdi_run(world, target.start, target.goal, plain=False)

    print(f"[2] HD-I lazy, {name}, {scene.ndim} joints, l = {lev}; {load()}")
    t_all, (r_all, sensor) = best_of(repeat, lambda: run(CORES))
    t_one, (r_one, s_one) = best_of(repeat, lambda: run(1))
    ok = same(r_all, r_one) and sensor.sensed == s_one.sensed
    q = scene.configs(np.asarray(sensor.sensed), lev)
    loop = bare_collision_loop(scene.path, scene.joint_names)
    t_loop, _ = best_of(repeat, lambda: loop(q))
    print(f"    checks {r_all.checks:,}  status {r_all.status.value}  same results: {ok}")
    print(f"    bare single-thread MuJoCo loop over its cells: {t_loop:8.3f} s")
    print(f"    HD-I, checks on {CORES} threads:  {t_all:8.3f} s   /loop {t_all / t_loop:5.2f}")
    print(f"    HD-I, checks on 1 thread:   {t_one:8.3f} s   /loop {t_one / t_loop:5.2f}")

    print(f"[3] scaling, {name}, l = {lev}; {load()}")
    cells = np.asarray(sensor.sensed, dtype=np.int64)
    ck = scene.world(lev).compiled_checker()
    assert ck is not None
    out = np.zeros(len(cells), dtype=np.bool_)

    def checks() -> None:
        for lo in range(0, len(cells), 728):
            part = cells[lo : lo + 728]
            out[lo : lo + len(part)] = native.check_batch(ck, part)  # as the world checks

    print("    threads   checks alone[s]  /1 thread  /loop   HD-I[s]  /1 thread  /loop")
    base_c = base_h = 0.0
    for k in threads:
        numba.set_num_threads(k)
        t_c, _ = best_of(repeat, checks)
        t_h, _ = best_of(repeat, lambda k=k: run(k))
        base_c, base_h = (t_c, t_h) if k == threads[0] else (base_c, base_h)
        print(
            f"    {k:7d}  {t_c:16.3f}  {t_c / base_c:9.2f}  {t_c / t_loop:5.2f}"
            f"  {t_h:8.3f}  {t_h / base_h:9.2f}  {t_h / t_loop:5.2f}"
        )
    numba.set_num_threads(CORES)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--level", type=int, default=7)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=[2, 4, 6, 8, 12, 16, 24, 32, 48, 80, 242, 728]
    )
    parser.add_argument("--no-threshold", action="store_true")
    parser.add_argument("--no-capsule", action="store_true")
    parser.add_argument("--ur5e", action="store_true", help="also the tests' Menagerie-style UR5e")
    args = parser.parse_args(argv)
    if max(args.threads) > numba.config.NUMBA_NUM_THREADS:
        parser.error(f"NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS} is below --threads")
    print(load())
    t0 = time.perf_counter()
    wall = np.zeros((8, 8), dtype=bool)
    wall[1:7, 4] = True
    plan(wall, (4, 0), (4, 7), planner="hdi")  # load the compiled kernels first
    print(f"numba cache load / compile on first call: {time.perf_counter() - t0:.2f} s")
    threads = numba.get_num_threads()  # starts numba's threading layer (no kernel does)
    print(f"threading layer: {numba.threading_layer()}, numba threads {threads}")
    if not args.no_threshold:
        bench_threshold(args.sizes)
    hdi_rows("arm6 (all joints)", "arm6", args.level, args.repeat, args.threads)
    if not args.no_capsule:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "capsule-arm-6.xml"
            path.write_text(capsule_arm_xml(6))
            hdi_rows("capsule arm (bench_speed)", str(path), args.level, args.repeat, args.threads)
    if args.ur5e:
        sys.path.insert(0, str(REPO / "tests"))
        from menagerie import ur5e_scene

        with tempfile.TemporaryDirectory() as tmp:
            path = ur5e_scene(Path(tmp) / "ur5e")
            hdi_rows("Menagerie-style UR5e", str(path), args.level, args.repeat, args.threads)
    print(load())


if __name__ == "__main__":
    main()
