"""What every planner shares: the problem, the planner signature, limits, and metrics."""

from __future__ import annotations

import dataclasses
import itertools
import math
import numbers
import operator
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from hdplan.errors import InvalidOption
from hdplan.grid import (
    Cell,
    Periods,
    distance,
    move_cost,
    path_length,
)

# The problem, the trace and the limits live in hdplan.problem (the kernels take them
# from there, not from the planners' package); named here too for the planners.
from hdplan.problem import Budget as Budget
from hdplan.problem import Problem, Trace
from hdplan.problem import cells_of as cells_of
from hdplan.result import FlatCells, PlanResult, Status
from hdplan.sensing import Sensor


class PlannerFn(Protocol):
    def __call__(self, problem: Problem, sensor: Sensor, **options: Any) -> PlanResult: ...


#: A planner's compiled path (:attr:`PlannerSpec.kernel`): the trace of its search,
#: or None where no kernel applies to the problem and sensor.
KernelFn = Callable[[Problem, Sensor, Any], "Trace | None"]


def no_kernel(problem: Problem, sensor: Sensor, options: Any) -> Trace | None:
    """The :attr:`PlannerSpec.kernel` of a planner without a compiled path: None."""
    return None


def option(
    default: Any,
    *,
    help: str,
    type: Callable[[str], Any] | None = None,
    choices: Sequence[str] = (),
    compare: Sequence[Any] = (),
    hook: bool = False,
) -> Any:
    """A field of a planner's options class (:class:`Options`), with what the CLI needs.

    Args:
      default: Its value when not given (the one place a default is stated).
      help: One line for ``--help``, after the planners that take it.
      type: How the CLI parses one value (``int``, ``float``; None: the string).
      choices: The values the CLI offers, where they are few; the only values the
        field takes (:class:`Options` checks).
      compare: The values a comparison or a sweep runs one row each of by default
        (Class1's two directions); such an option is no flag of ``hdplan compare``.
      hook: A callback, not a setting: no CLI flag, no sweep axis, not recorded in
        the result.
    """
    meta = {"help": help, "type": type, "choices": tuple(choices),
            "compare": tuple(compare), "hook": hook}  # fmt: skip
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Options:
    """The base of every planner's options: a frozen, keyword-only dataclass whose
    ``__post_init__`` validates each field (:class:`hdplan.errors.InvalidOption`,
    its message starting with the field's name) and may normalise it (``np.int64(2)``
    to ``2``) with :meth:`_set`. Fields are made with :func:`option`.

    This base checks each field, in order, by what :func:`option` says of it: an
    ``int`` field with :func:`int_option` (>= 0), a ``float`` one with
    :func:`real_option` (None passes where None is the default), one with ``choices``
    against them. A subclass with checks of its own calls ``super().__post_init__()``
    before them."""

    def __post_init__(self) -> None:
        for f in option_fields(type(self)):
            value = getattr(self, f.name)
            check = _TYPE_CHECKS.get(f.metadata["type"])
            if check is not None and not (value is None and f.default is None):
                self._set(f.name, check(f.name, value))
            choices = f.metadata["choices"]
            if choices and value not in choices:
                *most, last = (repr(c) for c in choices)
                either = f"{', '.join(most)} or {last}" if most else last
                raise InvalidOption(f"{f.name} must be {either}, got {value!r}")

    def resolve(self, problem: Problem) -> Options:
        """The options for one problem (a default that depends on it filled in)."""
        return self

    def record(self) -> dict[str, Any]:
        """The options as the result records them (hooks left out)."""
        return {name: getattr(self, name) for name in option_names(type(self))}

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)  # the normalised value of a frozen field


def option_names(options: type[Options], *, hooks: bool = False) -> tuple[str, ...]:
    """The fields of an options class, in order (callbacks only with ``hooks``)."""
    return tuple(f.name for f in (dataclasses.fields(options) if hooks else option_fields(options)))


def option_fields(options: type[Options]) -> tuple[dataclasses.Field[Any], ...]:
    """The fields of an options class that are settings (the CLI's flags, sweep axes)."""
    return tuple(f for f in dataclasses.fields(options) if not f.metadata["hook"])


def compared_fields(options: type[Options]) -> tuple[dataclasses.Field[Any], ...]:
    """The fields with ``compare`` values: a comparison runs one row per value."""
    return tuple(f for f in option_fields(options) if f.metadata["compare"])


@dataclasses.dataclass(frozen=True)
class PlannerSpec:
    """A registered planner (:data:`hdplan.PLANNERS`).

    Attributes:
      name: Registry key.
      search: ``search(problem, sensor, options) -> Trace``: the planner itself.
      summary: One line for listings.
      label: Its row label in tables ("HD-I").
      sensor_based: True for planners that move a robot in an unknown map: their
        S is S_route, the robot's motion; a model-based planner's S is S_lb.
      options: Its options class (:class:`Options`): names, defaults, checks.
      max_dim: Highest dimension it plans in (None: any m >= 2).
      kernel: Its compiled path, ``kernel(problem, sensor, options) -> Trace | None``:
        the same search as ``search`` (bit for bit: N, S, P, checks, the order of
        sensing), or None where no kernel applies (circular axes, hooks, grids too
        large for flat ids, ...); ``search`` then runs. :meth:`run` with
        ``compiled=False`` never calls it. Default: :func:`no_kernel`.
    """

    name: str
    search: Callable[[Problem, Sensor, Any], Trace]
    summary: str
    label: str
    sensor_based: bool
    options: type[Options] = Options
    max_dim: int | None = None
    kernel: KernelFn = no_kernel

    def __post_init__(self) -> None:
        if not (isinstance(self.options, type) and issubclass(self.options, Options)):
            raise TypeError(
                f"planner {self.name!r}: options must be a subclass of "
                f"hdplan.planners.Options, got {self.options!r}"
            )
        plain = [f.name for f in dataclasses.fields(self.options) if "hook" not in f.metadata]
        if plain:
            raise TypeError(
                f"planner {self.name!r}: make its option field(s) {', '.join(plain)} "
                "with hdplan.planners.option(default, help=...)"
            )

    def applies_to(self, ndim: int) -> bool:
        return ndim >= 2 and (self.max_dim is None or ndim <= self.max_dim)

    @property
    def option_names(self) -> tuple[str, ...]:
        """Its options that are settings (not callbacks), in order."""
        return option_names(self.options)

    def label_for(self, options: Mapping[str, Any]) -> str:
        """Its row label with these options: :attr:`label`, then the value of each
        compared option in capitals ("Class1 CW")."""
        values = [str(options.get(f.name, f.default)).upper()
                  for f in compared_fields(self.options)]  # fmt: skip
        return " ".join([self.label, *values])

    def make_options(self, options: Mapping[str, Any]) -> Options:
        """Its options from keyword arguments, validated.

        Raises:
          InvalidOption: An option it does not take (the message lists those it
            does), or a bad value (naming the value and what is allowed).
        """
        check_no_options(self.name, options, option_names(self.options, hooks=True))
        return self.options(**options)

    def check_dimension(self, problem: Problem, alternatives: Sequence[str] = ()) -> None:
        """Raise InvalidOption unless it plans in the problem's dimension."""
        if self.applies_to(problem.ndim):
            return
        assert self.max_dim is not None  # every m >= 2 applies without one
        dims = "2-D" if self.max_dim == 2 else f"2- to {self.max_dim}-D"
        instead = " or ".join(repr(n) for n in alternatives)
        raise InvalidOption(
            f"{self.name} plans in {dims} maps only, this map has "
            f"{problem.ndim} dimensions (shape {problem.shape})"
            + (f"; use planner {instead} for {problem.ndim}-D" if instead else "")
        )

    def run(
        self, problem: Problem, sensor: Sensor, /, *, compiled: bool = True, **options: Any
    ) -> PlanResult:
        """Plan: validate the options, search, and assemble the result (a :data:`PlannerFn`).

        compiled: True: its :attr:`kernel` where one applies, else its Python loop
        (:attr:`search`); False: always the Python loop. The result is the same.
        """
        if not isinstance(compiled, bool | np.bool_):
            raise InvalidOption(f"compiled must be True or False, got {compiled!r}")
        opts = self.make_options(options)
        self.check_dimension(problem)
        opts = opts.resolve(problem)
        started = time.perf_counter()
        trace = self.kernel(problem, sensor, opts) if compiled else None
        if trace is None:
            trace = self.search(problem, sensor, opts)
        return self.result(problem, sensor, trace, started=started, options=opts.record())

    def result(
        self,
        problem: Problem,
        sensor: Sensor,
        trace: Trace,
        *,
        started: float,
        options: Mapping[str, Any],
    ) -> PlanResult:
        """The :class:`PlanResult` of a trace: N, S, S_lb, S_route and P computed here.

        S is S_lb for a model-based planner and S_route, the robot's motion, for a
        sensor-based one (docs/design.md, 4); P is the length of the path, which is
        kept only on success.
        """
        given = trace.S_lb is not None and trace.S_route is not None
        motion_length = math.nan if given else path_length(trace.motion)
        s_lb = motion_length if trace.S_lb is None else trace.S_lb
        s_route = motion_length if trace.S_route is None else trace.S_route
        success = trace.status is Status.SUCCESS
        path = tuple(trace.path) if success else ()
        visited = trace.visited
        return PlanResult(
            planner=self.name,
            options=dict(options),
            status=trace.status,
            start=problem.start,
            goal=problem.goal,
            path=path,
            motion=tuple(trace.motion),
            visited=visited if isinstance(visited, FlatCells) else tuple(visited),
            N=len(visited),
            S=s_route if self.sensor_based else s_lb,
            S_lb=s_lb,
            S_route=s_route,
            P=trace.P if success and trace.P is not None else path_length(path),
            checks=sensor.checks,
            hits=len(trace.hit_nodes),
            hit_nodes=tuple(trace.hit_nodes),
            leave_nodes=tuple(trace.leave_nodes),
            expansions=trace.expansions,
            wall_time=time.perf_counter() - started,
            sensing="eager" if sensor.eager else "lazy",
            corner_cutting=problem.corner_cutting,
            shape=problem.shape,
        )


def straight_lower_bound(visits: Sequence[Cell], periods: Periods = ()) -> float:
    """S_lb: sum of d(v_i, v_i+1) over consecutive visits."""
    return math.fsum(distance(a, b, periods) for a, b in itertools.pairwise(visits))


def tree_route_total(visits: Sequence[Cell], parents: Mapping[Cell, Cell | None]) -> float:
    """S_route of a model-based search: consecutive visits travelled along the tree.

    Args:
      visits: Visited cells in order; the first is the root, and each later one's
        parent (as it was when the cell was visited) comes before it.
      parents: Each visit's parent at its visit (None for the root).
    """
    from hdplan.tree import SearchTree

    if len(visits) < 2:
        return 0.0
    index = {c: i for i, c in enumerate(visits)}
    parent_ids = [0] * len(visits)
    steps = [0.0] * len(visits)
    for i in range(1, len(visits)):
        c = visits[i]
        p = parents[c]
        assert p is not None, "only the root has no parent"
        parent_ids[i] = index[p]
        steps[i] = move_cost(p, c)
    tree = SearchTree.from_parents(list(visits), parent_ids, steps)
    ids = np.arange(len(visits), dtype=np.intp)
    return float(math.fsum(tree.route_lengths(ids[:-1], ids[1:]).tolist()))


def trace_back(parents: Mapping[Cell, Cell | None], end: Cell) -> tuple[Cell, ...]:
    """Follow pointers from end back to the root; return root..end."""
    out = [end]
    p = parents[end]
    while p is not None:
        out.append(p)
        p = parents[p]
    return tuple(reversed(out))


def check_no_options(planner: str, options: Mapping[str, Any], allowed: Sequence[str]) -> None:
    """Raise InvalidOption for an option the planner does not take."""
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        allowed_s = ", ".join(sorted(allowed)) or "(none)"
        raise InvalidOption(
            f"planner {planner!r} does not take option(s) {', '.join(unknown)}; "
            f"its options are: {allowed_s}"
        )


def int_option(name: str, value: Any, *, minimum: int = 0) -> int:
    """An integer option (numpy integers too), or InvalidOption."""
    try:
        n = operator.index(value)
    except TypeError:
        n = None
    if n is None or isinstance(value, bool) or n < minimum:
        raise InvalidOption(f"{name} must be an integer >= {minimum}, got {value!r}")
    return n


def real_option(name: str, value: Any) -> float:
    """A real-number option (numpy floats too, not bools or strings), or InvalidOption."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidOption(f"{name} must be a number, got {value!r}")
    return float(value)


# How Options.__post_init__ checks a field, by the type the CLI parses it with.
_TYPE_CHECKS: dict[Any, Callable[[str, Any], Any]] = {int: int_option, float: real_option}
