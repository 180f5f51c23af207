"""One run of a sweep, on a worker: the target loaded once per worker process, a fresh
world for each run, and the row it gives (docs/sweeps.md).
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hdplan import maps
from hdplan.api import plan
from hdplan.planners import PLANNERS, peers
from hdplan.planners.backtrack import backtracking
from hdplan.sweeps.problems import SceneSettings
from hdplan.sweeps.rows import ROW_FORMAT
from hdplan.sweeps.tasks import Task, is_peer, label_of
from hdplan.world import ArrayWorld, World

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene
    from hdplan.result import PlanResult


# ---------------------------------------------------------------------------------
# One run, on a worker
# ---------------------------------------------------------------------------------

# Per worker process: target hash -> the loaded map (bool array) or Scene; eager
# scene worlds by (hash, cache_dir). Kept small: a sweep visits targets in order.
_LOADED: dict[str, Any] = {}
_MAX_LOADED = 8


def _loaded(task: Task) -> Any:
    got = _LOADED.get(task.target_hash)
    if got is None:
        if task.kind == "map":
            got = maps.load(task.target)
        else:
            # Local: hdplan.mujoco.scene imports mujoco, which reads MUJOCO_GL once.
            from hdplan.mujoco.scene import Scene

            s = task.scene or SceneSettings()
            got = Scene.from_file(
                task.target,
                joints=list(s.joints) if s.joints else None,
                hold=s.hold,
                margin=s.margin,
            )
        while len(_LOADED) >= _MAX_LOADED:
            _LOADED.pop(next(iter(_LOADED)))
        _LOADED[task.target_hash] = got
    return got


def versions() -> dict[str, str]:
    """Versions of hdplan and what decides its numbers (a copy; looked up once)."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0]}
    for dist in ("hdplan", "mujoco", "numpy"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"local-{os.getpid()}"


def run_task(task: Task) -> dict[str, Any]:
    """Run one task and return its row. A planner error becomes status "error"."""
    t0 = time.perf_counter()
    row = task_row(task)
    try:
        obj = _loaded(task)
        row.update(_run_peer(task, obj) if is_peer(task.planner) else _run_planner(task, obj))
    except Exception as exc:  # a run that fails is a row to redo, not a lost sweep
        row.update(
            status="error", error=f"{type(exc).__name__}: {exc}", time=time.perf_counter() - t0
        )
    row["worker"] = _worker_name()
    row["versions"] = versions()
    return row


def _run_planner(task: Task, loaded: Any) -> dict[str, Any]:
    """One run of a registry planner on a fresh world of the loaded map or scene."""
    world: World
    if task.kind == "map":
        world = ArrayWorld(loaded)
    else:
        assert task.resolution is not None
        world = loaded.world(task.resolution, lazy=not task.eager, cache_dir=task.cache_dir)
    r = plan(
        world,
        task.problem.start,
        task.problem.goal,
        planner=task.planner,
        corner_cutting=task.corner_cutting,
        eager=task.eager,
        max_expansions=task.max_expansions,
        time_limit=task.time_limit,
        check_endpoints=False,
        **task.options,
    )
    row = {
        **r.metrics(),
        "expansions": r.expansions,
        "time": r.wall_time,
        "options": dict(r.options),
    }
    if PLANNERS[task.planner].sensor_based and r.motion:
        circular = tuple(bool(p) for p in getattr(world, "periodic", ()))
        periods = tuple(n if c else 0 for n, c in zip(r.shape, circular, strict=False))
        row.update(backtracking(r.motion, r.goal, periods if any(periods) else ()).row())
    if task.kind == "scene":
        row["between_cells"] = _between_cells(task, loaded, world, r)
    return row


def _between_cells(task: Task, scene: Scene, world: World, result: PlanResult) -> dict[str, Any]:
    """What :func:`hdplan.mujoco.between.check_between` finds on the run's path and
    motion, as ``between_cells`` of ``hdplan plan --json`` has it: from the exact
    keyframe configurations of a keyframe problem, else from the start and goal
    cells' centres (what the sweep planned between)."""
    # Local: hdplan.mujoco.between imports mujoco, which reads MUJOCO_GL once.
    from hdplan.mujoco import units
    from hdplan.mujoco.between import check_between
    from hdplan.mujoco.world import MujocoWorld
    from hdplan.targets import SceneTarget

    assert task.resolution is not None and isinstance(world, MujocoWorld)
    grid = scene.grid(task.resolution)
    keyframes = task.problem.info.get("keyframes")
    if keyframes:
        q_start = units.parse_config(scene, keyframes[0], what="start")
        q_goal = units.parse_config(scene, keyframes[1], what="goal")
    else:
        q_start, q_goal = grid.centres(np.asarray([task.problem.start, task.problem.goal]))
    target = SceneTarget(
        name=task.name,
        source=Path(task.target),
        world=world,
        start=task.problem.start,
        goal=task.problem.goal,
        scene=scene,
        grid=grid,
        q_start_rad=np.asarray(q_start, dtype=np.float64),
        q_goal_rad=np.asarray(q_goal, dtype=np.float64),
    )
    return check_between(target, result).to_dict()


def _run_peer(task: Task, scene: Any) -> dict[str, Any]:
    """One OMPL run between the problem's cell centres, on the scene's own checker.

    N, S and hits do not apply to a planner that does not sense its way (None);
    P is the path's length in the grid's cell metric; ``checks`` counts planning
    and simplifying; ``dense_ok`` is the dense re-check of
    :func:`hdplan.planners.peers.dense_check`.
    """
    assert task.resolution is not None
    q = scene.grid(task.resolution).centres([task.problem.start, task.problem.goal])
    r = peers.plan_peer(
        scene,
        q[0],
        q[1],
        planner=task.planner,
        time_limit=task.time_limit or peers.DEFAULT_TIME_LIMIT,
        seed=int(task.options.get("seed", peers.DEFAULT_SEED)),
        resolution=task.resolution,
    )
    return {
        "status": r.status.value,
        "N": None,
        "S": None,
        "S_lb": None,
        "S_route": None,
        "P": r.P if r.success else None,
        "checks": r.checks + r.checks_simplify,
        "checks_simplify": r.checks_simplify,
        "hits": None,
        "expansions": None,
        "time": r.wall_time,
        "P_rad": r.length_rad,
        "dense_ok": r.collision_free,
        "options": dict(r.options),
    }


def task_row(task: Task) -> dict[str, Any]:
    """The fields of a row that the task decides (before it runs)."""
    return {
        "key": task.key,
        "format": ROW_FORMAT,
        "target": task.target,
        "name": task.name,
        "family": task.family,
        "kind": task.kind,
        "target_hash": task.target_hash,
        "problem": task.problem.id,
        "problem_info": dict(task.problem.info),
        "start": list(task.problem.start),
        "goal": list(task.problem.goal),
        "planner": task.planner,
        "label": label_of(task.planner, task.options),
        "options": dict(task.options),
        "sweep_options": dict(task.options),
        "corner_cutting": task.corner_cutting,
        "resolution": task.resolution,
        "eager": task.eager,
    }
