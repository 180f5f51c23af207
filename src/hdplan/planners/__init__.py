"""The planners of the paper behind one signature, and the name -> planner registry.

A planner is one module: its search (``search(problem, sensor, options) -> Trace``),
its options class (:class:`Options`) and its :class:`PlannerSpec`; the registry
below lists the specs. Everything else (``hdplan.plan``, the CLI's flags and
refusals, the comparison tables, sweeps) reads the specs.
"""

from __future__ import annotations

from types import MappingProxyType

from hdplan.errors import InvalidOption
from hdplan.planners.astar import ASTAR
from hdplan.planners.base import Options, PlannerFn, PlannerSpec, Problem, Trace, option
from hdplan.planners.bf import BF
from hdplan.planners.class1 import CLASS1
from hdplan.planners.dstar_lite import DSTAR_LITE
from hdplan.planners.hdi import HDI

# hdplan's own planners, in the order of the paper's tables (a new one: one line here).
_OWN = (BF, ASTAR, CLASS1, HDI, DSTAR_LITE)

# The registry; read through PLANNERS.
_REGISTRY: dict[str, PlannerSpec] = {s.name: s for s in _OWN}

PLANNERS: MappingProxyType[str, PlannerSpec] = MappingProxyType(_REGISTRY)


def register(spec: PlannerSpec) -> None:
    """Add a planner to :data:`PLANNERS` (after the others).

    Raises:
      InvalidOption: A planner of that name is registered already.
    """
    if spec.name in _REGISTRY:
        raise InvalidOption(f"a planner named {spec.name!r} is registered already")
    _REGISTRY[spec.name] = spec


def unregister(name: str) -> None:
    """Remove a planner added with :func:`register` (the paper's stay)."""
    if name in {s.name for s in _OWN}:
        raise InvalidOption(f"{name!r} is one of hdplan's own planners; it stays registered")
    _REGISTRY.pop(name, None)


__all__ = [
    "PLANNERS",
    "Options",
    "PlannerFn",
    "PlannerSpec",
    "Problem",
    "Trace",
    "option",
    "register",
    "unregister",
]
