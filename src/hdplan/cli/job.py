"""The scene script's job: plan a scene with HD-I and write everything a user looks at.

``scripts/run_scene.py`` is a thin command line around :func:`run_scene`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

import hdplan.render as hr
from hdplan.api import plan
from hdplan.files import write_text
from hdplan.kernels import cache as kernel_cache
from hdplan.render.document import result_document, write_json
from hdplan.render.options import RenderOptions
from hdplan.render.outputs import render_outputs
from hdplan.sweeps import compare as tables
from hdplan.targets import DEFAULT_RESOLUTION, load_target


def run_scene(
    scene: str | os.PathLike[str] | None = None,
    *,
    out_dir: str | os.PathLike[str],
    resolution: int = DEFAULT_RESOLUTION,
    compare: bool = True,
    gl: str | None = None,
    log: Callable[[str], None] = lambda _msg: None,
    joints: Sequence[str] | str | None = None,
    hold: str | None = None,
    refine: bool = False,
) -> list[Path]:
    """Plan a scene with HD-I; write video, strip, C-space view, JSON and table.

    Args:
      scene: An MJCF scene or shipped scene name; None: the default scene.
      out_dir: Output folder (``scripts/run_scene.py``: ``renders/<scene name>/``).
      resolution: l, 2**l cells per joint.
      compare: Also run BF and A* and write the comparison table.
      gl: OpenGL back end ("egl", "osmesa"; default auto).
      log: Called with one line per step, for progress messages.
      joints: Planning joints (names, or "all"); default the first three hinges.
      hold: Keyframe holding the other joints; default ``start``.
      refine: Also find HD-I's learned path (P_refined) and replay it
        (``hdi_refined.mp4``).

    Returns:
      The files written.
    """
    hr.select_backend(gl)  # before the scene imports mujoco
    kernel_cache.announce_compilation(log)
    target = load_target(scene, resolution=resolution, joints=joints, hold=hold)
    out = Path(out_dir)
    for w in target.warnings:
        log(f"warning: {w}")
    log(target.describe())
    result = plan(target.world, target.start, target.goal, planner="hdi", refine=refine)
    log(result.summary())
    doc = result_document(target, result, relative_to=out)
    written = [write_json(out / "hdi.json", doc)]
    if result.success:
        path, motion = RenderOptions(gl=gl), RenderOptions(show="motion", gl=gl)
        written += render_outputs(
            target, result, path, video=out / "hdi.mp4", strip=out / "hdi_strip.png"
        )
        written += render_outputs(target, result, motion, video=out / "hdi_motion.mp4")
        if result.refined_path:
            refined = RenderOptions(show="refined", gl=gl)
            written += render_outputs(target, result, refined, video=out / "hdi_refined.mp4")
    if compare:  # before the grid is classified, so that times include lazy checks
        results = tables.compare(
            target.world,
            target.start,
            target.goal,
            tables.default_entries(target.ndim),
            refine=refine,
        )
        log(tables.format_text(results))
        written.append(write_text(out / "table.md", tables.format_markdown(results)))
        written.append(write_text(out / "table.json", tables.format_json(results)))
    if target.ndim == 3:
        written += render_outputs(target, result, cspace=out / "hdi_cspace.png")
    return written
