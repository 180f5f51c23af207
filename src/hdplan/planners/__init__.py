"""The planners of the paper behind one signature, and the name -> planner registry."""

from __future__ import annotations

from types import MappingProxyType

from hdplan.planners.astar import plan_astar
from hdplan.planners.base import PlannerFn, PlannerSpec, Problem
from hdplan.planners.bf import plan_bf
from hdplan.planners.class1 import plan_class1
from hdplan.planners.dstar_lite import plan_dstar_lite
from hdplan.planners.hdi import plan_hdi

PLANNERS: MappingProxyType[str, PlannerSpec] = MappingProxyType(
    {
        "bf": PlannerSpec(
            name="bf",
            run=plan_bf,
            summary="greedy best-first on the piecewise L2 distance to the goal (model-based)",
            sensor_based=False,
            max_dim=None,
            defaults={},
        ),
        "astar": PlannerSpec(
            name="astar",
            run=plan_astar,
            summary="A*: shortest path on the 3^m - 1 grid (model-based)",
            sensor_based=False,
            max_dim=None,
            defaults={},
        ),
        "class1": PlannerSpec(
            name="class1",
            run=plan_class1,
            summary="Class1: straight moves and boundary tracing (sensor-based, 2-D only)",
            sensor_based=True,
            max_dim=2,
            defaults={"direction": "cw", "lookahead": 1},
        ),
        "hdi": PlannerSpec(
            name="hdi",
            run=plan_hdi,
            summary="HD-I: straight moves and best-first boundary search (sensor-based, any m)",
            sensor_based=True,
            max_dim=None,
            defaults={"alpha": None, "lookahead": 1},  # alpha None: 0.03 in 2-D, else 0.5
        ),
        "dstar_lite": PlannerSpec(
            name="dstar_lite",
            run=plan_dstar_lite,
            summary="D* Lite: replans shortest paths as it senses, unknown cells Free "
            "(sensor-based, any m)",
            sensor_based=True,
            max_dim=None,
            defaults={"lookahead": 1},
        ),
    }
)

__all__ = ["PLANNERS", "PlannerFn", "PlannerSpec", "Problem"]
