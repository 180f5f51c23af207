"""The simulated execution of HD-I's path on the three reference scenes (docs/simulation.md).

For each scene: the trajectory's duration, the tracking error (max, rms), the largest
joint speed as a share of the limit, the largest actuator force as a share of its
limit (n/a where the model has none), the planning path length P against the
shortcut's length (both in cells), and the wall time of the simulation (shortcut,
timing and mj_step), against the planning time measured in the same process.

    python scripts/bench_simulate.py                 # scene, scene_mesh, arm6 (all joints)
    python scripts/bench_simulate.py -l 6 --vmax 120 --cells centre
"""

from __future__ import annotations

import argparse
import time

from hdplan.api import plan
from hdplan.motion.simulate import simulate
from hdplan.targets import load_target

SCENES = (("scene", None), ("scene_mesh", None), ("arm6", "all"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-l", "--resolution", type=int, default=7)
    ap.add_argument("--vmax", type=float, default=90.0, help="[deg/s]")
    ap.add_argument("--amax", type=float, default=180.0, help="[deg/s^2]")
    ap.add_argument("--show", choices=("path", "motion"), default="path")
    ap.add_argument(
        "--cells",
        choices=("centre", "certified"),
        default="certified",
        help="certified (default): motions between Free cells are collision free; "
        "centre: the path may graze obstacles between cells (status contact)",
    )
    args = ap.parse_args()
    head = (
        f"{'scene':<11} {'status':<8} {'T [s]':>7} {'err max':>8} {'err rms':>8} "
        f"{'v/vmax':>7} {'F/Fmax':>7} {'P':>7} {'P_sc':>7} {'wp':>4} {'plan s':>7} "
        f"{'sim s':>7} {'sim/T':>6} {'unsafe':>6}"
    )
    print(f"HD-I, l = {args.resolution}, vmax {args.vmax:g} deg/s, amax {args.amax:g} "
          f"deg/s^2, --show {args.show}, {args.cells} cells")  # fmt: skip
    print(head)
    for name, joints in SCENES:
        target = load_target(name, resolution=args.resolution, joints=joints, cells=args.cells)
        t0 = time.perf_counter()
        result = plan(target.world, target.start, target.goal, planner="hdi")
        t_plan = time.perf_counter() - t0
        t0 = time.perf_counter()
        sim = simulate(target, result, show=args.show, vmax_deg_s=args.vmax,
                       amax_deg_s2=args.amax)  # fmt: skip
        t_sim = time.perf_counter() - t0
        i = sim.info
        force = "n/a" if i["max_force_ratio"] is None else f"{i['max_force_ratio']:.3f}"
        print(
            f"{name:<11} {i['status']:<8} {i['duration_s']:7.2f} "
            f"{i['max_tracking_error_deg']:8.4f} {i['rms_tracking_error_deg']:8.4f} "
            f"{i['max_speed_ratio']:7.4f} {force:>7} {result.P:7.1f} "
            f"{i['trajectory_length_cells']:7.1f} {i['waypoints']:4d} {t_plan:7.2f} "
            f"{t_sim:7.2f} {t_sim / i['duration_s']:6.3f} {i['unsafe_segments']:6d}"
        )


if __name__ == "__main__":
    main()
