"""The bridge to OMPL's Python bindings: loading them, the state space, the validity check.

:mod:`hdplan.planners.peers` plans with OMPL's planners on hdplan's scenes; this
module holds what speaks OMPL: the bindings, imported on first use with a clear
error where the optional extra is missing (:func:`require_ompl`); the compound
state space of a scene with continuous joints (:class:`StateLayout`: one
``SO2StateSpace`` per continuous joint, one ``RealVectorStateSpace`` for the
others); the scene's own collision check as OMPL's counted validity checker
(:class:`CountingChecker`); and OMPL's ``SimpleSetup`` made from them.
"""

from __future__ import annotations

import contextlib
import importlib
import math
from collections.abc import Iterator
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import HdplanError
from hdplan.result import Status

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene

__all__ = [
    "EXTRA",
    "INSTALL_HINT",
    "CountingChecker",
    "MissingExtra",
    "StateLayout",
    "have_ompl",
    "make_simple_setup",
    "ompl_modules",
    "planner_status",
    "quiet",
    "require_ompl",
]

RealArray = npt.NDArray[np.float64]

# What installs OMPL's Python bindings.
EXTRA = "peers"
INSTALL_HINT = 'pip install -e ".[peers]"'


class MissingExtra(HdplanError):
    """An optional dependency is not installed; the message names the extra."""


def have_ompl() -> bool:
    """Whether OMPL's Python bindings can be imported."""
    try:
        require_ompl()
    except MissingExtra:
        return False
    return True


def require_ompl() -> None:
    """Raise unless OMPL's Python bindings can be imported.

    Raises:
      MissingExtra: Naming the extra and the command that installs it.
    """
    ompl_modules()


def ompl_modules() -> tuple[ModuleType, ModuleType, ModuleType]:
    """``ompl.base``, ``ompl.geometric``, ``ompl.util``, or a clear error."""
    try:
        ob = importlib.import_module("ompl.base")
        og = importlib.import_module("ompl.geometric")
        ou = importlib.import_module("ompl.util")
    except ImportError as exc:
        raise MissingExtra(
            f"the OMPL peers need OMPL's Python bindings (the optional extra "
            f"hdplan[{EXTRA}]), which are not installed ({exc}); install them with: "
            f"{INSTALL_HINT}"
        ) from None
    return ob, og, ou


class CountingChecker:
    """The scene's single-configuration collision check as OMPL's validity checker.

    Attributes:
      calls: States checked so far.
    """

    def __init__(self, scene: Scene, layout: StateLayout | None = None) -> None:
        self.scene = scene
        self.m = scene.ndim
        self.layout = layout
        self.calls = 0

    def __call__(self, state: Any) -> bool:
        self.calls += 1
        if self.layout is not None:
            return not self.scene.in_collision(self.layout.read(state))
        q = np.fromiter((state[i] for i in range(self.m)), dtype=np.float64, count=self.m)
        return not self.scene.in_collision(q)


class StateLayout:
    """Where each planning joint sits in OMPL's compound state (continuous joints).

    Each continuous joint is an ``SO2StateSpace`` of its own (angle in [-pi, pi], the
    joint's value minus the middle of its range); the other joints share one
    ``RealVectorStateSpace``, in joint order, after the circles.
    """

    def __init__(self, ob: ModuleType, scene: Scene) -> None:
        self.scene = scene
        per = np.asarray(scene.periodic, dtype=bool)
        self.circles = [int(i) for i in np.flatnonzero(per)]
        self.lines = [int(i) for i in np.flatnonzero(~per)]
        self.middle = scene.ranges.mean(axis=1)
        self.space = ob.CompoundStateSpace()
        for _ in self.circles:
            self.space.addSubspace(ob.SO2StateSpace(), 1.0)
        if self.lines:
            rv = ob.RealVectorStateSpace(len(self.lines))
            bounds = ob.RealVectorBounds(len(self.lines))
            for k, i in enumerate(self.lines):
                bounds.setLow(k, float(scene.ranges[i, 0]))
                bounds.setHigh(k, float(scene.ranges[i, 1]))
            rv.setBounds(bounds)
            self.space.addSubspace(rv, 1.0)

    def read(self, state: Any) -> RealArray:
        """(m,) the joint values of a state [rad], circular ones inside their range."""
        q = np.empty(len(self.middle))
        for k, i in enumerate(self.circles):
            q[i] = self.middle[i] + state[k].value
        if self.lines:
            line = state[len(self.circles)]
            for k, i in enumerate(self.lines):
                q[i] = line[k]
        return self.scene.wrap_config(q)

    def write(self, q_rad: RealArray, state: Any) -> None:
        """Set a state from (m,) joint values [rad]."""
        for k, i in enumerate(self.circles):
            state[k].value = float(math.remainder(q_rad[i] - self.middle[i], 2 * math.pi))
        if self.lines:
            line = state[len(self.circles)]
            for k, i in enumerate(self.lines):
                line[k] = float(q_rad[i])


@contextlib.contextmanager
def quiet(ou: ModuleType) -> Iterator[None]:
    """OMPL's log off (it writes to stdout); hdplan reports through its results."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        yield
    finally:
        ou.setLogLevel(level)


def make_simple_setup(
    ob: ModuleType,
    og: ModuleType,
    scene: Scene,
    ompl_class: str,
    q0: RealArray,
    q1: RealArray,
    motion_resolution: float,
) -> tuple[Any, CountingChecker]:
    """OMPL's ``SimpleSetup`` for a scene's problem from q0 to q1 with planner
    ``ompl_class`` (a class of ``ompl.geometric``), and its validity checker (see
    :func:`hdplan.planners.peers.simple_setup`)."""
    m = scene.ndim
    layout = StateLayout(ob, scene) if any(scene.periodic) else None
    if layout is None:
        space = ob.RealVectorStateSpace(m)
        bounds = ob.RealVectorBounds(m)
        for i, (lo, hi) in enumerate(scene.ranges):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        space.setBounds(bounds)
    else:
        space = layout.space
    ss = og.SimpleSetup(space)
    checker = CountingChecker(scene, layout)
    ss.setStateValidityChecker(checker)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(float(motion_resolution))
    start, goal = space.allocState(), space.allocState()
    if layout is None:
        for i in range(m):
            start[i] = float(q0[i])
            goal[i] = float(q1[i])
    else:
        layout.write(q0, start)
        layout.write(q1, goal)
    ss.setStartAndGoalStates(start, goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    ss.setPlanner(getattr(og, ompl_class)(si))
    ss.setup()
    return ss, checker


def planner_status(ob: ModuleType, kind: Any, exact: bool) -> Status:
    """hdplan's status of an OMPL planner status ``kind`` (exact: an exact path exists)."""
    if exact:
        return Status.SUCCESS
    if kind == ob.PlannerStatus.INVALID_START:
        return Status.INVALID_START
    if kind == ob.PlannerStatus.INVALID_GOAL:
        return Status.INVALID_GOAL
    # Timeout, approximate solution (not a path to the goal), or anything else:
    # no exact path within the budget.
    return Status.TIME_LIMIT
