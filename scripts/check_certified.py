"""Certified cells, checked by sampling: soundness, conservativeness, cost.

The rule checked is the current one (``hdplan.mujoco.cellmode.RULE``): each geom pair
held apart by the bound on their relative motion (only the planned joints between
them count), and a cell that fails split into its 2^m children down to the default
refinement depth (``default_certify_depth(m)``; ``--depth`` for another), Free iff
every leaf certifies; the compiled certificate (``Certifier.compiled``), as the
planners run it. For each shipped scene and resolution l it classifies cells in both
modes (the whole grid at l=5, a seeded random sample of cells above), then

- samples configurations inside certified-Free cells (uniformly, and a quarter at
  the cells' corners) and counts those that collide (the claim: none);
- plans with HD-I on certified cells where start and goal are certified Free, and
  samples the straight motions between consecutive path cells (none may collide);
- reports the conservativeness: the share of centre-Free cells that certified calls
  Obs, and the part of it that is real (a collision found by sampling inside the
  cell, so the cell is not whole-cell Free in truth);
- times both modes on the same cells (ratio: certified, refinement included, to the
  centre check ``Scene.in_collision_many``), and counts refinement's extra checks.

Collisions are checked with Scene.in_collision_many: MuJoCo's mj_kinematics +
mj_collision on the scene's model, the centre-mode check (tests/test_mujoco_world.py
pins it to a plain MuJoCo loop).

    nice -n 10 python scripts/check_certified.py   # every scene, l = 5..8
    python scripts/check_certified.py --json renders/certified/check.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hdplan.api import plan
from hdplan.errors import InvalidProblem
from hdplan.files import write_text
from hdplan.mujoco.cellmode import RULE, check_certify_depth
from hdplan.mujoco.scene import Scene
from hdplan.targets import load_target, shipped_scenes


def inside(rng: np.random.Generator, centres: np.ndarray, half: np.ndarray, n: int) -> np.ndarray:
    pick = centres[rng.integers(0, len(centres), size=n)]
    u = rng.uniform(-1.0, 1.0, size=pick.shape)
    u[: n // 4] = np.sign(u[: n // 4])
    return np.asarray(pick + u * half)


def check_grid(
    scene: Scene, resolution: int, rng: np.random.Generator, ncells: int, nsamples: int,
    depth: int,
) -> dict[str, Any]:  # fmt: skip
    side = 1 << resolution
    total = side**scene.ndim
    if total <= ncells:
        cells = np.indices((side,) * scene.ndim).reshape(scene.ndim, -1).T
    else:
        cells = rng.integers(0, side, size=(ncells, scene.ndim))
    q = scene.configs(cells, resolution)
    half = scene.cell_size(resolution) / 2
    certifier = scene.certifier()
    certifier.classify(q[:100], half, depth=depth)  # warm: kernel and batches made
    scene.in_collision_many(q[:100])
    t0 = time.perf_counter()
    centre_again = scene.in_collision_many(q)
    t1 = time.perf_counter()
    extra = certifier.extra_checks
    centre, cert = certifier.classify(q, half, depth=depth)
    t2 = time.perf_counter()
    extra = certifier.extra_checks - extra
    assert (centre == centre_again).all()
    free = q[~cert]
    samples = inside(rng, free, half, nsamples) if len(free) else np.empty((0, scene.ndim))
    hits = int(scene.in_collision_many(samples).sum()) if len(samples) else 0
    # how much of the conservativeness is real: sample inside the cells certified drops
    dropped = np.flatnonzero(cert & ~centre)
    probe = dropped if len(dropped) <= 20_000 else rng.choice(dropped, 20_000, replace=False)
    per = 8
    qs = q[np.repeat(probe, per)] + rng.uniform(-1, 1, size=(len(probe) * per, scene.ndim)) * half
    mixed = scene.in_collision_many(qs).reshape(-1, per).any(axis=1) if len(probe) else np.array([])
    centre_free = int((~centre).sum())
    return {
        "cells": len(cells),
        "depth": depth,
        "extra_checks": extra,
        "whole_grid": total <= ncells,
        "centre_free": centre_free,
        "certified_free": int((~cert).sum()),
        "conservative": float(len(dropped) / centre_free) if centre_free else 0.0,
        "conservative_real_at_least": float(mixed.mean() * len(dropped) / centre_free)
        if centre_free and len(probe)
        else 0.0,
        "samples": len(samples),
        "collisions": hits,
        "probe_samples": len(qs),
        "centre_s": t1 - t0,
        "certified_s": t2 - t1,
    }


def check_path(
    path: Path, resolution: int, per_step: int, time_limit: float
) -> dict[str, Any] | None:
    try:
        target = load_target(path, resolution=resolution, cells="certified")
    except InvalidProblem:
        return None  # start or goal not certified Free at this resolution
    result = plan(target.world, target.start, target.goal, planner="hdi", time_limit=time_limit)
    if not result.success or target.scene is None:
        return {"success": False, "status": result.status.value, "samples": 0, "collisions": 0}
    q = np.asarray(target.path_q_rad(result.path))
    t = np.linspace(0.0, 1.0, per_step + 1)[:, None, None]
    seg = (q[:-1] * (1 - t) + q[1:] * t).reshape(-1, q.shape[1])
    hits = int(target.scene.in_collision_many(seg).sum())
    return {"success": True, "cells": len(q), "samples": len(seg), "collisions": hits}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--resolutions", default="5,6,7,8", help="comma-separated l (default 5..8)")
    p.add_argument("--cells", type=int, default=100_000, help="cells classified per grid")
    p.add_argument("--samples", type=int, default=65_000, help="samples per grid")
    p.add_argument("--path-resolutions", default="5,7", help="l at which paths are planned")
    p.add_argument("--per-step", type=int, default=64, help="samples per path step")
    p.add_argument("--time-limit", type=float, default=20.0, help="per plan [s]")
    p.add_argument("--depth", type=int, help="refinement depth (default: the default's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", help="also write the figures as JSON")
    args = p.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    grids: dict[str, Any] = {}
    paths: dict[str, Any] = {}
    report: dict[str, Any] = {"rule": RULE, "grids": grids, "paths": paths}
    total_samples = total_hits = 0
    t_centre = t_cert = 0.0
    print(f"{'scene':<18} {'l':>2} {'K':>1} {'cells':>8} {'centre Free':>11} {'cert Free':>9} "
          f"{'conserv.':>8} {'real >=':>7} {'samples':>8} {'coll.':>5} {'cost':>5} "
          f"{'extra':>7}")  # fmt: skip
    for path in shipped_scenes():
        scene = Scene.from_file(path)
        name = f"{path.parent.name}/{path.stem}"  # hd_arm/scene and arm6/scene both exist
        depth = check_certify_depth(args.depth, scene.ndim)
        for res in (int(x) for x in args.resolutions.split(",")):
            g = check_grid(scene, res, rng, args.cells, args.samples, depth)
            grids[f"{name}/l{res}"] = g
            total_samples += int(g["samples"])
            total_hits += int(g["collisions"])
            t_centre += float(g["centre_s"])
            t_cert += float(g["certified_s"])
            ratio = float(g["certified_s"]) / float(g["centre_s"])
            print(f"{name:<18} {res:>2} {depth:>1} {g['cells']:>8} {g['centre_free']:>11} "
                  f"{g['certified_free']:>9} {100 * g['conservative']:>7.1f}% "
                  f"{100 * g['conservative_real_at_least']:>6.1f}% {g['samples']:>8} "
                  f"{g['collisions']:>5} {ratio:>4.1f}x {g['extra_checks']:>7}",
                  flush=True)  # fmt: skip
        for res in (int(x) for x in args.path_resolutions.split(",")):
            r = check_path(path, res, args.per_step, args.time_limit)
            paths[f"{name}/l{res}"] = r
            if r is None:
                print(f"{name:<18} {res:>2} path: start or goal not certified Free")
                continue
            total_samples += int(r["samples"])
            total_hits += int(r["collisions"])
            status = f"{r['cells']} cells" if r["success"] else r["status"]
            print(f"{name:<18} {res:>2} path (HD-I, certified): {status}, "
                  f"{r['samples']} samples on its motions, {r['collisions']} collide")  # fmt: skip
    report["total_samples"] = total_samples
    report["total_collisions"] = total_hits
    report["cost_ratio"] = t_cert / t_centre
    print(f"total: {total_samples} sampled configurations, {total_hits} collide; certified "
          f"classification took {t_cert / t_centre:.2f}x the centre classification "
          f"({t_cert:.1f} s vs {t_centre:.1f} s, same cells, refinement included)")  # fmt: skip
    if args.json:
        print(f"wrote {write_text(args.json, json.dumps(report, indent=1) + chr(10))}")
    return 0 if total_hits == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
