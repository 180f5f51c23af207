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
from typing import Any

# Numba refuses NUMBA_NUM_THREADS <= 0 with a ValueError at import, which would make
# ``import hdplan`` fail. Such a value is set aside before Numba is imported (Numba
# then uses every core, as for a value it cannot read); the CLI refuses it in one line.
_REFUSED_ENV: dict[str, str] = {}
_threads = os.environ.get("NUMBA_NUM_THREADS", "")
if _threads.strip() and not re.fullmatch(r"\s*\+?0*[1-9][0-9]*\s*", _threads):
    _REFUSED_ENV["NUMBA_NUM_THREADS"] = os.environ.pop("NUMBA_NUM_THREADS")

from hdplan import maps  # noqa: E402 (after the environment check above)
from hdplan.api import plan  # noqa: E402
from hdplan.jointgrid import JointGrid  # noqa: E402
from hdplan.planners import PLANNERS  # noqa: E402
from hdplan.result import PlanResult, Status  # noqa: E402
from hdplan.sensing import Sensor  # noqa: E402
from hdplan.world import ArrayWorld, World  # noqa: E402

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
    "Scene": "hdplan.mujoco.scene",
    "MujocoWorld": "hdplan.mujoco.world",
    "sweep": "hdplan.sweeps",  # imports Dask only when a sweep runs
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hdplan' has no attribute {name!r}")
