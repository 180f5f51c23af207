"""The MuJoCo version a result was made with (result JSON, tables, renders)."""

from __future__ import annotations

import importlib.metadata
import sys


def mujoco_version() -> str:
    """MuJoCo's version, e.g. ``"4.2.0"``, without importing mujoco (which reads
    ``MUJOCO_GL`` once): the imported module's own version where it is imported
    already, else the installed distribution's."""
    mod = sys.modules.get("mujoco")
    version = getattr(mod, "__version__", None)
    if isinstance(version, str):
        return version
    try:
        return importlib.metadata.version("mujoco")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


__all__ = ["mujoco_version"]
