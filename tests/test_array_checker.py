"""Array worlds read by the compiled loops themselves (hdplan.mujoco.native.array_checker).

The lazy A*, BF and HD-I kernels look an :class:`hdplan.world.ArrayWorld`'s cells up in
its array instead of coming back to Python to sense them. The reference is the same
array behind a plain :class:`hdplan.World` (only ``is_obs_many``), which the kernels
must ask through Python: every field of the result, the checks and the cells sensed
in order must be the same.
"""

from __future__ import annotations

import pickle

import numpy as np
import numpy.typing as npt
import pytest

import hdplan
from hdplan.sensing import Sensor
from hdplan.world import ArrayWorld


class PlainArray:
    """The array as a world with no compiled checker (the Python sensing path)."""

    def __init__(self, occ: npt.NDArray[np.bool_]) -> None:
        self._w = ArrayWorld(occ)
        self.shape = self._w.shape
        self.asked: list[tuple[int, ...]] = []
        self.calls = 0

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        self.calls += 1
        self.asked.extend(tuple(int(x) for x in c) for c in np.asarray(cells))
        return self._w.is_obs_many(cells)


class CountingArray(ArrayWorld):
    """An ArrayWorld that counts the Python calls of is_obs_many."""

    calls = 0

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> npt.NDArray[np.bool_]:
        CountingArray.calls += 1
        return super().is_obs_many(cells)


def _problem(
    shape: tuple[int, ...], seed: int
) -> tuple[np.ndarray, tuple[int, ...], tuple[int, ...]]:
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < 0.3
    s, g = (0,) * len(shape), tuple(n - 1 for n in shape)
    occ[s] = occ[g] = False
    return occ, s, g


def _fields(r: hdplan.PlanResult) -> tuple[object, ...]:
    return (r.status, r.path, r.motion, tuple(r.visited), r.N, r.S, r.P, r.checks)


@pytest.mark.parametrize("planner", ["astar", "bf", "hdi"])
@pytest.mark.parametrize(
    ("shape", "seed"), [((40, 40), 1), ((30, 25), 2), ((12, 14, 10), 3), ((7, 6, 7, 6), 4)]
)
def test_kernels_read_the_array_as_python_senses_it(
    planner: str, shape: tuple[int, ...], seed: int
) -> None:
    occ, s, g = _problem(shape, seed)
    plain = PlainArray(occ)
    want = hdplan.plan(plain, s, g, planner=planner)
    CountingArray.calls = 0
    world = CountingArray(occ)
    sensor = Sensor(world)
    got = hdplan.plan(world, s, g, planner=planner)
    assert _fields(got) == _fields(want)
    assert got.checks == len(plain.asked) == len(set(plain.asked))
    # The kernels read the array themselves: A*/BF ask Python about no cell (the
    # endpoint checks aside); HD-I still senses its straight moves toward the goal
    # from Python, one cell at a time, but its expansions' neighbourhoods in the kernel.
    if planner == "hdi":
        assert CountingArray.calls < plain.calls
    else:
        assert CountingArray.calls <= 2 < plain.calls
    assert sensor.checks == 0  # a sensor of its own is untouched by the plan's


@pytest.mark.parametrize("planner", ["astar", "bf", "hdi"])
def test_sensed_cells_in_the_python_order(planner: str) -> None:
    """The cells the kernel looked up, in order, are those the Python path asked."""
    from hdplan.planners.base import Problem

    occ, s, g = _problem((25, 25, 25), 5)
    problem = Problem(shape=occ.shape, start=s, goal=g)
    spec = hdplan.PLANNERS[planner]
    plain = PlainArray(occ)
    spec.run(problem, Sensor(plain))  # the planner's own entry: no endpoint checks
    sensor = Sensor(ArrayWorld(occ))
    spec.run(problem, sensor)
    ids = sensor.flat_store().keys[: sensor.checks]
    got = [tuple(int(x) for x in np.unravel_index(int(i), occ.shape)) for i in ids]
    assert len(got) == len(plain.asked) > 50
    assert got == plain.asked


def test_non_contiguous_arrays_and_copies() -> None:
    occ, s, g = _problem((30, 30, 30), 6)
    fortran = np.asfortranarray(occ)
    strided = np.zeros((60, 30, 30), dtype=bool)
    strided[::2] = occ
    view = strided[::2]
    want = _fields(hdplan.plan(PlainArray(occ), s, g, planner="astar"))
    for arr in (fortran, view):
        assert _fields(hdplan.plan(arr, s, g, planner="astar")) == want
    world = ArrayWorld(occ)
    world.compiled_checker()
    copy = pickle.loads(pickle.dumps(world))
    assert _fields(hdplan.plan(copy, s, g, planner="astar")) == want


def test_the_array_lookup_is_the_array() -> None:
    """check_cells on an ARRAY checker against numpy indexing, every cell of a grid."""
    from hdplan.mujoco.native import array_checker, check_cells

    occ, _, _ = _problem((5, 7, 3, 4), 7)
    ck = array_checker(occ)
    cells = np.argwhere(np.ones(occ.shape, dtype=bool)).astype(np.int64)
    out = np.zeros(len(cells), dtype=np.bool_)
    check_cells(ck.ints, ck.floats, ck.qpos, ck.occ, cells, len(cells), out)
    assert np.array_equal(out, occ[tuple(cells.T)])
