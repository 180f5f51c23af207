"""The Moving AI maze ``maze512-1-1`` of Table 1: the benchmark folder and its problem."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from hdplan import maps
from hdplan.reproduce._common import BoolGrid
from hdplan.targets import benchmarks_dir

MAZE_NAME = "maze512-1-1.map"


@dataclasses.dataclass(frozen=True)
class MazeProblem:
    """The maze and its chosen scenario.

    Attributes:
      occupancy: (512, 512) bool, True = Obs.
      scenario: The scenario (start, goal, Moving AI's optimal length, bucket).
      index: Its 0-based index in the .scen file.
      count: Problems in the file.
      path: The map file.
    """

    occupancy: BoolGrid
    scenario: maps.Scenario
    index: int
    count: int
    path: Path


def load_maze(folder: Path | None = None) -> MazeProblem | None:
    """The maze ``maze512-1-1`` with its last scenario (of the last, longest bucket).

    Returns:
      None when the map or its ``.scen`` is not in ``folder``.
    """
    d = benchmarks_dir() if folder is None else folder
    p, scen = d / MAZE_NAME, d / f"{MAZE_NAME}.scen"
    if not (p.is_file() and scen.is_file()):
        return None
    problems = maps.load_scenarios(scen)
    return MazeProblem(maps.load(p), problems[-1], len(problems) - 1, len(problems), p)
