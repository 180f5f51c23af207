"""The ``hdplan`` command run in this process (:func:`hdplan.cli.main` is its front door,
which may hand the command to a warm worker first, :mod:`hdplan.worker`).

Every bad input ends with a one- or two-line message on stderr and exit status 2,
without a traceback (``--debug`` shows one). The parser is :mod:`hdplan.cli.parser`;
each command family has its module (``plan``, ``simulate``, ``view``, ``scenes``,
``sweep``). Importing this package does not import ``mujoco`` (MUJOCO_GL and ``--gl``
are read when it is first imported), Dask, matplotlib or MuJoCo Studio: the commands
import them when they run.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Sequence

from hdplan.cli.common import EXIT_ERROR, EXIT_NO_PATH, bare_outputs, progress_lines
from hdplan.cli.options import warn as _warn
from hdplan.cli.parser import build_parser
from hdplan.cli.parser import build_parser as _parser
from hdplan.errors import HdplanError, InvalidOption
from hdplan.kernels import cache as kernel_cache
from hdplan.numtext import parse_int
from hdplan.render.backend import VALID_BACKENDS

__all__ = ["EXIT_ERROR", "EXIT_NO_PATH", "_parser", "_warn", "build_parser", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``hdplan`` command; return its exit status (0, 1: no path, 2: error)."""
    bare_outputs.clear()
    _escape_unencodable()
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return EXIT_ERROR
    kernel_cache.announce_compilation(progress_lines(args))
    try:
        _check_environment()
        return int(args.run(args))
    except KeyboardInterrupt:
        print("hdplan: interrupted", file=sys.stderr)
        return 130
    except (HdplanError, OSError) as e:
        if args.debug:
            raise
        # One line, whatever the message (a library's may hold several).
        text = "; ".join(line.strip() for line in str(e).splitlines() if line.strip())
        print(f"hdplan {args.command}: error: {text}", file=sys.stderr)
        return EXIT_ERROR


def _escape_unencodable() -> None:
    """Print what the terminal's encoding cannot show as escapes (``\\xe8``), not fail
    (``PYTHONIOENCODING=ascii`` and a scene named in Unicode)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="backslashreplace")


# MUJOCO_GL values MuJoCo's Python bindings accept besides the back ends' names.
_GL_SWITCHES = ("", "disable", "disabled", "off", "false", "0", "enable", "enabled", "on",
                "true", "1")  # fmt: skip


def _check_environment() -> None:
    """Refuse environment variables that would break a library on import, mid-run."""
    gl = os.environ.get("MUJOCO_GL")
    if gl is not None and gl.strip().lower() not in (*VALID_BACKENDS, *_GL_SWITCHES):
        raise InvalidOption(
            f"MUJOCO_GL={gl!r} is not an OpenGL back end MuJoCo knows; set it to one of "
            f"{', '.join(VALID_BACKENDS)} (or disable), or unset it"
        )
    import hdplan

    threads = hdplan._REFUSED_ENV.get("NUMBA_NUM_THREADS", os.environ.get("NUMBA_NUM_THREADS"))
    if threads is not None and threads.strip():
        try:
            ok = parse_int(threads) >= 1
        except ValueError:
            ok = False
        if not ok:
            raise InvalidOption(
                f"NUMBA_NUM_THREADS={threads!r} must be a whole number of threads >= 1; "
                "set it so, or unset it"
            )
