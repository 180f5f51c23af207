"""Where a sensor-based robot's moving distance goes: new ground or walking back.

A sensor-based planner's S is its robot's real motion. Part of it is new ground
(each step onto a cell the robot has not stood on before), the rest is walking
back over known cells to reach another front of the search: HD-I does this when
an OPEN node elsewhere in its tree scores a lower q = alpha * m + h than the
nodes beside the robot. :func:`backtracking` splits a motion into the two and
measures each walk back: how long it was and how much h (the distance to the
goal) the robot gained by it. Walks of at most :data:`STEP_BACK` cells are steps
back around the corner of the face the robot follows (along a face square to
the goal direction each new cell is sqrt(2) - 1 = 0.41 farther from the goal
in the grid's metric); longer walks are front switches, to a part of the
tree elsewhere. With q as HD-I scores it, a walk
of length m is worth it when it gains more than about alpha * m of h, so at the
paper's alpha = 0.03 a switch that gains one cell of h may walk some 30 cells.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from hdplan.grid import Cell, Periods, distance

__all__ = ["STEP_BACK", "Backtracking", "backtracking"]

#: Longest walk back [cells] counted as a step back around a corner rather than
#: a front switch: two diagonal steps, the most a robot stepping back from one
#: boundary cell to the next one around a convex corner walks.
STEP_BACK = 3.0


@dataclasses.dataclass(frozen=True)
class Backtracking:
    """A motion split into new ground and walks back.

    Attributes:
      S: The whole moving distance [cells]: sum of the steps' lengths.
      S_new: Length of the steps onto cells the robot had not stood on before.
      S_back: Length of the steps onto cells it had stood on (S = S_new + S_back).
      walks: Length of each walk back (a maximal run of steps onto known cells),
        in order [cells].
      gains: For each walk back: h of the cell where it began minus h of the new
        cell the robot stepped onto after it [cells]; > 0 when the walk brought
        the robot closer to the goal.
    """

    S: float
    S_new: float
    S_back: float
    walks: npt.NDArray[np.float64]
    gains: npt.NDArray[np.float64]

    @property
    def back_share(self) -> float:
        """S_back / S (0 for a motion that never moved)."""
        return self.S_back / self.S if self.S > 0 else 0.0

    @property
    def switches(self) -> int:
        """Front switches: walks back longer than :data:`STEP_BACK`."""
        return int((self.walks > STEP_BACK).sum())

    @property
    def S_switch(self) -> float:
        """Length of the front switches (the rest of S_back is steps back)."""
        return float(self.walks[self.walks > STEP_BACK].sum())

    def row(self) -> dict[str, float | int | None]:
        """The split as flat fields (a sweep row): S_back, steps back and front
        switches with their total length and median length and h gain (None
        without a switch)."""
        far = self.walks > STEP_BACK
        return {
            "S_back": self.S_back,
            "steps_back": len(self.walks) - self.switches,
            "switches": self.switches,
            "S_switch": self.S_switch,
            "switch_walk_median": float(np.median(self.walks[far])) if far.any() else None,
            "switch_gain_median": float(np.median(self.gains[far])) if far.any() else None,
        }


def backtracking(
    motion: Sequence[Cell], goal: Sequence[int], periods: Periods = ()
) -> Backtracking:
    """Split a robot's motion (consecutive neighbour cells) into new ground and walks back.

    Args:
      motion: The cells the robot passed, in order, as :attr:`PlanResult.motion`.
      goal: The goal cell (for h).
      periods: Cells per axis where an axis is circular (as :func:`grid.distance`).

    Returns:
      The split; a walk still going on when the motion ends (it cannot, for a
      motion that ends at the goal, a new cell) has gain measured to its last cell.
    """
    seen: set[Cell] = set()
    s_new = s_back = 0.0
    walks: list[float] = []
    gains: list[float] = []
    walk = 0.0
    began: Cell | None = None
    prev: Cell | None = None
    for cell in motion:
        cell = tuple(int(c) for c in cell)
        if prev is not None:
            step = distance(prev, cell, periods)
            if cell in seen:
                if began is None:
                    began, walk = prev, 0.0
                walk += step
                s_back += step
            else:
                s_new += step
                if began is not None:
                    walks.append(walk)
                    gains.append(distance(began, goal, periods) - distance(cell, goal, periods))
                    began = None
        seen.add(cell)
        prev = cell
    if began is not None and prev is not None:
        walks.append(walk)
        gains.append(distance(began, goal, periods) - distance(prev, goal, periods))
    return Backtracking(
        S=s_new + s_back,
        S_new=s_new,
        S_back=s_back,
        walks=np.asarray(walks, dtype=np.float64),
        gains=np.asarray(gains, dtype=np.float64),
    )
