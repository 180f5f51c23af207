"""Benchmarks: hdplan against its peers, side by side in one run.

A bare MuJoCo loop, scikit-image's MCP, classifying the whole grid first, and
rendering speed; ``scripts/bench.py`` calls :func:`run_bench` and :func:`write_bench`.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

import hdplan.render as hr
from hdplan.api import plan
from hdplan.errors import RenderError
from hdplan.files import write_text
from hdplan.grid import LENGTH_TOL, Cell, path_length
from hdplan.render.renderer import gl_renderer_name
from hdplan.reproduce._common import BoolGrid, Log, _quiet
from hdplan.reproduce.results import write_results
from hdplan.result import PlanResult
from hdplan.targets import SceneTarget, load_target

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene


def best_of(
    repeat: int, fn: Callable[[], Any], *, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, Any]:
    """The shortest time [s] of ``repeat`` calls (other processes add noise), and a result.

    clock: ``time.perf_counter`` (wall time, default) or ``time.process_time`` (CPU
    time, less disturbed when the machine is loaded).
    """
    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out


def bare_collision_loop(
    scene_path: str | os.PathLike[str], joint_names: Sequence[str]
) -> Callable[[npt.ArrayLike], npt.NDArray[np.bool_]]:
    """The reference: a fresh model and one MjData; mj_kinematics + mj_collision per config.

    Loads the model once; the returned function classifies (n, m) planning joint
    values [rad] (True = collides), the other joints at the ``start`` keyframe (the
    scene's hold pose).
    """
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(scene_path))
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "start")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(m, d, key)
    adr = [int(m.joint(n).qposadr[0]) for n in joint_names]

    def classify(q_rad: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        q = np.asarray(q_rad, dtype=np.float64)
        out = np.empty(len(q), dtype=bool)
        for i in range(len(q)):
            d.qpos[adr] = q[i]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            out[i] = d.ncon > 0
        return out

    return classify


def bench_classification(
    scene: Scene,
    resolution: int = 7,
    *,
    loop_samples: int = 50000,
    repeat: int = 3,
    seed: int = 0,
) -> tuple[dict[str, Any], BoolGrid]:
    """Eager classification: ``world.occupancy()`` (batch, all cores) vs a bare loop.

    The loop is timed on ``loop_samples`` cells drawn from the grid (seeded) and
    extrapolated to the whole grid; its answers are compared with the grid's. Each
    side: the best of ``repeat`` runs, every project run with a fresh empty cache.

    Returns:
      (the measurements, the classified grid).
    """
    assert scene.path is not None
    path = scene.path

    def project() -> BoolGrid:
        with tempfile.TemporaryDirectory() as tmp:
            return scene.world(resolution, cache_dir=tmp, progress=False).occupancy()

    t_batch, occ = best_of(repeat, project)
    n = occ.size
    rng = np.random.default_rng(seed)
    flat = np.sort(rng.choice(n, size=min(loop_samples, n), replace=False))
    cells = np.stack(np.unravel_index(flat, occ.shape), axis=1)
    q = scene.grid(resolution).centres(cells)
    loop = bare_collision_loop(path, scene.joint_names)
    t_loop, ref = best_of(repeat, lambda: loop(q))
    t_loop_all = t_loop * n / len(q)
    return {
        "cells": n,
        "free": int((~occ).sum()),
        "repeat": repeat,
        "project_s": t_batch,
        "project_cfg_per_s": n / t_batch,
        "threads": _cpus(),
        "loop_samples": len(q),
        "loop_s": t_loop,
        "loop_cfg_per_s": len(q) / t_loop,
        "loop_extrapolated_s": t_loop_all,
        "ratio": t_loop_all / t_batch,
        "agree": int((ref == occ[tuple(cells.T)]).sum()),
    }, occ


def _load_average() -> float | None:
    """The 1-minute load average (other processes compete for the cores), or None."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def bench_astar_vs_mcp(
    occ: BoolGrid, start: Cell, goal: Cell, *, repeat: int = 3, lazy: bool = False
) -> dict[str, Any]:
    """A* on a known grid vs ``skimage.graph.MCP_Geometric`` (Dijkstra, 1 free / inf obs).

    Both move to any of the 3^m - 1 neighbours (corner cutting), so both lengths
    are the shortest path's. Times: the best of ``repeat`` runs each.

    lazy: Also time A* sensing the grid as it goes (``astar_lazy_s``, ``astar_lazy_P``).
    """
    from skimage.graph import MCP_Geometric

    t_astar, r = best_of(repeat, lambda: plan(occ, start, goal, planner="astar", eager=True))
    costs = np.where(occ, np.inf, 1.0)

    def mcp() -> tuple[float, list[Cell]]:
        m = MCP_Geometric(costs, fully_connected=True)
        cum, _ = m.find_costs([start], [goal])
        return float(cum[goal]), [tuple(int(x) for x in c) for c in m.traceback(goal)]

    t_mcp, (cost, route) = best_of(repeat, mcp)
    out = {
        "shape": list(occ.shape),
        "repeat": repeat,
        "astar_s": t_astar,
        "astar_P": r.P,
        "astar_N": r.N,
        "mcp_s": t_mcp,
        "mcp_cost": cost,
        "mcp_path_length": path_length(route),
        "ratio": t_mcp / t_astar,
    }
    if lazy:
        t_lazy, r_lazy = best_of(repeat, lambda: plan(occ, start, goal, planner="astar"))
        out |= {"astar_lazy_s": t_lazy, "astar_lazy_P": r_lazy.P}
    return out


def astar_vs_mcp_lines(a: Mapping[str, Any]) -> list[str]:
    """:func:`bench_astar_vs_mcp`'s measurements as lines (indented, as in ``bench.md``)."""
    out = [
        f"    hdplan A* (known grid): {a['astar_s']:.2f} s, P = {a['astar_P']:.4f} "
        f"(N = {a['astar_N']})",
    ]
    if "astar_lazy_s" in a:
        out.append(
            f"    hdplan A* (sensing as it goes): {a['astar_lazy_s']:.2f} s, "
            f"P = {a['astar_lazy_P']:.4f}"
        )
    return [
        *out,
        f"    skimage MCP_Geometric (1 free / inf obs, fully connected): {a['mcp_s']:.2f} s, "
        f"cost = {a['mcp_cost']:.4f}, traceback length = {a['mcp_path_length']:.4f}",
        f"    ratio (A* / MCP): {1 / a['ratio']:.2f}x "
        f"({'MCP' if a['ratio'] < 1 else 'A*'} faster); same length: "
        f"{abs(a['astar_P'] - a['mcp_cost']) <= LENGTH_TOL * max(1.0, a['mcp_cost'])}",
    ]


def bench_lazy_vs_eager(
    scene: Scene, start: Cell, goal: Cell, resolution: int = 7, *, repeat: int = 3
) -> dict[str, Any]:
    """HD-I planning lazily vs classifying the whole grid first (no cache), then planning.

    Times: the best of ``repeat`` runs each, every eager run with a fresh empty cache.
    """

    def eager_run() -> PlanResult:
        with tempfile.TemporaryDirectory() as tmp:
            world = scene.world(resolution, lazy=False, cache_dir=tmp, progress=False)
            return plan(world, start, goal, planner="hdi", eager=True)

    t_lazy, lazy = best_of(
        repeat, lambda: plan(scene.world(resolution), start, goal, planner="hdi")
    )
    t_eager, eager = best_of(repeat, eager_run)
    return {
        "repeat": repeat,
        "lazy_s": t_lazy,
        "lazy_checks": lazy.checks,
        "eager_s": t_eager,
        "eager_checks": eager.checks,
        "time_ratio": t_eager / t_lazy,
        "checks_ratio": eager.checks / max(1, lazy.checks),
        "same_result": (lazy.N, lazy.P, lazy.path) == (eager.N, eager.P, eager.path),
        "N": lazy.N,
        "P": lazy.P,
    }


def bench_rendering(
    scene: Scene, *, width: int = 640, height: int = 480, frames: int = 60
) -> dict[str, Any]:
    """Frames per second of :class:`hdplan.render.ArmRenderer`, fast and quality mode.

    The arm moves on the straight joint-space line from keyframe ``start`` to
    ``goal``; one warm-up frame is not timed.
    """
    names = scene.keyframe_names
    q0 = scene.keyframe("start") if "start" in names else scene.ranges.mean(axis=1)
    q1 = scene.keyframe("goal") if "goal" in names else scene.ranges[:, 1]
    qpos = np.stack([scene.qpos(q) for q in np.linspace(q0, q1, frames)])
    out: dict[str, Any] = {"width": width, "height": height, "frames": frames}
    for mode, quality in (("fast", False), ("quality", True)):
        with hr.ArmRenderer(scene.model, width=width, height=height, quality=quality) as r:
            out["backend"] = r.backend
            out["gl_renderer"] = gl_renderer_name()
            r.render(qpos[0])
            t0 = time.perf_counter()
            for row in qpos:
                r.render(row)
            out[f"{mode}_fps"] = frames / (time.perf_counter() - t0)
    return out


def run_bench(
    *,
    scene_spec: str | None = None,
    resolution: int = 7,
    loop_samples: int = 50000,
    frames: int = 60,
    repeat: int = 3,
    render: bool = True,
    log: Log | None = None,
) -> dict[str, Any]:
    """Every benchmark in one run, side by side; returns the JSON-ready measurements.

    Timings are the best of ``repeat`` runs (rendering: one run of ``frames`` frames).
    """
    import mujoco

    say: Log = log if log is not None else _quiet
    target = load_target(scene_spec, resolution=resolution)
    assert isinstance(target, SceneTarget)
    scene = target.scene
    doc: dict[str, Any] = {
        "format": "hdplan-bench/1",
        "scene": target.name,
        "resolution": resolution,
        "cpus": _cpus(),
        "mujoco": mujoco.__version__,
        "load_before": _load_average(),
        "repeat": repeat,
    }
    t_all = time.perf_counter()
    say("[1] eager classification: project vs bare loop")
    doc["classification"], occ = bench_classification(
        scene, resolution, loop_samples=loop_samples, repeat=repeat
    )
    say("[2] A* vs skimage MCP_Geometric on the classified grid")
    doc["astar_vs_mcp"] = bench_astar_vs_mcp(occ, target.start, target.goal, repeat=repeat)
    say("[3] HD-I lazily vs classifying the grid first")
    doc["lazy_vs_eager"] = bench_lazy_vs_eager(
        scene, target.start, target.goal, resolution, repeat=repeat
    )
    if render:
        say("[4] rendering")
        try:
            doc["rendering"] = bench_rendering(scene, frames=frames)
        except (RenderError, RuntimeError, OSError, ImportError) as exc:  # no OpenGL here
            doc["rendering"] = {"error": f"{type(exc).__name__}: {exc}"}
    doc["total_s"] = time.perf_counter() - t_all
    return doc


def bench_lines(doc: Mapping[str, Any]) -> list[str]:
    """The benchmark as lines of text (the same lines go into ``bench.md``)."""
    c, a, z = doc["classification"], doc["astar_vs_mcp"], doc["lazy_vs_eager"]
    n = c["cells"]
    out = [
        f"scene {doc['scene']}, resolution {doc['resolution']} ({n} cells), "
        f"{doc['cpus']} CPUs, MuJoCo {doc['mujoco']}"
        + (
            f", load average {doc['load_before']:.2f} before the run"
            if doc.get("load_before") is not None
            else ""
        ),
        f"times: the best of {doc.get('repeat', 1)} runs each",
        "",
        "[1] Eager classification of the whole grid",
        f"    project, world.occupancy() (mujoco.batch, {c['threads']} threads, no cache): "
        f"{c['project_s']:.2f} s ({c['project_cfg_per_s']:,.0f} configs/s)",
        f"    bare loop (1 thread, mj_kinematics + mj_collision): {c['loop_samples']} configs "
        f"in {c['loop_s']:.3f} s ({c['loop_cfg_per_s']:,.0f} configs/s), extrapolated to "
        f"{n} cells: {c['loop_extrapolated_s']:.2f} s",
        f"    ratio (loop / project): {c['ratio']:.2f}x; answers agree on "
        f"{c['agree']}/{c['loop_samples']} sampled cells",
        "",
        "[2] Shortest path on the classified grid (26 neighbours, corner cutting)",
        *astar_vs_mcp_lines(a),
        "",
        "[3] HD-I on the default scene: lazy sensing vs classifying the grid first",
        f"    lazy: {z['lazy_s']:.3f} s, {z['lazy_checks']} collision checks",
        f"    classify first (no cache) + plan: {z['eager_s']:.2f} s, {z['eager_checks']} checks",
        f"    ratio (eager / lazy): {z['time_ratio']:.0f}x time, {z['checks_ratio']:.0f}x checks; "
        f"same N, P and path: {z['same_result']}",
        "",
    ]
    r = doc.get("rendering")
    if r is None:
        out.append("[4] Rendering: not run")
    elif "error" in r:
        out.append(f"[4] Rendering: unavailable ({r['error']})")
    else:
        out += [
            f"[4] Rendering {r['width']}x{r['height']}, {r['frames']} frames, ArmRenderer "
            f"({r['backend']}, {r['gl_renderer']})",
            f"    fast (no shadows, reflections, multisampling): {r['fast_fps']:.1f} fps",
            f"    quality: {r['quality_fps']:.1f} fps; "
            f"ratio (fast / quality) {r['fast_fps'] / r['quality_fps']:.2f}x",
        ]
    out += ["", f"total {doc['total_s']:.0f} s"]
    return out


def bench_markdown(doc: Mapping[str, Any]) -> str:
    """``bench.md``: the benchmark lines in a code block, with the command."""
    return (
        "# Benchmarks\n\n"
        "Measured side by side in one run of `python scripts/bench.py`:\n\n"
        "```\n" + "\n".join(bench_lines(doc)) + "\n```\n"
    )


def write_bench(doc: Mapping[str, Any], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``bench.md`` and ``bench.json`` into out_dir and refresh its ``RESULTS.md``
    (``scripts/bench.py``: ``renders/tables``)."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return [
        write_text(d / "bench.md", bench_markdown(doc)),
        write_text(d / "bench.json", json.dumps(doc, indent=1) + "\n"),
        write_results(d),
    ]
