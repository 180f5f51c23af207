"""Numbers typed as text, read strictly: ASCII digits only.

Python's ``int()`` and ``float()`` accept any Unicode decimal digit (``int("٣")``
is 3, ``float("\\uff11")`` is 1.0), spaces and underscores (``int("1_000")``). A
number a user types on the command line, in a map header or in a cell list must
be plain ASCII: ``-12``, ``+3``, ``0.5``, ``1e-3``, ``nan``, ``inf``. Everything that
reads numbers from text for the CLI, the maps and the targets goes through
:func:`parse_int` and :func:`parse_float`.
"""

from __future__ import annotations

import re

_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
    re.IGNORECASE,
)

# The longest integer read from text [digits]: more is never a cell, size or seed
# (and Python refuses to read integers of more than 4300 digits anyway).
MAX_INT_DIGITS = 100


def parse_int(text: str) -> int:
    """An integer of ASCII digits with an optional sign (surrounding spaces allowed).

    Raises:
      ValueError: Anything else (Unicode digits, underscores, a fraction, more than
        :data:`MAX_INT_DIGITS` digits).
    """
    s = text.strip()
    if not _INT.fullmatch(s) or len(s.lstrip("+-")) > MAX_INT_DIGITS:
        raise ValueError(f"invalid integer {text!r} (ASCII digits only)")
    return int(s)


def parse_float(text: str) -> float:
    """A decimal number of ASCII digits (``1``, ``-0.5``, ``2e-3``, ``nan``, ``inf``).

    Non-finite values are read; callers that need a finite number check it.

    Raises:
      ValueError: Anything else (Unicode digits, underscores, hexadecimal).
    """
    s = text.strip()
    if not _FLOAT.fullmatch(s):
        raise ValueError(f"invalid number {text!r} (ASCII digits only)")
    return float(s)
