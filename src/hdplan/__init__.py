"""hdplan: sensor-based path planning (HD-I, Class1, BF, A*) for robot arms in MuJoCo.

Noborio, Maeda, Urakawa, "Three or more dimensional sensor-based path-planning
algorithm HD-I", IROS 1999.

Names that import MuJoCo (``Scene``, ``MujocoWorld``) load lazily, so that the
rendering back end (``MUJOCO_GL``) can still be chosen after ``import hdplan``.
"""

from __future__ import annotations

import importlib
import os
import re
from typing import TYPE_CHECKING, Any

# Numba refuses NUMBA_NUM_THREADS <= 0 with a ValueError at import, which would make
# ``import hdplan`` fail. Such a value is set aside before Numba is imported (Numba
# then uses every core, as for a value it cannot read); the CLI refuses it in one line.
_REFUSED_ENV: dict[str, str] = {}
_threads = os.environ.get("NUMBA_NUM_THREADS", "")
if _threads.strip() and not re.fullmatch(r"\s*\+?0*[1-9][0-9]*\s*", _threads):
    _REFUSED_ENV["NUMBA_NUM_THREADS"] = os.environ.pop("NUMBA_NUM_THREADS")

if TYPE_CHECKING:
    from hdplan import maps
    from hdplan.api import plan
    from hdplan.jointgrid import JointGrid
    from hdplan.mujoco.scene import Scene
    from hdplan.mujoco.world import MujocoWorld
    from hdplan.planners import PLANNERS
    from hdplan.result import PlanResult, Status
    from hdplan.sensing import Sensor
    from hdplan.sweeps import sweep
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

# Every public name loads on first use, so that ``import hdplan`` (and the ``hdplan``
# command, which may hand its work to a warm worker, :mod:`hdplan.worker`) costs
# nothing before it is needed; the names that import MuJoCo stay behind the rendering
# back end's choice.
_LAZY = {
    "ArrayWorld": "hdplan.world",
    "JointGrid": "hdplan.jointgrid",
    "MujocoWorld": "hdplan.mujoco.world",
    "PLANNERS": "hdplan.planners",
    "PlanResult": "hdplan.result",
    "Scene": "hdplan.mujoco.scene",
    "Sensor": "hdplan.sensing",
    "Status": "hdplan.result",
    "World": "hdplan.world",
    "plan": "hdplan.api",
    "sweep": "hdplan.sweeps",  # imports Dask only when a sweep runs
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name == "maps":
        return importlib.import_module("hdplan.maps")
    raise AttributeError(f"module 'hdplan' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
