"""ArrayWorld's errors tell the user how to fix the array (found by mutation testing)."""

from __future__ import annotations

import numpy as np
import pytest

from hdplan.errors import InvalidProblem
from hdplan.world import ArrayWorld


def test_a_non_boolean_array_is_refused_with_the_conversion_to_use() -> None:
    with pytest.raises(InvalidProblem) as e:
        ArrayWorld(np.zeros((3, 3), dtype=np.uint8))
    assert str(e.value) == (
        "occupancy must be a boolean array (True = Obs), got dtype uint8; "
        "convert it with `occupancy.astype(bool)` or `occupancy > 0`"
    )


def test_array_world_answers_for_flat_and_listed_cells() -> None:
    occ = np.zeros((3, 4), dtype=bool)
    occ[1, 2] = True
    w = ArrayWorld(occ)
    assert w.is_obs_many(np.array([1, 2, 0, 0])).tolist() == [True, False]
    assert w.is_obs_many(np.array([[1, 2], [2, 3]])).dtype == np.bool_
