"""What a cell of a scene's grid means: its mode and the certificate's refinement depth.

The options only, checked, with no MuJoCo import: the command line reads them before
it sets ``MUJOCO_GL`` (``--gl``), which MuJoCo reads once when it is imported. The
certificate itself is :mod:`hdplan.mujoco.certify` (docs/certified.md).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from hdplan.errors import InvalidOption

__all__ = [
    "DEFAULT_LEAF_BITS",
    "MAX_LEAF_BITS",
    "RULE",
    "CellMode",
    "check_cells",
    "check_certify_depth",
    "default_certify_depth",
]

CellMode = Literal["centre", "certified"]

#: Refinement depth of certified cells when none is given: the deepest K that splits a
#: cell into at most 2^DEFAULT_LEAF_BITS = 64 leaves, and at least 1 (m = 2: 3, m = 3:
#: 2, m = 4..6: 1, m = 7: 1). Enough for the shipped arms and Menagerie-style robots
#: to certify their start and goal at the default resolution where their cells are
#: whole-cell Free at all; deeper costs up to 2^m times more checks per failing cell
#: and level (scripts/bench_certify.py).
DEFAULT_LEAF_BITS = 6


def default_certify_depth(ndim: int) -> int:
    """The refinement depth used when none is given, for m planning joints."""
    return max(1, DEFAULT_LEAF_BITS // max(1, ndim))


#: The most leaves one cell may be refined into: 2^(m K) <= 2^MAX_LEAF_BITS.
MAX_LEAF_BITS = 21

#: Names the rule (for cache keys): bump when what "certified" decides changes.
RULE = "pairs-v2"


def check_cells(cells: object) -> CellMode:
    """The cell mode, checked: ``"centre"`` or ``"certified"``.

    Raises:
      InvalidOption: Anything else (the message lists both).
    """
    if cells == "centre":
        return "centre"
    if cells == "certified":
        return "certified"
    raise InvalidOption(
        f"cells must be 'centre' (a cell is Free when its centre is) or 'certified' "
        f"(Free only when the whole cell is), got {cells!r}"
    )


def check_certify_depth(depth: object, ndim: int | None = None) -> int:
    """The refinement depth, checked: an int K >= 0 with 2^(m K) <= 2^MAX_LEAF_BITS.

    Args:
      depth: The depth asked for (None: :func:`default_certify_depth`, which needs
        ndim).
      ndim: m, the number of planning joints (None: only K >= 0 is checked).

    Raises:
      InvalidOption: Not an integer >= 0, or too deep for m joints (the message
        gives the deepest allowed).
    """
    if depth is None:
        if ndim is None:
            raise ValueError("the default certify depth depends on ndim: give it")
        return default_certify_depth(ndim)
    if isinstance(depth, bool) or not isinstance(depth, int | np.integer) or depth < 0:
        raise InvalidOption(
            f"certify depth must be an integer >= 0 (0: no refinement), got {depth!r}"
        )
    k = int(depth)
    if ndim is not None and ndim * k > MAX_LEAF_BITS:
        raise InvalidOption(
            f"certify depth {k} would split a cell of {ndim} joints into 2^{ndim * k} "
            f"pieces; use at most {MAX_LEAF_BITS // ndim} (or a finer resolution)"
        )
    return k
