"""Tests written to kill surviving mutants of the learned path's search
(``planners/refine.py``) and of D* Lite's Python loop (``planners/dstar_loop.py``).

Each test pins a behaviour that a surviving mutant changed and that no other fast
test checked, against a hand-worked expectation or the other twin (compiled against
Python loop); each cites the mutant(s) it kills.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

import numpy as np
import numpy.typing as npt
import pytest

import reference as ref
from conftest import result_fields
from hdplan import Status
from hdplan.kernels import refine as refine_kernel
from hdplan.planners import refine
from hdplan.planners.base import Problem
from hdplan.planners.dstar_lite import plan_dstar_lite
from hdplan.planners.hdi import plan_hdi
from hdplan.planners.refine import refine_path, with_refined_path
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld

TOL = 1e-9
LINE = re.compile(r"refining: ([\d,]+) of the ([\d,]+) known Free cells searched")

Cell = tuple[int, ...]


class FakeClock:
    """Stands in for the ``time`` module of :mod:`hdplan.planners.refine`: every read
    is 10 s after the one before, so every clock read past the first gives a progress
    line (PROGRESS_EVERY is 5 s)."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        self.now += 10.0
        return self.now


def _counts(lines: list[str]) -> list[tuple[int, int]]:
    """(closed, known Free) of each progress line."""
    out = []
    for line in lines:
        m = LINE.match(line)
        assert m is not None, line
        out.append((int(m[1].replace(",", "")), int(m[2].replace(",", ""))))
    return out


def _row(n: int) -> tuple[Problem, Sensor]:
    """A 1 x n corridor, all Free and known (eager): A* from one end to the other pops
    every cell exactly once (each is pushed once, by the cell before it)."""
    occ = np.zeros((1, n), dtype=bool)
    return Problem(occ.shape, (0, 0), (0, n - 1), True), Sensor(ArrayWorld(occ), eager=True)


# -- the learned path (planners/refine.py) ---------------------------------------


def test_progress_lines_come_every_clock_period_with_the_cells_closed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Kills ``refine.x__compiled__mutmut_97`` (the compiled loop's clock read every pop
    for progress alone, 64 / CLOCK_EVERY), ``_98`` (every 65 * CLOCK_EVERY pops) and
    ``refine.x_refine_path__mutmut_168`` (the Python loop's closed count falling).

    On a 1 x 4100 corridor the search pops 4100 times, each pop closing one cell. With
    progress alone, the Python loop reads the clock every CLOCK_EVERY = 64 pops (64
    lines, 64k - 1 cells closed before the k-th), the compiled one every 64 *
    CLOCK_EVERY = 4096 pops (one line, 4095 closed); both find the corridor itself."""
    n = 4100
    problem, sensor = _row(n)
    want = tuple((0, x) for x in range(n))
    lines: dict[bool, list[str]] = {True: [], False: []}
    for fast in (True, False):
        monkeypatch.setattr(refine, "time", FakeClock())
        path = refine_path(problem, sensor, progress=lines[fast].append, compiled=fast)
        assert path == want
    assert _counts(lines[False]) == [(64 * k - 1, n) for k in range(1, 65)]
    assert _counts(lines[True]) == [(4095, n)]


def test_with_refined_path_passes_progress_on(monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills ``refine.x_with_refined_path__mutmut_7`` (progress dropped on the way to
    refine_path): a successful run on a 1 x 200 corridor, refined by the Python loop
    under a clock that moves 10 s a read, reports at pops 64, 128 and 192."""
    occ = np.zeros((1, 200), dtype=bool)
    problem = Problem(occ.shape, (0, 0), (0, 199), True)
    sensor = Sensor(ArrayWorld(occ))
    assert not sensor.is_obs(problem.start)  # as hdplan.plan checks it before planning
    result = plan_hdi(problem, sensor)
    assert result.success
    lines: list[str] = []
    monkeypatch.setattr(refine, "time", FakeClock())
    out = with_refined_path(result, problem, sensor, progress=lines.append, compiled=False)
    assert out.refined_path == tuple((0, x) for x in range(200))
    assert out.P_refined == pytest.approx(199.0, abs=TOL)
    assert _counts(lines) == [(63, 200), (127, 200), (191, 200)]


def test_eight_axes_take_the_compiled_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """Kills ``refine.x_refine_path__mutmut_25`` (``m < MAX_COMPILED_DIM``: 8 axes sent
    to the Python loop). The module's contract: the compiled loop runs for m <= 8.
    On the known 3^8 grid the learned path from corner to corner is the two diagonal
    moves, found by the kernel (called) and by the Python loop (not called)."""
    occ = np.zeros((3,) * 8, dtype=bool)
    problem = Problem(occ.shape, (0,) * 8, (2,) * 8, True)
    sensor = Sensor(ArrayWorld(occ), eager=True)
    calls = []
    search = refine_kernel.search

    def spy(*args: object) -> None:
        calls.append(1)
        search(*args)

    monkeypatch.setattr(refine_kernel, "search", spy)
    want = ((0,) * 8, (1,) * 8, (2,) * 8)
    assert refine_path(problem, sensor, compiled=False) == want
    assert calls == []
    assert refine_path(problem, sensor) == want
    assert calls


def test_compiled_search_from_a_start_that_is_not_the_first_record() -> None:
    """Kills ``refine.x__compiled__mutmut_78`` (the start's heap entry written to row 1
    while the heap holds one row: the search pops row 0, a zero entry for record 0).

    The sensor knows (5, 5) before the corridor from (0, 0) to (0, 3), so the start
    is not record 0 of the store; the learned path is the corridor (hand-worked), in
    both loops."""
    occ = np.zeros((6, 6), dtype=bool)
    sensor = Sensor(ArrayWorld(occ))
    sensor.sense([(5, 5)])
    row = [(0, 0), (0, 1), (0, 2), (0, 3)]
    sensor.sense(row)
    problem = Problem(occ.shape, (0, 0), (0, 3), True)
    assert refine_path(problem, sensor, compiled=False) == tuple(row)
    assert refine_path(problem, sensor) == tuple(row)
    flat = Sensor(ArrayWorld(occ))
    flat.flat_store()
    flat.sense([(5, 5), *row])
    assert refine_path(problem, flat) == tuple(row)


def test_compiled_search_grows_its_heap() -> None:
    """Kills ``refine.x__compiled__mutmut_198`` (no grown heap when the kernel asks for
    room). A wall at x = 12 of a known 24^3 grid, open only along y = 0 and z = 0,
    between start and goal: A* holds over 1,600 entries at once (the first heap has
    1,024 rows). The path is the Python loop's, cell for cell, and as long as the
    shortest path (hand-worked): through the opening cell (12, 0, 12), 3 diagonal and
    9 straight moves on each side, 18 + 6 sqrt(2)."""
    n = 24
    occ = np.zeros((n, n, n), dtype=bool)
    occ[12, 1:, 1:] = True
    s, g = (9, 12, 12), (15, 12, 12)
    problem = Problem(occ.shape, s, g, True)
    sensor = Sensor(ArrayWorld(occ), eager=True)
    path = refine_path(problem, sensor)
    assert path == refine_path(problem, sensor, compiled=False)
    assert len(path) == 25 and (12, 0, 12) in path
    assert ref.length(list(path)) == pytest.approx(18 + 6 * np.sqrt(2), abs=1e-9)


def test_huge_grid_learned_path_crosses_the_seam() -> None:
    """Kills ``refine.xǁ_DictIndexǁ__init____mutmut_5`` (the fallback index without
    the grid's shape: it cannot wrap a neighbour across the seam).

    On a 2^63-cell grid (linear ids overflow int64: the dict index) whose first axis
    is circular, the known Free cells are a row across the seam; the learned path
    from x = 1 to x = N - 2 is the 3 moves through x = 0 and N - 1 (hand-worked)."""
    big = 1 << 21

    class Huge:
        shape = (big,) * 3

        def is_obs_many(self, cells: npt.ArrayLike) -> npt.NDArray[np.bool_]:
            return np.zeros(len(np.asarray(cells).reshape(-1, 3)), dtype=bool)

    periodic = (True, False, False)
    sensor = Sensor(Huge(), periodic=periodic)
    row = [(x % big, 2, 2) for x in range(-3, 3)]
    sensor.sense(row)
    problem = Problem(Huge.shape, (1, 2, 2), (big - 2, 2, 2), True, periodic=periodic)
    want = ((1, 2, 2), (0, 2, 2), (big - 1, 2, 2), (big - 2, 2, 2))
    assert refine_path(problem, sensor) == want
    assert refine_path(problem, sensor, compiled=False) == want


# -- D* Lite's Python loop (planners/dstar_loop.py) ------------------------------


def _neighbourhood(c: Cell, shape: tuple[int, ...]) -> Iterator[Cell]:
    """c and its 8 neighbours on a grid whose axis 0 is circular, axis 1 not."""
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            y = c[1] + dy
            if 0 <= y < shape[1]:
                yield ((c[0] + dx) % shape[0], y)


def test_dstar_sees_an_obstacle_far_ahead_on_its_plan() -> None:
    """Kills ``dstar_loop.xǁDStarLiteRunǁblocks_plan__mutmut_41`` (the walk along the
    plan cut after half as many steps) and ``cell__mutmut_6`` (flat ids decoded 2 cells
    off on every axis).

    A 5 x 31 Free map with one Obs cell at (2, 21) on the straight line from (2, 0)
    to (2, 30); look-ahead 20. From (2, 1) the look-ahead reaches (2, 21), 20 moves
    down the plan: one hit, there. The robot drives around it (legal moves only);
    the compiled run (the kernel) says the same."""
    occ = np.zeros((5, 31), dtype=bool)
    occ[2, 21] = True
    problem = Problem(occ.shape, (2, 0), (2, 30), True, time_limit=30.0)
    runs = []
    for fast in (False, True):
        r = plan_dstar_lite(problem, Sensor(ArrayWorld(occ)), lookahead=20, compiled=fast)
        assert r.status is Status.SUCCESS
        assert r.hit_nodes == ((2, 1),)
        assert r.motion[0] == (2, 0) and r.motion[-1] == (2, 30)
        assert ref.first_illegal_move(occ, list(r.motion), True) is None
        assert r.S == pytest.approx(ref.length(r.motion), abs=1e-6)
        runs.append(result_fields(r))
    assert runs[0] == runs[1]


def test_dstar_look_ahead_goes_the_short_way_round() -> None:
    """Kills ``dstar_loop.xǁDStarLiteRunǁsense_at__mutmut_35`` (the look-ahead sensed
    without the circular axes: toward the goal the long way) and ``cell__mutmut_6``.

    On an empty 20 x 5 map, axis 0 circular, from (1, 2) to (17, 2) the short way is
    4 moves across the seam. With look-ahead 3 every cell sensed lies next to the
    robot's motion (the segment toward the goal runs along it): exactly the
    neighbourhoods of the 5 cells, 21 cells; (3, 2) and (4, 2), 2-3 cells the long
    way, are never sensed."""
    occ = np.zeros((20, 5), dtype=bool)
    periodic = (True, False)
    problem = Problem(occ.shape, (1, 2), (17, 2), True, periodic=periodic, time_limit=30.0)
    sensor = Sensor(ArrayWorld(occ), periodic=periodic)
    r = plan_dstar_lite(problem, sensor, lookahead=3, compiled=False)
    assert r.status is Status.SUCCESS
    assert r.motion == ((1, 2), (0, 2), (19, 2), (18, 2), (17, 2))
    want = {n for c in r.motion for n in _neighbourhood(c, occ.shape)}
    assert set(sensor.sensed) == want and r.checks == len(want) == 21


def test_dstar_run_wraps_cells_itself() -> None:
    """Kills ``dstar_loop.xǁDStarLiteRunǁsense_at__mutmut_8`` (the robot's neighbours
    not wrapped across the seam: off-grid cells, which a sensor reads as Obs).

    D* Lite wraps every cell it senses on the problem's circular axes, so a sensor
    that does not know the axes are circular gives the same run as one that does:
    the 4 moves across the seam (hand-worked), field for field, the same cells sensed."""
    occ = np.zeros((20, 5), dtype=bool)
    periodic = (True, False)
    problem = Problem(occ.shape, (1, 2), (17, 2), True, periodic=periodic, time_limit=30.0)
    runs = []
    for per in (periodic, ()):
        sensor = Sensor(ArrayWorld(occ), periodic=per)
        r = plan_dstar_lite(problem, sensor, lookahead=1, compiled=False)
        assert r.motion == ((1, 2), (0, 2), (19, 2), (18, 2), (17, 2))
        runs.append((result_fields(r), set(sensor.sensed)))
    assert runs[0] == runs[1]
