"""hdplan: sensor-based path planning (HD-I, Class1, BF, A*) for robot arms in MuJoCo.

Noborio, Maeda, Urakawa, "Three or more dimensional sensor-based path-planning
algorithm HD-I", IROS 1999.

Names that import MuJoCo (``Scene``, ``MujocoWorld``) load lazily, so that the
rendering back end (``MUJOCO_GL``) can still be chosen after ``import hdplan``.
"""

from __future__ import annotations

import importlib
from typing import Any

from hdplan import maps
from hdplan.api import plan
from hdplan.jointgrid import JointGrid
from hdplan.planners import PLANNERS
from hdplan.result import PlanResult, Status
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld, World

__all__ = [
    "PLANNERS",
    "ArrayWorld",
    "JointGrid",
    "MujocoWorld",
    "PlanResult",
    "Scene",
    "Sensor",
    "Status",
    "World",
    "maps",
    "plan",
    "sweep",
]

__version__ = "0.1.0"

_LAZY = {
    "Scene": "hdplan.scene",
    "MujocoWorld": "hdplan.mujoco_world",
    "sweep": "hdplan.sweeps",  # imports Dask only when a sweep runs
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hdplan' has no attribute {name!r}")
