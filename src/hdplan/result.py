"""The one result type every planner returns, and its status."""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from hdplan.grid import Cell


class Status(enum.Enum):
    """How a planning run ended."""

    SUCCESS = "success"
    NO_PATH = "no_path"
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    EXPANSION_LIMIT = "expansion_limit"
    TIME_LIMIT = "time_limit"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.SUCCESS: "reached the goal",
    Status.NO_PATH: "no path exists between start and goal",
    Status.INVALID_START: "the start cell is Obs",
    Status.INVALID_GOAL: "the goal cell is Obs",
    Status.EXPANSION_LIMIT: "stopped at the expansion limit before reaching the goal",
    Status.TIME_LIMIT: "stopped at the time limit before reaching the goal",
}


class HasStatus:
    """``success`` and ``message`` of a result that has a :class:`Status` (hdplan's
    planners and OMPL's peers alike)."""

    status: Status

    @property
    def success(self) -> bool:
        return self.status is Status.SUCCESS

    @property
    def message(self) -> str:
        return self.status.message


class FlatCells(Sequence[Cell]):
    """Cells held as flat C-order ids of a grid and made tuples only when read: a
    compiled search's visited cells (N of them: 126,636 on maze512 for A*), so that
    a run pays nothing for them unless they are looked at.

    It reads as the tuple of its cells: indexing, slicing (a tuple), iteration,
    ``len``, ``in``, ``+``; it compares equal to that tuple (and to another
    FlatCells of the same cells), hashes, prints and pickles as it, and
    ``np.asarray`` gives the (n, m) int64 array of its cells.

    Args:
      ids: Flat C-order ids in a grid of this shape (copied, read-only).
      shape: Cells per axis.
    """

    __slots__ = ("_cells", "_ids", "_shape")

    def __init__(self, ids: npt.ArrayLike, shape: Sequence[int]) -> None:
        self._ids = np.array(ids, dtype=np.int64)
        self._ids.setflags(write=False)
        self._shape = tuple(int(n) for n in shape)
        self._cells: tuple[Cell, ...] | None = None

    @property
    def cells(self) -> tuple[Cell, ...]:
        """The tuple of the cells (made on first use, then kept)."""
        if self._cells is None:
            axes = np.unravel_index(self._ids, self._shape)
            self._cells = tuple(zip(*(a.tolist() for a in axes), strict=True))
        return self._cells

    @property
    def ids(self) -> npt.NDArray[np.int64]:
        """The flat ids (read-only)."""
        return self._ids

    def __len__(self) -> int:
        return len(self._ids)

    @overload
    def __getitem__(self, i: int) -> Cell: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[Cell, ...]: ...
    def __getitem__(self, i: int | slice) -> Cell | tuple[Cell, ...]:
        return self.cells[i]

    def __iter__(self) -> Iterator[Cell]:
        return iter(self.cells)

    def __contains__(self, cell: object) -> bool:
        return cell in self.cells

    def __eq__(self, other: object) -> bool:
        if isinstance(other, FlatCells):
            if self._shape == other._shape:
                return bool(np.array_equal(self._ids, other._ids))
            return self.cells == other.cells
        if isinstance(other, tuple):
            return self.cells == other
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.cells)

    def __add__(self, other: object) -> tuple[Cell, ...]:
        if isinstance(other, tuple | FlatCells):
            return self.cells + tuple(other)
        return NotImplemented

    def __radd__(self, other: object) -> tuple[Cell, ...]:
        if isinstance(other, tuple):
            return other + self.cells
        return NotImplemented

    def __repr__(self) -> str:
        return repr(self.cells)

    def __reduce__(self) -> tuple[Any, ...]:
        return (FlatCells, (self._ids, self._shape))

    def __copy__(self) -> FlatCells:
        return self  # immutable

    def __deepcopy__(self, memo: dict[int, Any]) -> FlatCells:
        return self

    def __array__(self, dtype: Any = None, copy: bool | None = None) -> npt.NDArray[Any]:
        out = np.stack(np.unravel_index(self._ids, self._shape), axis=1).astype(np.int64)
        return out if dtype is None else out.astype(dtype)


@dataclasses.dataclass(frozen=True)
class PlanResult(HasStatus):
    """What a planner returns, measured as the paper measures it (docs/design.md, 4).

    Attributes:
      planner: Registry name of the planner ("bf", "astar", "class1", "hdi").
      options: The planner's options as used (alpha, lookahead, direction...).
      status: How the run ended.
      start, goal: The problem's cells.
      path: The selected path, start to goal; empty unless successful.
      motion: Every cell the robot passed, in order, consecutive cells neighbours.
        Sensor-based planners (Class1, HD-I): its real motion, backtracking
        included. Model-based planners (BF, A*): the path it executes after
        planning on the model; S measures the imagined visit of expanded nodes.
      visited: The N visited cells, in first-visit order: a tuple, or for the
        compiled A*/BF a :class:`FlatCells`, which reads and compares as that tuple.
      N: Visited nodes (docs/design.md, 4).
      S: Sum of moving distances [cells]: S_route for Class1 and HD-I (their
        real motion), S_lb for BF and A* (as the paper reports them).
      S_lb: Straight-segment lower bound: sum of d(v_i, v_i+1) over the visits.
      S_route: The visits travelled along the search tree through known Free cells.
      P: Length of the selected path [cells]; 0 when there is none.
      checks: Collision checks: distinct in-grid cells sensed.
      hits: Number of hit nodes (sensor-based planners; 0 for BF and A*).
      hit_nodes, leave_nodes: The hit and leave cells, in order.
      expansions: Nodes moved to CLOSED (re-expansions counted).
      wall_time: Planning time [s], including sensing; not the compilation of the
        planning kernels or their loading from numba's disk cache (startup_time).
      sensing: "lazy" (cells checked as sensed) or "eager" (whole grid first).
      corner_cutting: The movement rule used.
      shape: Cells per axis of the map.
      refined_path: The learned path (``refine=True``): the shortest path from
        start to goal through cells the robot sensed as Free, found after the run
        with no new check (:mod:`hdplan.planners.refine`); empty when not asked for.
      P_refined: Its length [cells] (<= P), or None when not asked for.
      startup_time: Seconds this call spent compiling hdplan's kernels or loading
        them from numba's disk cache (the first call of a process), apart from
        wall_time.
      refine_time: Seconds the learned path's search took (``refine=True``), apart
        from wall_time; None when not asked for.
    """

    planner: str
    options: dict[str, Any]
    status: Status
    start: Cell
    goal: Cell
    path: tuple[Cell, ...]
    motion: tuple[Cell, ...]
    visited: tuple[Cell, ...] | FlatCells
    N: int
    S: float
    S_lb: float
    S_route: float
    P: float
    checks: int
    hits: int
    hit_nodes: tuple[Cell, ...]
    leave_nodes: tuple[Cell, ...]
    expansions: int
    wall_time: float
    sensing: str
    corner_cutting: bool
    shape: tuple[int, ...]
    refined_path: tuple[Cell, ...] = ()
    P_refined: float | None = None
    startup_time: float = 0.0
    refine_time: float | None = None

    def summary(self) -> str:
        """One line for humans."""
        head = f"{self.planner}: {self.status.value}"
        refined = "" if self.P_refined is None else f" P_refined={self.P_refined:.1f}"
        return (
            f"{head} N={self.N} S={self.S:.1f} (S_lb={self.S_lb:.1f}, "
            f"S_route={self.S_route:.1f}) P={self.P:.1f}{refined} checks={self.checks} "
            f"hits={self.hits} time={self.wall_time:.3f}s"
            + (f" startup={self.startup_time:.3f}s" if self.startup_time >= 0.0005 else "")
        )

    def outcome(self) -> dict[str, Any]:
        """Every field but the clocks (``wall_time``, ``startup_time``, ``refine_time``):
        what two runs of the same search share, bit for bit (the identity tests and
        benchmarks compare the compiled and Python paths by it)."""
        out = dataclasses.asdict(self)
        for clock in ("wall_time", "startup_time", "refine_time"):
            del out[clock]
        return out

    def metrics(self) -> dict[str, Any]:
        """The paper's measures as a flat row: status, N, S, S_lb, S_route, P, checks, hits."""
        return {
            "status": self.status.value,
            "N": self.N,
            "S": self.S,
            "S_lb": self.S_lb,
            "S_route": self.S_route,
            "P": self.P,
            "checks": self.checks,
            "hits": self.hits,
        }

    def to_dict(self, *, cells: bool = True) -> dict[str, Any]:
        """A JSON-ready dict. With ``cells=False`` the cell lists are left out."""
        out: dict[str, Any] = {
            "planner": self.planner,
            "options": dict(self.options),
            "status": self.status.value,
            "success": self.success,
            "message": self.message,
            "start": list(self.start),
            "goal": list(self.goal),
            "N": self.N,
            "S": self.S,
            "S_lb": self.S_lb,
            "S_route": self.S_route,
            "P": self.P,
            "P_refined": self.P_refined,
            "checks": self.checks,
            "hits": self.hits,
            "expansions": self.expansions,
            "wall_time": self.wall_time,
            "startup_time": self.startup_time,
            "refine_time": self.refine_time,
            "sensing": self.sensing,
            "corner_cutting": self.corner_cutting,
            "shape": list(self.shape),
        }
        if cells:
            out["path"] = [list(c) for c in self.path]
            out["motion"] = [list(c) for c in self.motion]
            out["visited"] = [list(c) for c in self.visited]
            out["hit_nodes"] = [list(c) for c in self.hit_nodes]
            out["leave_nodes"] = [list(c) for c in self.leave_nodes]
            out["refined_path"] = [list(c) for c in self.refined_path]
        return out

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> PlanResult:
        """Inverse of :meth:`to_dict` (with cells)."""

        def cells(key: str) -> tuple[Cell, ...]:
            return tuple(tuple(int(x) for x in c) for c in d.get(key, ()))

        return cls(
            planner=str(d["planner"]),
            options=dict(d.get("options", {})),
            status=Status(d["status"]),
            start=tuple(int(x) for x in d["start"]),
            goal=tuple(int(x) for x in d["goal"]),
            path=cells("path"),
            motion=cells("motion"),
            visited=cells("visited"),
            N=int(d["N"]),
            S=float(d["S"]),
            S_lb=float(d["S_lb"]),
            S_route=float(d["S_route"]),
            P=float(d["P"]),
            checks=int(d["checks"]),
            hits=int(d["hits"]),
            hit_nodes=cells("hit_nodes"),
            leave_nodes=cells("leave_nodes"),
            expansions=int(d["expansions"]),
            wall_time=float(d["wall_time"]),
            sensing=str(d["sensing"]),
            corner_cutting=bool(d["corner_cutting"]),
            shape=tuple(int(x) for x in d["shape"]),
            refined_path=cells("refined_path"),
            P_refined=None if d.get("P_refined") is None else float(d["P_refined"]),
            startup_time=float(d.get("startup_time", 0.0)),
            refine_time=None if d.get("refine_time") is None else float(d["refine_time"]),
        )
