"""Exceptions raised for bad input. Each message says what was wrong and how to fix it.

A planner that finds no path does not raise: "no path" is a :class:`hdplan.Status`.
"""

from __future__ import annotations

from collections.abc import Iterable


class HdplanError(ValueError):
    """Base class of every error hdplan raises for bad input."""


class InvalidProblem(HdplanError):
    """Start or goal outside the grid, on an Obs cell, or of the wrong dimension."""


class InvalidOption(HdplanError):
    """A planner option out of range, or a planner that does not apply to the map."""


class MapFormatError(HdplanError):
    """A map or scenario file that cannot be read."""


class SceneError(HdplanError):
    """An MJCF scene that cannot be used: missing file, invalid XML, too few joints..."""


class UnknownName(HdplanError):
    """A joint, keyframe, camera, planner or scene name that does not exist."""

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        known = sorted(known)
        listing = ", ".join(repr(k) for k in known) if known else "(none)"
        super().__init__(f"unknown {kind} {name!r}; known {kind}s: {listing}")
        self.kind = kind
        self.name = name
        self.known = known


class RenderError(HdplanError):
    """No off-screen rendering back end works, or a render request is invalid."""


class TimeLimitReached(Exception):
    """Raised inside hdplan when a time limit passes during eager classification.

    :func:`hdplan.plan` turns it into ``Status.TIME_LIMIT``; it never reaches a
    caller of the public API.
    """


class ViewerError(HdplanError):
    """MuJoCo Studio's web viewer is missing or unsupported, or cannot listen where asked."""
