"""Measure hdplan against its peers, side by side in one run, and write the ratios.

    python scripts/bench.py [--scene scene] [--loop-samples 50000] [--frames 60]

On the default scene at resolution 7 (128^3 = 2097152 cells):

1. eager classification of the whole grid: ``world.occupancy()`` (mujoco.batch on
   all cores, a temporary cache folder so nothing is reused) against a bare
   single-threaded ``mj_kinematics`` + ``mj_collision`` loop, timed on a seeded
   sample of ``--loop-samples`` cells and extrapolated to the grid;
2. A* on the classified grid against ``skimage.graph.MCP_Geometric`` (costs 1 Free,
   inf Obs, fully connected), both path lengths printed;
3. HD-I planning lazily against classifying the whole grid first (no cache), then
   planning: time and collision checks;
4. rendering: frames per second of ``hdplan.render.ArmRenderer`` at 640x480, fast
   and quality mode, ``--frames`` frames each;
5. OMPL side by side (``scripts/bench_peers.py``, skipped with ``--no-peers`` or
   without the extra hdplan[peers]): every shipped scene, medians of 10 seeds.
6. planning speed (``scripts/bench_speed.py``, skipped with ``--no-speed``): HD-I
   against a bare MuJoCo loop over the cells it sensed at l = 7, 8, 9, the compiled
   known-grid A*/BF against MCP_Geometric, and HD-I's scaling plot (about 3 minutes).

Times are the best of ``--repeat`` runs (other processes on the machine add noise).

Prints the lines and writes them to ``renders/tables/bench.md`` and ``bench.json``,
and refreshes ``renders/tables/RESULTS.md``. About a minute on 2 cores.
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

import hdplan.render
from hdplan.errors import RenderError


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=None, help="MJCF scene or shipped name (default scene)")
    parser.add_argument("--resolution", type=int, default=7, help="grid resolution l")
    parser.add_argument("--loop-samples", type=int, default=50000, help="configs the loop times")
    parser.add_argument("--frames", type=int, default=60, help="frames per rendering mode")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--no-render", action="store_true", help="skip the rendering benchmark")
    parser.add_argument("--no-peers", action="store_true", help="skip the OMPL side by side")
    parser.add_argument("--no-speed", action="store_true", help="skip scripts/bench_speed.py")
    parser.add_argument("--out", type=Path, default=None, help="folder (renders/tables)")
    args = parser.parse_args()

    # MuJoCo reads MUJOCO_GL once, at its first import: choose the back end first.
    with contextlib.suppress(RenderError):
        hdplan.render.select_backend()
    from hdplan.reproduce import bench, default_out_dir

    doc = bench.run_bench(
        scene_spec=args.scene,
        resolution=args.resolution,
        loop_samples=args.loop_samples,
        frames=args.frames,
        repeat=args.repeat,
        render=not args.no_render,
        log=print,
    )
    print()
    print("\n".join(bench.bench_lines(doc)))
    for p in bench.write_bench(doc, default_out_dir() if args.out is None else args.out):
        print(f"wrote {p}")
    if not args.no_peers:
        from hdplan.planners import peers

        if not peers.have_ompl():
            print(f"[5] OMPL side by side skipped: {peers.INSTALL_HINT} installs OMPL")
        else:
            import bench_peers  # scripts/bench_peers.py, beside this file

            print("\n[5] OMPL side by side")
            bench_peers.main(["--out", str(args.out)] if args.out else [])
    if not args.no_speed:
        import bench_speed  # scripts/bench_speed.py, beside this file

        print("\n[6] planning speed")
        bench_speed.main(["--repeat", "1"])


if __name__ == "__main__":
    main()
