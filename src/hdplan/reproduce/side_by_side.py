"""hdplan beside OMPL on every shipped scene: one collision check, one metric, medians over seeds.

For each scene, with every hinge planned (``--joints all``: the 6-joint ``arm6`` in
all six): hdplan's A* on the classified grid (eager: the whole map known, as
OMPL's planners assume; left out where that grid cannot be held in memory, as
128^6 cells cannot) and HD-I planning lazily (it senses as it moves), each run
once (they are deterministic), and each OMPL planner of :data:`hdplan.planners.peers.PEERS`
run with seeds 1..n under the same time budget. Every path is measured the same
way: its length in the grid's cell metric (P) and in radians, and a dense MuJoCo
re-check of the motion (:func:`hdplan.planners.peers.dense_check`).
"""

from __future__ import annotations

import collections
import json
import os
import statistics
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco

from hdplan.api import plan
from hdplan.errors import InvalidOption
from hdplan.files import write_text
from hdplan.planners import peers
from hdplan.reproduce._common import NONE, TIMES, Log, _quiet, prose
from hdplan.targets import DEFAULT_RESOLUTION, SceneTarget, Target, load_target, shipped_scenes

DEFAULT_SEEDS = 10
DEFAULT_TIME_LIMIT = 0.5  # [s], each OMPL run
DEFAULT_HDPLAN_TIME_LIMIT = 20.0  # [s], each hdplan run (the no-path scene needs a bound)

# hdplan's rows: label, planner, whether it plans on the classified grid.
HDPLAN_ROWS = (("hdplan A* (classified grid)", "astar", True), ("hdplan HD-I (lazy)", "hdi", False))


def run_side_by_side(
    scenes: Sequence[str | os.PathLike[str]] | None = None,
    *,
    seeds: int = DEFAULT_SEEDS,
    time_limit: float = DEFAULT_TIME_LIMIT,
    hdplan_time_limit: float = DEFAULT_HDPLAN_TIME_LIMIT,
    resolution: int = DEFAULT_RESOLUTION,
    planners: Sequence[str] = peers.PEER_NAMES,
    cache_dir: str | os.PathLike[str] | None = None,
    log: Log = _quiet,
) -> dict[str, Any]:
    """Run the side-by-side table.

    Args:
      scenes: Scene files or shipped names; default every shipped scene.
      seeds: OMPL runs per planner, seeds 1..seeds.
      time_limit: Each OMPL run's planning budget [s].
      hdplan_time_limit: Each hdplan run's budget [s].
      resolution: l of the grid (hdplan's map; P's cell metric for all).
      planners: OMPL planners, keys of :data:`hdplan.planners.peers.PEERS`.
      cache_dir: Cache of classified grids (default ``$HDPLAN_CACHE``).
      log: Called with a line per run.

    Returns:
      A JSON-ready document: settings, and per scene its rows (medians) and runs.

    Raises:
      MissingExtra: OMPL is not installed.
    """
    peers.require_ompl()
    for name in planners:
        peers.peer(name)
    specs = [str(s) for s in scenes] if scenes else [str(p) for p in shipped_scenes()]
    t0 = time.perf_counter()
    doc: dict[str, Any] = {
        "settings": {
            "seeds": seeds,
            "time_limit": time_limit,
            "hdplan_time_limit": hdplan_time_limit,
            "resolution": resolution,
            "motion_resolution": peers.MOTION_RESOLUTION,
            "dense_step_cells": peers.DENSE_STEP_CELLS,
            "simplify": True,
            "cpus": len(os.sched_getaffinity(0)),
            "load_average": os.getloadavg()[0],
            "mujoco": mujoco.__version__,
        },
        "scenes": [],
    }
    for spec in specs:
        target = load_target(spec, resolution=resolution, cache_dir=cache_dir, joints="all")
        log(target.describe())
        rows = _hdplan_rows(target, hdplan_time_limit, cache_dir, log)
        for name in planners:
            runs = []
            for seed in range(1, seeds + 1):
                assert isinstance(target, SceneTarget)
                r = peers.plan_peer(
                    target.scene, target.q_start_rad, target.q_goal_rad, planner=name,
                    time_limit=time_limit, seed=seed, resolution=resolution,
                )  # fmt: skip
                log(f"  seed {seed:2d} {r.summary()}")
                runs.append(r.to_dict())
            rows.append(_peer_row(peers.PEERS[name].label, runs))
        doc["scenes"].append({"scene": target.name, "describe": target.describe(), "rows": rows})
    doc["total_s"] = time.perf_counter() - t0
    return doc


def _hdplan_rows(
    target: Target, time_limit: float, cache_dir: str | os.PathLike[str] | None, log: Log
) -> list[dict[str, Any]]:
    assert isinstance(target, SceneTarget)
    scene, res = target.scene, target.resolution
    columns = peers.grid_columns(
        scene, res, start_rad=target.q_start_rad, goal_rad=target.q_goal_rad
    )
    out = []
    for label, planner, eager in HDPLAN_ROWS:
        world = scene.world(res, lazy=True, cache_dir=cache_dir, progress=False)
        classify_s = None
        if eager:
            try:
                world.check_memory()
            except InvalidOption as e:  # 128^6 cells: no classified grid to plan on
                log(f"  {label}: not run ({e})")
                out.append(_not_run(label, f"not run: {world.ncells:.2g} cells"))
                continue
        if eager:  # the whole grid now (or from the cache), timed apart from planning
            t = time.perf_counter()
            world.occupancy()
            classify_s = time.perf_counter() - t
        r = plan(world, target.start, target.goal, planner=planner, eager=eager,
                 time_limit=time_limit)  # fmt: skip
        log(f"  {r.summary()}")
        extra = columns(r)
        out.append(
            {
                "planner": label,
                "whole_map": eager,
                "runs": 1,
                "successes": int(r.success),
                "statuses": {r.status.value: 1},
                "time_s": r.wall_time,
                "classify_s": classify_s,
                "cache_hit": world.cache_hit if eager else None,
                "checks": r.checks,
                "checks_simplify": None,
                "P": r.P if r.success else None,
                "P_rad": extra["P_rad"],
                "dense_free": int(bool(extra["dense_ok"])),
            }
        )
    return out


def _not_run(label: str, why: str) -> dict[str, Any]:
    """A row for an hdplan planner that could not run on this scene."""
    return {
        "planner": label, "whole_map": True, "runs": 1, "successes": 0, "statuses": {why: 1},
        "time_s": None, "classify_s": None, "cache_hit": None, "checks": None,
        "checks_simplify": None, "P": None, "P_rad": None, "dense_free": 0,
    }  # fmt: skip


def _median(values: Sequence[float]) -> float | None:
    return statistics.median(values) if values else None


def _peer_row(label: str, runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r["success"]]
    statuses = collections.Counter(f"{r['status']} ({r['ompl_status']})" for r in runs)
    return {
        "planner": label,
        "whole_map": True,
        "runs": len(runs),
        "successes": len(ok),
        "statuses": dict(statuses),
        "time_s": _median([r["wall_time"] for r in runs]),
        "classify_s": None,
        "cache_hit": None,
        "checks": _median([r["checks"] for r in runs]),
        "checks_simplify": _median([r["checks_simplify"] for r in ok]),
        "P": _median([r["P"] for r in ok]),
        "P_rad": _median([r["length_rad"] for r in ok]),
        "dense_free": sum(1 for r in ok if r["dense"]["collisions"] == 0),
        "seeds": [r["options"]["seed"] for r in runs],
    }


def _n(v: float | None, digits: int = 1) -> str:
    if v is None:
        return NONE
    if abs(v) >= 1000:
        return f"{v:,.0f}"
    return f"{v:.{digits}f}"


def side_by_side_markdown(doc: Mapping[str, Any]) -> str:
    """The table of every scene, Markdown, with the settings it was measured under."""
    s = doc["settings"]
    out = [prose("peers_settings", **s, total_s=doc["total_s"]), ""]
    head = (
        "| planner | whole map? | solved | time [s] | checks: planning | checks: simplifying "
        "| P [cells] | path [rad] | dense re-check free |"
    )
    for sc in doc["scenes"]:
        out += [f"**{sc['scene']}**: {sc['describe']}", "", head, "|---|---|" + "--:|" * 7]
        for r in sc["rows"]:
            solved = f"{r['successes']}/{r['runs']}"
            if r["successes"] < r["runs"]:
                solved += " (" + ", ".join(
                    f"{k}{f' {TIMES}{v}' if r['runs'] > 1 else ''}"
                    for k, v in r["statuses"].items()
                ) + ")"  # fmt: skip
            time_s = _n(r["time_s"], 3)
            if r["classify_s"] is not None:
                where = "from the cache" if r["cache_hit"] else "classifying"
                time_s += f" (+ {r['classify_s']:.1f} {where})"
            free = f"{r['dense_free']}/{r['successes']}" if r["successes"] else NONE
            out.append(
                f"| {r['planner']} | {'yes' if r['whole_map'] else '**no**'} | {solved} | "
                f"{time_s} | {_n(r['checks'], 0)} | {_n(r['checks_simplify'], 0)} | "
                f"{_n(r['P'])} | {_n(r['P_rad'], 2)} | {free} |"
            )
        out.append("")
    return "\n".join(out)


def write_side_by_side(doc: Mapping[str, Any], out: str | os.PathLike[str]) -> list[Path]:
    """Write ``peers.md`` and ``peers.json`` (atomically) into ``out``
    (``scripts/bench_peers.py``: ``renders/tables``)."""
    folder = Path(out)
    return [
        write_text(folder / "peers.md", side_by_side_markdown(doc)),
        write_text(folder / "peers.json", json.dumps(doc, indent=1) + "\n"),
    ]
