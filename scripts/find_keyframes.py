"""Search arm6's ``start`` and ``goal`` keyframes: poses with clearance near the old ones.

arm6's joints span +-360 deg, so a cell at the default resolution (l = 7) is 5.6 deg
per joint (2.8 deg for the elbow), several centimetres at the tool. The keyframes
written before issue #24 put the tool 20 mm from a tray's rim: their cells at l = 7
contain colliding configurations, and no sound rule may call them Free. This script
looks for a start and a goal that

(a) keep the scene's story (models/arm6/scene.xml): the tool tip is down in the left
    tray at the start and in the right tray at the goal (over the tray's floor, below
    ``--tool-z``), and the straight joint-space line between them collides, with the
    first three joints planned (the wrist held at the start's pose) and with all six;
(b) certify as Free at resolution ``-l`` (default 7) with the certify rule of
    :mod:`hdplan.mujoco.certify` at the default refinement depth, with three and with
    six planning joints (docs/certified.md); with three, the goal is the goal's first
    three joints and the start's wrist, as ``hdplan plan arm6`` plans it;
(c) stay close to the old poses (``OLD_DEG``): whole degrees, the closest found by a
    seeded random search with a growing spread (the distance is the Euclidean norm in
    degrees). Every cell is searched with a clearance margin (``--clearance``, 5 mm),
    so that it certifies with room to spare; the pair found is checked again as the
    CLI plans it (margin 0), and by 2,000 plain samples inside each cell.

It prints the poses and the ``<key>`` lines to put in the scene file by hand; it
writes nothing. Seed 0 gives the shipped keyframes (distance 6.9 deg from the old):
start (18, -74, 109, -130, -89, -1), goal (-36, -62, 99, -150, -70, -104) deg.

    python scripts/find_keyframes.py                 # seed 0, l = 7, ~20 s
    python scripts/find_keyframes.py --seed 1 --samples 4000
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from hdplan.mujoco.cellmode import default_certify_depth
from hdplan.mujoco.scene import Scene

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "models" / "arm6" / "scene.xml"
RealArray = npt.NDArray[np.float64]

#: The trays of models/arm6/scene.xml: centre (x, y) [m] and the floor's half size.
TRAYS = {"start": (0.55, 0.3), "goal": (0.55, -0.3)}
TRAY_HALF = (0.12, 0.10)
#: The keyframes of before issue #24 [deg], which the search starts from.
OLD_DEG = {"start": (18, -70, 110, -130, -90, 0), "goal": (-37, -57, 98, -149, -70, -105)}
#: The spreads tried, one after the other [deg] (one standard deviation per joint).
SPREADS = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 11.0, 15.0, 20.0)


def line_collides(scene: Scene, a: RealArray, b: RealArray, n: int = 400) -> bool:
    """Whether the straight joint-space line from a to b collides (n + 1 samples)."""
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return bool(scene.in_collision_many(a * (1 - t) + b * t).any())


def certified_free(scene: Scene, q: RealArray, resolution: int) -> npt.NDArray[np.bool_]:
    """(n,) whether each configuration's cell at the resolution is certified Free."""
    grid = scene.grid(resolution)
    cells = [grid.cell(x) for x in q]
    depth = default_certify_depth(scene.ndim)
    centre, obs = scene.certifier().classify(grid.centres(cells), grid.cell_size / 2, depth=depth)
    return ~obs & ~centre


def tool_tips(model: mujoco.MjModel, q: RealArray) -> RealArray:
    """(n, 3) the tool tip's position [m] at each full configuration (n, 6) [rad]."""
    data = mujoco.MjData(model)
    site = model.site("tool_tip").id
    out = np.empty((len(q), 3))
    for i, x in enumerate(q):
        data.qpos[:] = x
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[site]
    return out


def in_tray(tips: RealArray, which: str, top: float) -> npt.NDArray[np.bool_]:
    cx, cy = TRAYS[which]
    return (
        (np.abs(tips[:, 0] - cx) < TRAY_HALF[0])
        & (np.abs(tips[:, 1] - cy) < TRAY_HALF[1])
        & (tips[:, 2] < top)
    )


def three_joint_scene(model: mujoco.MjModel, start: RealArray, margin: float) -> Scene:
    """arm6 with its first three joints planned and the wrist held at ``start``'s."""
    m = copy.copy(model)
    m.key_qpos[m.key("start").id] = start
    return Scene(m, name="arm6", path=SCENE, margin=margin)


def candidates(
    rng: np.random.Generator, old: RealArray, spread: float, n: int, model: mujoco.MjModel
) -> RealArray:
    """(n, 6) whole-degree perturbations of ``old`` [rad], in the joints' ranges."""
    deg = np.round(np.degrees(old) + rng.normal(0.0, spread, size=(n, len(old))))
    lo = np.degrees(model.jnt_range[:6, 0])
    hi = np.degrees(model.jnt_range[:6, 1])
    return np.radians(np.clip(deg, np.ceil(lo), np.floor(hi)))


def search(args: argparse.Namespace) -> tuple[RealArray, RealArray] | None:
    rng = np.random.default_rng(args.seed)
    # Searched with a clearance margin, so that the cells certify with room to spare;
    # the pair found is checked again at margin 0 (the CLI's default) in main().
    scene6 = Scene.from_file(SCENE, joints="all", margin=args.clearance)
    model = scene6.model
    old = {k: np.radians(np.array(v, dtype=np.float64)) for k, v in OLD_DEG.items()}
    res = args.resolution
    for spread in SPREADS:
        t0 = time.perf_counter()
        found: dict[str, RealArray] = {}
        for which in ("start", "goal"):
            q = np.concatenate([old[which][None], candidates(rng, old[which], spread,
                                                             args.samples, model)])  # fmt: skip
            q = q[in_tray(tool_tips(model, q), which, args.tool_z)]
            q = q[~scene6.in_collision_many(q)]
            q = q[certified_free(scene6, q, res)] if len(q) else q
            dist = np.linalg.norm(np.degrees(q - old[which]), axis=1)
            found[which] = q[np.argsort(dist, kind="stable")]
        print(f"spread {spread:4.1f} deg: {len(found['start'])} starts, {len(found['goal'])} "
              f"goals certify with six joints ({time.perf_counter() - t0:.1f} s)")  # fmt: skip
        best = None
        for s in found["start"][: args.keep]:
            scene3 = three_joint_scene(model, s, args.clearance)
            if not certified_free(scene3, s[None, :3], res)[0]:
                continue
            goals = found["goal"][: args.keep]
            if not len(goals):
                break
            ok3 = certified_free(scene3, goals[:, :3], res) & ~scene3.in_collision_many(
                goals[:, :3]
            )
            for g in goals[ok3]:
                if not (line_collides(scene6, s, g) and line_collides(scene3, s[:3], g[:3])):
                    continue
                moved = np.concatenate([s - old["start"], g - old["goal"]])
                cost = float(np.linalg.norm(np.degrees(moved)))
                if best is None or cost < best[0]:
                    best = (cost, s, g)
                break  # the goals are sorted by distance: the first that fits is this start's
        if best is not None:
            print(f"found at spread {spread} deg: distance {best[0]:.1f} deg from the old pair")
            return best[1], best[2]
    return None


def verify(start: RealArray, goal: RealArray, resolution: int, samples: int = 2000) -> bool:
    """The pair checked as the CLI plans it (margin 0), and by plain sampling in the cells."""
    model = Scene.from_file(SCENE, joints="all").model
    ok = True
    for label, scene, s, g in (
        ("six joints", Scene(copy.copy(model), name="arm6", path=SCENE, joints="all"), start, goal),
        ("three joints", three_joint_scene(model, start, 0.0), start[:3], goal[:3]),
    ):
        cert = certified_free(scene, np.stack([s, g]), resolution)
        grid = scene.grid(resolution)
        rng = np.random.default_rng(0)
        hits = []
        for q in (s, g):
            inside = grid.centre(grid.cell(q)) + rng.uniform(-1, 1, (samples, len(q))) * (
                grid.cell_size / 2
            )
            hits.append(int(scene.in_collision_many(inside).sum()))
        line = line_collides(scene, s, g)
        print(f"{label}: certified Free (start, goal) {tuple(bool(x) for x in cert)}, "
              f"colliding samples in the cells {tuple(hits)} of {samples} each, "
              f"straight line collides {line}")  # fmt: skip
        ok = ok and bool(cert.all()) and not any(hits) and line
    return ok


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=int, default=2000, help="candidates per pose and spread")
    p.add_argument("-l", "--resolution", type=int, default=7)
    p.add_argument("--keep", type=int, default=60, help="closest candidates paired per pose")
    p.add_argument(
        "--clearance",
        type=float,
        default=0.005,
        help="[m] margin the cells must certify with (default 5 mm)",
    )
    p.add_argument("--tool-z", type=float, default=0.2, help="[m] the tool tip below this")
    args = p.parse_args()
    out = search(args)
    if out is None:
        print("nothing found: raise --samples or --tool-z", file=sys.stderr)
        return 1
    start, goal = out
    if not verify(start, goal, args.resolution):
        print("the pair found fails at margin 0", file=sys.stderr)
        return 1
    for name, q in (("start", start), ("goal", goal)):
        deg = ", ".join(f"{x:.0f}" for x in np.degrees(q))
        print(f"{name}: ({deg}) deg")
    print("<!-- Degrees: start ({}), goal ({}). -->".format(
        ", ".join(f"{x:.0f}" for x in np.degrees(start)),
        ", ".join(f"{x:.0f}" for x in np.degrees(goal))))  # fmt: skip
    for name, q in (("start", start), ("goal", goal)):
        print(f'<key name="{name}" qpos="{" ".join(f"{x:.6g}" for x in q)}"/>')
    return 0


if __name__ == "__main__":
    sys.exit(main())
