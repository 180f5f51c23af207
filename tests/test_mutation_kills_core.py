"""Tests written to kill surviving mutants of grid.py, sensing.py and mujoco/bound.py
(tests/mutation/REPORT.md).

Each test pins a behaviour that a surviving mutant changed and that no other fast test
checked, against a hand-worked value or an independent count; each cites the
mutant(s) it kills.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
import pytest

from hdplan.errors import InvalidProblem
from hdplan.grid import check_grid_size, difference, distance
from hdplan.mujoco.bound import cell_levels, worst_work
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld

# -- grid.check_grid_size: the message of a grid too large to address ----------------


def _grid_size_message(shape: tuple[int, ...], hint: str = "") -> str:
    with pytest.raises(InvalidProblem) as err:
        check_grid_size(shape, hint)
    return str(err.value)


def test_grid_size_message_counts_every_cell_of_a_mixed_shape() -> None:
    """Kills ``grid.x_check_grid_size__mutmut_10`` (cells counted from shape[1], not
    shape[0]) and ``_23`` ("X" between the sizes): 2 * 2^31 * 2^32 = 2^64 cells, by
    hand, and the shape written with a lower-case x."""
    shape = (2, 1 << 31, 1 << 32)
    assert _grid_size_message(shape) == (
        "the grid 2x2147483648x4294967296 has 2^64 cells, too many to address with 64-bit integers"
    )


def test_grid_size_message_writes_a_cube_as_a_power_and_appends_only_a_given_hint() -> None:
    """Kills ``grid.x_check_grid_size__mutmut_20`` (the power form for two sizes
    instead of one) and ``_31`` (the "; " separator written without a hint): a 30-joint
    arm at 128 cells per joint is 128^30 = 2^210 cells."""
    shape = (128,) * 30
    assert _grid_size_message(shape) == (
        "the grid 128^30 has 2^210 cells, too many to address with 64-bit integers"
    )
    assert _grid_size_message(shape, "use fewer cells") == (
        "the grid 128^30 has 2^210 cells, too many to address with 64-bit integers; use fewer cells"
    )
    # Two distinct sizes are written out in full, not as a power.
    assert _grid_size_message((4, 1 << 31, 1 << 31, 4)).startswith(
        "the grid 4x2147483648x2147483648x4 has 2^66 cells"
    )


# -- grid.difference / grid.distance: cells of different dimensions ------------------


@pytest.mark.parametrize("periods", [(), (5, 0, 0)])
def test_difference_refuses_cells_of_different_dimensions(periods: tuple[int, ...]) -> None:
    """Kills ``grid.x_difference__mutmut_9`` (plain axes) and ``_24`` (circular axes):
    without ``strict=True`` a 2-D cell against a 3-D one is silently cut to 2 axes."""
    assert difference((1, 2, 3), (4, 0, 3), periods) == ((3, -2, 0) if not periods else (-2, -2, 0))
    with pytest.raises(ValueError, match="zip"):
        difference((1, 2), (4, 0, 3), periods)
    with pytest.raises(ValueError, match="zip"):
        difference((1, 2, 3), (4, 0), periods)


def test_distance_on_circular_axes_refuses_cells_of_different_dimensions() -> None:
    """Kills ``grid.x_distance__mutmut_19``: on a map with circular axes, a 2-D cell
    against a 3-D one is an error, not the distance over the first two axes. By hand:
    axis 0 (period 5) |0 - 4| = 4 -> 1 the short way; axes 1, 2 differ by 2 and 0:
    sorted (2, 1, 0) -> 1 * (2 - 1) + sqrt(2) * (1 - 0)."""
    periods = (5, 0, 0)
    assert distance((0, 0, 3), (4, 2, 3), periods) == pytest.approx(1 + math.sqrt(2), abs=1e-12)
    with pytest.raises(ValueError, match="zip"):
        distance((0, 0), (4, 2, 3), periods)


# -- sensing.Sensor ------------------------------------------------------------------


class _RecordingWorld:
    """A plain world (no batch shortcuts) that records the dtype of every query."""

    def __init__(self, occ: npt.NDArray[np.bool_]) -> None:
        self._occ = occ
        self.dtypes: list[np.dtype[np.generic]] = []

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(self._occ.shape)

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        self.dtypes.append(cells.dtype)
        return np.asarray(self._occ[tuple(np.asarray(cells).T)], dtype=bool)


def test_sensor_hands_the_world_intp_cells_whatever_ints_the_caller_used() -> None:
    """Kills ``sensing.Sensor._is_obs_dict__mutmut_20`` and ``_sense_dict__mutmut_13``
    (the cells passed on without ``dtype=np.intp``): the World protocol takes (n, m)
    intp cells, also when a planner's cells hold numpy int32 indices (cells of an
    int32 array); the answers are the map's."""
    rng = np.random.default_rng(11)
    occ = rng.random((6, 7)) < 0.4
    world = _RecordingWorld(occ)
    sensor = Sensor(world)
    cells = [(np.int32(i), np.int32(j)) for i, j in [(0, 0), (2, 3), (5, 6), (4, 1)]]
    assert sensor.is_obs(cells[0]) == bool(occ[0, 0])
    sensor.sense(cells[1:])
    assert world.dtypes == [np.dtype(np.intp), np.dtype(np.intp)]
    for i, j in [(0, 0), (2, 3), (5, 6), (4, 1)]:
        assert sensor.known((i, j)) == bool(occ[i, j])
    assert sensor.checks == 4


def test_sensor_on_flat_ids_senses_a_batch_once_and_counts_in_grid_cells() -> None:
    """Kills ``sensing.Sensor.sense__mutmut_13`` (``flat_ids(None)``): after
    :meth:`Sensor.flat_store`, ``sense`` classifies every new in-grid cell of the batch
    as the map says, outside cells are Obs for free, and each distinct in-grid cell is
    one check (counted by hand with a set)."""
    rng = np.random.default_rng(3)
    occ = rng.random((5, 6, 4)) < 0.35
    sensor = Sensor(ArrayWorld(occ))
    sensor.is_obs((0, 0, 0))
    sensor.flat_store()
    batch = [tuple(int(x) for x in rng.integers(-1, 7, size=3)) for _ in range(40)] + [
        (0, 0, 0),
        (4, 5, 3),
    ]
    sensor.sense(batch)
    inside = {c for c in batch if all(0 <= x < n for x, n in zip(c, occ.shape, strict=True))}
    assert sensor.checks == len(inside | {(0, 0, 0)})
    for c in batch:
        want = bool(occ[c]) if c in inside else True
        assert sensor.known(c) is want
        assert sensor.is_obs(c) is want
    assert sensor.checks == len(inside | {(0, 0, 0)})  # all answered from the store


# -- mujoco.bound: the refinement's worst-case work ----------------------------------


def _refinement_cells(m: int, depth: int) -> int:
    """Brute force: the cell, and each child (one of 2^m sign vectors) of every cell
    of the level above, down to ``depth`` levels."""
    level: list[tuple[tuple[float, ...], ...]] = [()]
    total = 1
    for _ in range(depth):
        level = [(*c, s) for c in level for s in itertools.product((-1.0, 1.0), repeat=m)]
        total += len(level)
    return total


@pytest.mark.parametrize(("m", "depth"), [(1, 0), (2, 1), (2, 2), (2, 3), (3, 2), (4, 1)])
def test_worst_work_counts_the_cell_and_every_child_down_to_the_depth(m: int, depth: int) -> None:
    """Kills ``mujoco.bound.x_worst_work__mutmut_4`` (``1 >>``), ``_5`` (``2 <<``)
    and ``_10`` (the depth ignored): the number of certificates of a cell refined
    ``depth`` levels, counted by enumerating the children (2-D, 2 levels: 1 + 4 + 16)."""
    assert worst_work(m, depth) == _refinement_cells(m, depth)


def test_cell_levels_halve_the_width_per_level_and_split_calls_by_the_worst_work() -> None:
    """Kills ``mujoco.bound.x_worst_work__mutmut_4``, ``_5`` and ``_10`` through
    ``cell_levels``'s step (``cell_levels__mutmut_34``, the chords without
    ``dtype=np.float64``, is equivalent: they are Python floats, float64 by default):
    2 joints, 2 levels, at most 4096 certificates a call: 4096 // 21 = 195 cells; half
    widths 0.4, 0.2, 0.1 and 4, 2, 1 rad; chords 2 sin(δ/2), δ capped at π (4 rad ->
    the chord 2)."""
    chords, halves, signs, step = cell_levels(np.array([0.4, 4.0]), 2, 4096)
    assert step == 195
    assert cell_levels(np.array([0.4, 4.0]), 2, 10)[3] == 1  # at least one cell a call
    np.testing.assert_allclose(halves, [[0.4, 4.0], [0.2, 2.0], [0.1, 1.0]], rtol=0, atol=1e-15)
    want = [[2 * math.sin(0.2), 2.0], [2 * math.sin(0.1), 2 * math.sin(1.0)]]
    want.append([2 * math.sin(0.05), 2 * math.sin(0.5)])
    np.testing.assert_allclose(chords, want, rtol=0, atol=1e-15)
    assert chords.dtype == np.float64 and chords.flags.c_contiguous
    assert signs.tolist() == [[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]]
