"""Where the Moving AI benchmark maps are: the one place that finds the folder."""

from __future__ import annotations

import os
from pathlib import Path

from hdplan.targets import models_dir

#: The environment variable naming another benchmark folder.
BENCHMARKS_ENV = "HDPLAN_BENCHMARKS"


def benchmarks_dir() -> Path:
    """``$HDPLAN_BENCHMARKS``, else the shipped Moving AI maps, ``models/maps/movingai``."""
    env = os.environ.get(BENCHMARKS_ENV)
    if env:
        return Path(env).expanduser()
    return models_dir() / "maps" / "movingai"
