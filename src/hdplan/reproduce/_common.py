"""Shared by the reproduce modules: types, the outputs' symbols and numbers, the out
folder, and the report's prose (Markdown templates in ``templates/``)."""

from __future__ import annotations

import functools
import importlib.resources
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.sweeps.relations import NONE as NONE
from hdplan.sweeps.relations import number_text as _num
from hdplan.sweeps.relations import value_text as _value
from hdplan.targets import repo_dir

Log = Callable[[str], None]
BoolGrid = npt.NDArray[np.bool_]

# Symbols of the Markdown output, spelt as escapes (ruff RUF001: they look like ASCII).
ALPHA = "\u03b1"  # alpha
TIMES = "\u00d7"  # multiplication sign


def template(name: str) -> str:
    """The text of ``templates/<name>`` (a Markdown file shipped with the package)."""
    return importlib.resources.files(__package__).joinpath("templates", name).read_text("utf-8")


@functools.cache
def _prose() -> dict[str, str]:
    """``templates/prose.md`` by section: each ``## key`` heading starts one template,
    a paragraph whose wrapped lines are joined by spaces."""
    out: dict[str, str] = {}
    key = None
    for line in template("prose.md").splitlines():
        if line.startswith("## "):
            key = line[3:].strip()
            out[key] = ""
        elif key is not None and line.strip():
            out[key] = f"{out[key]} {line.strip()}" if out[key] else line.strip()
    return out


def prose(key: str, /, **fields: Any) -> str:
    """The sentence(s) of ``templates/prose.md`` section ``key``, filled in with
    :meth:`str.format` (fields by name, with format specs)."""
    return _prose()[key].format(**fields)


def default_out_dir() -> Path:
    """``renders/tables`` in the repository: where the scripts write by default and
    where the shipped statistics are read from (the library writes only into the
    folder its caller names)."""
    return repo_dir() / "renders" / "tables"


def _quiet(_: str) -> None:
    pass


def _repo_relative(p: Path) -> Path:
    """p relative to the repository (or as given, when it lies elsewhere)."""
    try:
        return p.resolve().relative_to(repo_dir())
    except ValueError:
        return p


#: The number texts are the relations' (hdplan.sweeps.relations), shared here.
__all__ = [
    "ALPHA",
    "NONE",
    "TIMES",
    "BoolGrid",
    "Log",
    "_num",
    "_value",
    "default_out_dir",
    "prose",
    "template",
]
