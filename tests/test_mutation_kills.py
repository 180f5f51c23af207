"""Tests written to kill surviving mutants of the mutation run (tests/mutation/REPORT.md).

Each test pins a behaviour that a surviving mutant changed and that no other fast test
checked; each cites the mutant(s) it kills.
"""

from __future__ import annotations

import numpy as np
import pytest

from hdplan.mujoco.native import ARRAY, ENABLED, QADR, CompiledChecker
from hdplan.world import ArrayWorld


def test_array_world_occupancy_is_a_read_only_view() -> None:
    """Kills ``world.ArrayWorld.occupancy__mutmut_3`` (the view left writeable)."""
    occ = np.zeros((4, 5), dtype=bool)
    occ[1, 2] = True
    view = ArrayWorld(occ).occupancy()
    assert np.array_equal(view, occ) and not view.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        view[0, 0] = True
    assert not occ[0, 0]


def test_array_world_builds_its_compiled_checker_once_from_its_cells() -> None:
    """Kills ``world.ArrayWorld.compiled_checker__mutmut_1`` and ``_2`` (no checker,
    or a fresh one each call): one checker, kept, that looks up exactly these cells
    in C order (a Fortran-ordered map is copied once)."""
    rng = np.random.default_rng(5)
    occ = np.asfortranarray(rng.random((3, 4, 5)) < 0.3)
    world = ArrayWorld(occ)
    checker = world.compiled_checker()
    assert isinstance(checker, CompiledChecker) and world.compiled_checker() is checker
    assert checker.ints[ENABLED] == ARRAY
    assert list(checker.ints[QADR:]) == [20, 5, 1]  # C-order strides of (3, 4, 5)
    assert np.array_equal(checker.occ.reshape(occ.shape), occ.astype(np.uint8))
