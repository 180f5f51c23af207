"""Plan a scene with HD-I and write its video, strip, C-space view, JSON and table.

    python scripts/run_scene.py                      # the default scene
    python scripts/run_scene.py scene_mesh           # a shipped scene by name
    python scripts/run_scene.py my_robot/scene.xml   # your own MJCF scene
    python scripts/run_scene.py arm6 --joints all -l 6 --refine   # all six joints

Outputs go to renders/<scene>/ (or --out); git ignores renders/scene/, the default
scene's folder. The README's pictures and videos are in renders/gallery/, made by

    python scripts/run_scene.py --out renders/gallery
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdplan.cli.job import run_scene
from hdplan.errors import HdplanError
from hdplan.targets import DEFAULT_RESOLUTION, resolve, scene_name

#: The folder of a scene's outputs without --out: renders/<scene name>/.
RENDERS = Path("renders")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("scene", nargs="?", help="MJCF scene or shipped scene name (default: scene)")
    p.add_argument("--out", help="output folder (default renders/<scene>/)")
    p.add_argument("--resolution", "-l", type=int, default=DEFAULT_RESOLUTION,
                   help=f"2^l cells per joint (default {DEFAULT_RESOLUTION})")  # fmt: skip
    p.add_argument("--joints", help="planning joints, comma-separated, or 'all' "
                   "(default: the first three hinges)")  # fmt: skip
    p.add_argument("--hold", help="keyframe that holds the other joints (default start)")
    p.add_argument("--refine", action="store_true",
                   help="also report and replay HD-I's learned path (P_refined)")  # fmt: skip
    p.add_argument("--no-compare", action="store_true", help="skip the BF/A* comparison")
    p.add_argument("--gl", choices=("egl", "osmesa"), help="OpenGL back end (default auto)")
    args = p.parse_args()
    try:
        out = args.out if args.out is not None else RENDERS / scene_name(resolve(args.scene))
        files = run_scene(
            args.scene,
            out_dir=out,
            resolution=args.resolution,
            compare=not args.no_compare,
            gl=args.gl,
            log=print,
            joints=None if args.joints is None else [j.strip() for j in args.joints.split(",")],
            hold=args.hold,
            refine=args.refine,
        )
    except HdplanError as e:
        print(f"run_scene: error: {e}", file=sys.stderr)
        return 2
    for f in files:
        print(f"wrote {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
