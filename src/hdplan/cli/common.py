"""What the ``hdplan`` commands share: exit statuses, argument types, the planner
options' flags, the output flags given bare, and progress lines on stderr.

Output options take their PATH only after '=' (``--json=out.json``); a bare ``--json``
writes the default file (:data:`DEFAULT`). So ``hdplan plan --json mine.xml`` plans
mine.xml: an output option never swallows the positional input that follows it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hdplan.numtext import parse_float, parse_int
from hdplan.planners import PLANNERS, PlannerSpec
from hdplan.planners.base import option_fields

EXIT_ERROR = 2
EXIT_NO_PATH = 1
#: The folder of the default outputs (``renders/<target>/``): the CLI's choice; the
#: library writes only where it is told.
RENDERS = Path("renders")

DEFAULT = ""  # an output flag given without a path: use its default file
bare_outputs: list[str] = []  # the bare output flags given, in order (for the hints)


def equals_hint(path: str) -> str:
    """ "output options take their file after '=': --video=out/x.mp4", naming the bare
    output option the path is for (by its suffix), else the last one given."""
    from hdplan.render.outputs import OUTPUT_SUFFIXES

    suffix = Path(path).suffix.lower()
    fits = [f for f in bare_outputs if suffix in OUTPUT_SUFFIXES.get(f.removeprefix("--"), ())]
    flag = (fits or bare_outputs or ["--json"])[-1]
    return f"output options take their file after '=': {flag}={path}"


def int_arg(text: str) -> int:
    return parse_int(text)


def float_arg(text: str) -> float:
    return parse_float(text)


# argparse names the type in its message: "invalid int value: '٣'".
int_arg.__name__, float_arg.__name__ = "int", "float"


def point_arg(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (parse_float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'x,y,z' in metres, got {text!r}") from None
    return (x, y, z)


def name_list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def float_list(text: str) -> list[float]:
    try:
        return [parse_float(v) for v in name_list(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None


def int_list(text: str) -> list[int]:
    try:
        return [parse_int(v) for v in name_list(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None


def option_flags(*, compare: bool = False) -> dict[str, list[tuple[PlannerSpec, Any]]]:
    """Every planner option that is a flag, with the planners that take it and their
    fields, in registry order (:attr:`hdplan.PlannerSpec.options`). ``compare``: the
    flags of ``hdplan compare``, which runs every value of an option with ``compare``
    values (Class1's directions) instead."""
    out: dict[str, list[tuple[PlannerSpec, Any]]] = {}
    for spec in PLANNERS.values():
        for f in option_fields(spec.options):
            if not (compare and f.metadata["compare"]):
                out.setdefault(f.name, []).append((spec, f))
    return out


def flag_of(option: str) -> str:
    return "--" + option.replace("_", "-")


def model_based() -> list[str]:
    return [n for n, spec in PLANNERS.items() if not spec.sensor_based]


def and_list(names: Sequence[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    return " and ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)


def progress_lines(args: argparse.Namespace) -> Any:
    """Progress lines of a long step, on stderr."""

    def say(line: str) -> None:
        print(f"hdplan {args.command}: {line}", file=sys.stderr, flush=True)

    return say
