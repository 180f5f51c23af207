"""Certified cells before and after the pair rule and refinement: shares and cost.

For each case (the default scene, arm6 with 3 and with 6 joints, the Menagerie-style
7-joint arm of tests/menagerie.py with its wrist held and with all 7 joints) and each
resolution l, on a seeded subset of cells:

- centre-Free cells (the centre check, ``Scene.in_collision_many``);
- sampled-free cells: centre-Free cells of a seeded subset in which 16 configurations
  drawn uniformly inside the cell are all collision free (a cell's truth, as far as
  16 samples tell);
- the certified-Free share of both, by the rule BEFORE (``--before``: the mujoco/certify.py
  of the main branch, loaded beside this one: every geom pair charged both geoms'
  whole motion, no refinement) and AFTER (the pair rule, at depth 0 and at the
  default refinement depth);
- the cost: seconds per cell against the centre check's on the same cells, and the
  extra checks refinement made (children classified per cell).

First (``--hdi-only``: only) the cost that users wait for: lazy HD-I on the default
scene at its default resolution (``hdplan plan`` vs ``hdplan plan --cells certified``),
per check, certified (compiled and the Python passes, at the default refinement depth
and at depth 0) against centre, in one process, each the fastest of ``--repeats``
runs taken in turns. "per check" divides by the planner's checks (the cells it
sensed); "per certificate" by those plus refinement's children (``extra_checks``).
Then where the certificates go: the cells HD-I sensed at the default depth, each
classified alone, by what decides it (Free at depth 0, a colliding centre, Free or
Obs after refinement), with the certificates the compiled passes computed for each.

    nice -n 10 python scripts/bench_certify.py                 # l = 5..8, ~10 min on 2 cores
    python scripts/bench_certify.py --resolutions 5,6 --cells 500
    nice -n 10 python scripts/bench_certify.py --hdi-only      # the HD-I figure, ~1 min
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from hdplan.api import plan
from hdplan.batching import BATCH_SIZE, BATCH_THRESHOLD
from hdplan.mujoco.cellmode import default_certify_depth
from hdplan.mujoco.scene import Scene
from hdplan.targets import DEFAULT_RESOLUTION, default_scene, load_target

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))
import menagerie  # noqa: E402  (the test fixtures: nothing downloaded)


def load_before(path: Path) -> ModuleType | None:
    """The certify module of another checkout (the rule before), or None."""
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location("certify_before", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def timed(f: Any, *args: Any, **kw: Any) -> tuple[Any, float]:
    t = time.perf_counter()
    out = f(*args, **kw)
    return out, time.perf_counter() - t


def case(
    name: str, scene: Scene, res: int, ncells: int, nprobe: int, before: ModuleType | None,
    rng: np.random.Generator,
) -> dict[str, Any]:  # fmt: skip
    cells = rng.integers(0, 1 << res, size=(ncells, scene.ndim))
    q, half = scene.configs(cells, res), scene.cell_size(res) / 2
    scene.in_collision_many(q[:200])  # warm: the batch is made
    centre, t_centre = timed(scene.in_collision_many, q)
    certifier = scene.certifier()
    certifier.classify(q[:200], half)
    depth = default_certify_depth(scene.ndim)
    (_, after0), t_after0 = timed(certifier.classify, q, half, depth=0)
    extra0 = certifier.extra_checks
    (_, after), t_after = timed(certifier.classify, q, half, depth=depth)
    extra = certifier.extra_checks - extra0
    old = None
    t_old = float("nan")
    if before is not None:
        cb = before.Certifier(scene, batch_size=BATCH_SIZE, batch_threshold=BATCH_THRESHOLD)
        cb.classify(q[:200], half)
        (_, old), t_old = timed(cb.classify, q, half)
    free = np.flatnonzero(~centre)
    probe = free if len(free) <= nprobe else rng.choice(free, nprobe, replace=False)
    u = rng.uniform(-1.0, 1.0, size=(len(probe), 16, scene.ndim))
    s = (q[probe][:, None, :] + u * half).reshape(-1, scene.ndim)
    sampled = probe[~scene.in_collision_many(s).reshape(-1, 16).any(axis=1)]

    def share(obs: Any, among: Any) -> float:
        return float((~obs[among]).mean()) if obs is not None and len(among) else float("nan")

    return {
        "case": name, "l": res, "cells": ncells, "depth": depth,
        "centre_free": len(free), "sampled_free": len(sampled),
        "probed": len(probe),
        "before_of_centre": share(old, free), "before_of_sampled": share(old, sampled),
        "after0_of_centre": share(after0, free), "after0_of_sampled": share(after0, sampled),
        "after_of_centre": share(after, free), "after_of_sampled": share(after, sampled),
        "cost_before": t_old / t_centre, "cost_after0": t_after0 / t_centre,
        "cost_after": t_after / t_centre, "extra_per_cell": extra / ncells,
        "centre_us": 1e6 * t_centre / ncells,
    }  # fmt: skip


def hdi_run(cells: str, depth: int | None, compiled: bool) -> dict[str, Any]:
    """One lazy HD-I plan on the default scene: seconds, checks, extra checks, result."""
    extra = {} if cells == "centre" else {"certify_depth": depth}
    target = load_target(default_scene(), resolution=DEFAULT_RESOLUTION, cells=cells, **extra)
    world = target.world
    if cells == "certified":
        world.scene.certifier().compiled = compiled
    t = time.perf_counter()
    r = plan(world, target.start, target.goal, planner="hdi")
    s = time.perf_counter() - t
    return {"s": s, "checks": world.checks, "extra": world.extra_checks,
            "result": (r.status.value, len(r.path), r.checks)}  # fmt: skip


def hdi_breakdown(depth: int) -> None:
    """The cells lazy HD-I senses at ``depth``, by what decides each, and the
    certificates the compiled certificate computes for them (module doc)."""
    from bench_refinement_rules import sensed_cells  # this folder's (sys.path[0])

    target = load_target(default_scene(), resolution=DEFAULT_RESOLUTION, cells="certified",
                         certify_depth=depth)  # fmt: skip
    certifier = target.world.scene.certifier()
    cells = sensed_cells(target)
    hw = target.grid.cell_size / 2
    kinds: dict[str, list[int]] = {}
    for q in cells:
        centre, cert0 = certifier.classify(q[None], hw, depth=0)
        before = certifier.computed
        _, cert = certifier.classify(q[None], hw, depth=depth)
        after = "Free after refinement" if not cert[0] else "Obs after refinement"
        kind = "centre collides" if centre[0] else "Free at depth 0" if not cert0[0] else after
        kinds.setdefault(kind, []).append(certifier.computed - before)
    total = sum(sum(v) for v in kinds.values())
    print(
        f"  the {sum(len(v) for v in kinds.values()):,} cells sensed at K={depth}, "
        f"{total:,} certificates computed:"
    )
    for kind, spent in sorted(kinds.items()):
        print(
            f"    {kind:<22} {len(spent):>6,} cells  {sum(spent):>7,} certificates "
            f"({sum(spent) / len(spent):5.1f} a cell)"
        )


def lazy_hdi(repeats: int) -> None:
    """Per-check cost of lazy HD-I, certified against centre (module doc)."""
    k = default_certify_depth(3)
    runs = {
        "centre": ("centre", None, True),
        f"certified K={k}": ("certified", k, True),
        f"certified K={k}, Python passes": ("certified", k, False),
        "certified K=0": ("certified", 0, True),
        "certified K=0, Python passes": ("certified", 0, False),
    }
    for args in runs.values():
        hdi_run(*args)  # warm: kernels loaded, checkers made
    best: dict[str, dict[str, Any]] = {}
    for _ in range(repeats):
        for name, args in runs.items():
            r = hdi_run(*args)
            if name not in best or r["s"] < best[name]["s"]:
                best[name] = r
            assert r["result"] == best[name]["result"]  # the same plan every time
    base = best["centre"]["s"] / best["centre"]["checks"]
    print(f"lazy HD-I, default scene, l = {DEFAULT_RESOLUTION}, fastest of {repeats}: "
          "time per check and per certificate, and the ratio to centre's per check")  # fmt: skip
    for name, r in best.items():
        per = r["s"] / r["checks"]
        per_cert = r["s"] / (r["checks"] + r["extra"])
        print(f"  {name:<32} {r['s']:7.3f} s  {r['checks']:>6} checks + {r['extra']:>6} extra  "
              f"{1e6 * per:8.1f} us/check ({per / base:5.2f}x)  "
              f"{1e6 * per_cert:6.1f} us/certificate ({per_cert / base:5.2f}x)",
              flush=True)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--resolutions", default="5,6,7,8", help="comma-separated l (default 5..8)")
    p.add_argument("--cells", type=int, default=3000, help="cells per case and l (3 joints)")
    p.add_argument("--cells-high", type=int, default=1000, help="cells per case, 6-7 joints")
    p.add_argument("--probe", type=int, default=1500, help="centre-Free cells sampled 16 times")
    here = Path(__file__).resolve().parents[1] / "src/hdplan/mujoco/certify.py"
    p.add_argument("--before", type=Path, default=here,
                   help="certify.py of the rule before (default: this checkout's)")  # fmt: skip
    p.add_argument("--skip", default="", help="cases to leave out, comma-separated")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repeats", type=int, default=5, help="HD-I runs of each kind")
    p.add_argument("--hdi-only", action="store_true", help="only the lazy HD-I figure")
    args = p.parse_args(argv)
    lazy_hdi(args.repeats)
    hdi_breakdown(default_certify_depth(3))
    if args.hdi_only:
        return 0
    before = load_before(args.before)
    if before is None:
        print(f"no rule before: {args.before} not found; its columns are nan")
    folder = Path(tempfile.mkdtemp(prefix="bench_certify-"))
    panda = menagerie.panda_scene(folder / "panda")
    cases = [
        ("scene", REPO / "models" / "hd_arm" / "scene.xml", None),
        ("arm6-3", REPO / "models" / "arm6" / "scene.xml", None),
        ("arm6-6", REPO / "models" / "arm6" / "scene.xml", "all"),
        ("panda7-3", panda, None),
        ("panda7-7", panda, "all"),
    ]
    skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    rng = np.random.default_rng(args.seed)
    print(
        "certified-Free share of centre-Free | of sampled-free cells, before -> after "
        "(depth 0; default depth K); cost = s per cell / centre's; extra = refinement's "
        "checks per cell"
    )
    print(f"{'case':<9} {'l':>2} {'K':>1} {'centre':>6} {'sampled':>7} "
          f"{'of centre: before  d0  K':>25} {'of sampled: before  d0  K':>27} "
          f"{'cost: before  d0   K':>21} {'extra':>6}")  # fmt: skip
    for name, path, joints in cases:
        if name in skip:
            continue
        scene = Scene.from_file(path, joints=joints)
        n = args.cells if scene.ndim <= 3 else args.cells_high
        for res in (int(x) for x in args.resolutions.split(",")):
            r = case(name, scene, res, n, args.probe, before, rng)
            print(f"{name:<9} {res:>2} {r['depth']:>1} {r['centre_free']:>6} "
                  f"{r['sampled_free']:>7} "
                  f"{100 * r['before_of_centre']:>13.1f}% {100 * r['after0_of_centre']:>4.0f}% "
                  f"{100 * r['after_of_centre']:>4.0f}% "
                  f"{100 * r['before_of_sampled']:>15.1f}% {100 * r['after0_of_sampled']:>4.0f}% "
                  f"{100 * r['after_of_sampled']:>4.0f}% "
                  f"{r['cost_before']:>11.1f}x {r['cost_after0']:>4.1f}x {r['cost_after']:>4.1f}x "
                  f"{r['extra_per_cell']:>6.1f}", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
