"""The ``hdplan`` command: plan, compare, sample, sweep, render, view, simulate, scenes.

Every bad input ends with a one- or two-line message on stderr and exit status 2,
without a traceback (``--debug`` shows one). The parser is :mod:`hdplan.cli.parser`;
each command family has its module (``plan``, ``simulate``, ``view``, ``scenes``,
``sweep``, ``worker``); :mod:`hdplan.cli.command` runs a command in this process.
Importing this package imports nothing heavy (not numpy, numba or ``mujoco``, whose
MUJOCO_GL and ``--gl`` are read when it is first imported): the command run from a
shell first looks for a warm worker of the same installation and environment
(``hdplan worker start``, :mod:`hdplan.worker`), and runs here only when there is none.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hdplan.cli.command import EXIT_ERROR, EXIT_NO_PATH, _parser, _warn, build_parser

__all__ = ["EXIT_ERROR", "EXIT_NO_PATH", "_parser", "_warn", "build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``hdplan`` command; return its exit status (0, 1: no path, 2: error).

    Called without ``argv`` (the ``hdplan`` script, ``python -m hdplan``), the command
    goes to a warm worker when one serves this installation and environment
    (:func:`hdplan.worker.client.served`); a call with ``argv`` always runs here.
    """
    if argv is None:
        from hdplan.worker.client import served

        status = served()
        if status is not None:
            return status
    from hdplan.cli.command import main as run_here

    return run_here(argv)


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("hdplan.cli.command"), name)
    raise AttributeError(f"module 'hdplan.cli' has no attribute {name!r}")
