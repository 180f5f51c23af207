"""A joint trajectory replayed in a loop: what the web viewer plays.

:mod:`hdplan.view.server` builds a :class:`Playback` from a result; :mod:`hdplan.view.studio`
plays it in MuJoCo Studio. Both import it from here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

__all__ = ["Playback"]

FloatArray = npt.NDArray[np.float64]

# The shortest replay loop [s] (a one-pose trajectory still loops, without a zero period).
MIN_PERIOD = 1e-3
# Replay times this close [s] are the same instant (a waypoint "after t" is later by more).
TIME_TOL = 1e-9


@dataclasses.dataclass(frozen=True)
class Playback:
    """A trajectory replayed in a loop.

    Attributes:
      times: (K,) float, when each waypoint is reached [s], increasing from 0.
      qpos: (K, nq) float, the full configuration at each waypoint (held joints
        at the hold pose); linear in between.
      dwell: How long the last pose is held before the loop starts again [s].
    """

    times: FloatArray
    qpos: FloatArray
    dwell: float = 1.0

    def __post_init__(self) -> None:
        t, q = np.asarray(self.times), np.asarray(self.qpos)
        if t.ndim != 1 or t.size < 1 or q.ndim != 2 or q.shape[0] != t.size:
            raise ValueError(f"times (K,) and qpos (K, nq) must match, got {t.shape}, {q.shape}")
        if t[0] != 0 or np.any(np.diff(t) <= 0):
            raise ValueError("times must start at 0 and increase")
        if not (math.isfinite(self.dwell) and self.dwell >= 0):
            raise ValueError(f"dwell must be >= 0 [s], got {self.dwell}")

    @property
    def duration(self) -> float:
        """From the first to the last waypoint [s]."""
        return float(self.times[-1])

    @property
    def period(self) -> float:
        """One loop: the trajectory and the dwell at its end [s] (at least 1 ms)."""
        return max(self.duration + self.dwell, MIN_PERIOD)

    def wrap(self, t: float) -> float:
        """Replay time ``t`` [s] brought into one loop, [0, period)."""
        return float(t % self.period) if t >= self.period or t < 0 else float(t)

    def qpos_at(self, t: float) -> FloatArray:
        """(nq,) float: the configuration at replay time ``t`` [s] (held at the ends)."""
        if len(self.times) == 1:
            return np.array(self.qpos[0], dtype=np.float64)
        t = min(max(float(t), 0.0), self.duration)
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        k = min(max(k, 0), len(self.times) - 2)
        t0, t1 = self.times[k], self.times[k + 1]
        w = (t - t0) / (t1 - t0)
        q0, q1 = self.qpos[k], self.qpos[k + 1]
        return np.asarray(q0 + w * (q1 - q0), dtype=np.float64)  # exact where q0 == q1

    def next_waypoint(self, t: float) -> float:
        """The time of the first waypoint after ``t`` [s]; after the last one, 0 (loop)."""
        later = np.flatnonzero(self.times > float(t) + TIME_TOL)
        return float(self.times[later[0]]) if later.size else 0.0
