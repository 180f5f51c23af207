"""Degrees at the user's edge: configurations typed by people, read into radians.

The CLI, :func:`hdplan.targets.load_target` and the sweeps take a start or goal as
a keyframe name or as joint values in DEGREES; everything behind them works in
radians. This module is where one becomes the other.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidProblem, UnknownName
from hdplan.numtext import parse_float


class NamedJoints(Protocol):
    """What reading a configuration asks of a scene: a :class:`hdplan.Scene`, whose
    :meth:`~hdplan.Scene.parse_config` comes here (so this module stands below it)."""

    @property
    def ndim(self) -> int: ...
    @property
    def joint_names(self) -> tuple[str, ...]: ...
    @property
    def keyframe_names(self) -> tuple[str, ...]: ...
    def keyframe(self, name: str) -> npt.NDArray[np.float64]: ...
    def check_range(self, q_rad: npt.ArrayLike, *, what: str = ...) -> None: ...


def parse_config(
    scene: NamedJoints, spec: str | Sequence[float], *, what: str = "start"
) -> npt.NDArray[np.float64]:
    """A configuration from a keyframe name or joint values in degrees.

    Args:
      scene: The scene whose planning joints the values are for.
      spec: A keyframe name (``"start"``), or m joint values in DEGREES, as a
        comma-separated string (``"-90, 45, 30"``) or a sequence of numbers.
      what: What the configuration is, for error messages.

    Returns:
      (m,) float [rad], checked to be within the joint ranges.

    Raises:
      UnknownName: spec is neither a keyframe nor numbers.
      InvalidProblem: Wrong number of values, or values outside the ranges.
    """
    if isinstance(spec, str):
        text = spec.strip()
        if text in scene.keyframe_names:
            q = scene.keyframe(text)
            scene.check_range(q, what=f"{what} (keyframe {text!r})")
            return q
        try:
            values_deg = [parse_float(v) for v in text.split(",")]
        except ValueError:
            err = UnknownName("keyframe", text, scene.keyframe_names)
            err.args = (
                f"{err.args[0]}; or give the {what} as {scene.ndim} comma-separated "
                f"joint values in degrees ({', '.join(scene.joint_names)}), "
                f'e.g. "{", ".join(["0"] * scene.ndim)}"',
            )
            raise err from None
    else:
        values_deg = [float(v) for v in spec]
    if len(values_deg) != scene.ndim:
        raise InvalidProblem(
            f"{what} needs {scene.ndim} joint values in degrees, one per planning joint "
            f"({', '.join(scene.joint_names)}), got {len(values_deg)}: {spec!r}"
        )
    if not all(math.isfinite(v) for v in values_deg):
        raise InvalidProblem(f"{what} has a non-finite joint value: {spec!r}")
    q = np.deg2rad(np.asarray(values_deg, dtype=np.float64))
    scene.check_range(q, what=what)
    return q
