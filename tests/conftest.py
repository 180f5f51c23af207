"""Shared test set-up.

MuJoCo fixes its OpenGL back end when it is first imported, and pytest imports the
test modules in alphabetical order: choose the back end (EGL, else OSMesa) before
any test module imports mujoco, so that in-process rendering tests can run.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import hdplan.render
from hdplan.benchmarks import benchmarks_dir
from hdplan.errors import RenderError

with contextlib.suppress(RenderError):
    hdplan.render.select_backend()

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
# The Moving AI maps: shipped under models/maps/movingai/, or $HDPLAN_BENCHMARKS.
BENCHMARKS = benchmarks_dir()
