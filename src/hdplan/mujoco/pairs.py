"""Which geom pairs MuJoCo tests, and the pairs that keep a cell from certifying.

MuJoCo's dynamic pair filter (``mj_collision``, engine_collision_driver.c) read once,
for the certificate (:mod:`hdplan.mujoco.certify`: the pairs it must hold apart) and
for ``hdplan scenes FILE`` (:func:`hdplan.mujoco.info.never_tested_pairs`); and what a
refusal names (:class:`Blocking`, :func:`exclude_hint`; docs/certified.md, "Refusals").
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.intp]


# What MuJoCo's dynamic pair filter decides for a geom pair (:func:`pair_filter`):
# tested, or the first reason it is not: the bitmasks never touch, an <exclude> of
# their bodies, one weld body, weld parent and child.
TESTED, BITMASK, EXCLUDED, SAME_BODY, PARENT = range(5)


def pair_filter(model: mujoco.MjModel, a: int, others: IntArray) -> IntArray:
    """Per geom of ``others``: TESTED where MuJoCo's dynamic pair filter lets geom a
    meet it, else why not (BITMASK, EXCLUDED, SAME_BODY, PARENT, in that order).

    The filters of ``mj_collision`` (engine_collision_driver.c): contype/conaffinity,
    ``<exclude>`` body pairs, not the same weld body, and the parent filter (weld
    parent and child, unless filterparent is disabled; the world is exempt).
    Explicit ``<pair>`` elements are not seen here (they are checked as such).
    """
    others = np.asarray(others, dtype=np.intp)
    ct, ca = model.geom_contype, model.geom_conaffinity
    body = model.geom_bodyid
    weld = model.body_weldid[body]
    parent_weld = model.body_weldid[model.body_parentid[weld]]
    out = np.full(len(others), TESTED, dtype=np.intp)
    if not (model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT):
        parent = (
            (weld[a] != 0)
            & (weld[others] != 0)
            & ((weld[a] == parent_weld[others]) | (weld[others] == parent_weld[a]))
        )
        out[parent] = PARENT
    out[weld[others] == weld[a]] = SAME_BODY
    if model.nexclude:
        excluded = {int(s) for s in model.exclude_signature}
        b1 = np.minimum(body[a], body[others])
        b2 = np.maximum(body[a], body[others])
        out[np.isin((b1 << 16) + b2, list(excluded))] = EXCLUDED
    out[((ct[a] & ca[others]) == 0) & ((ct[others] & ca[a]) == 0)] = BITMASK
    return out


def tested_pairs(model: mujoco.MjModel, a: int, others: IntArray) -> IntArray:
    """The geoms of ``others`` (other than a) that MuJoCo's dynamic pair filter lets
    geom a meet (:func:`pair_filter`)."""
    others = np.asarray(others, dtype=np.intp)
    others = others[others != a]
    return others[pair_filter(model, a, others) == TESTED]


@dataclasses.dataclass(frozen=True)
class Blocking:
    """A geom pair that keeps a cell from being certified Free.

    Attributes:
      geom1, geom2: The geoms' names (unnamed ones as ``<body>/geom<id>``).
      body1, body2: Their bodies' names.
      needed_m: The distance the certificate needs at the cell's centre [m]: the
        pair's relative motion bound plus the margin.
      available_m: Their distance at the centre [m] (< 0: penetrating).
      joints: The planning joints that move them relative to each other.
      ids: The geoms' ids in the model.
    """

    geom1: str
    geom2: str
    body1: str
    body2: str
    needed_m: float
    available_m: float
    joints: tuple[str, ...]
    ids: tuple[int, int] = (-1, -1)

    def describe(self) -> str:
        """One phrase: the pair, what it needs and what it has, in mm."""
        return (
            f"{self.geom1} with {self.geom2} needs {1000 * self.needed_m:.1f} mm, has "
            f"{1000 * self.available_m:.1f} mm"
        )


def exclude_hint(body1: str, body2: str) -> str:
    """The MJCF that stops MuJoCo from testing two bodies' geoms against each other."""
    return f'<contact><exclude body1="{body1}" body2="{body2}"/></contact>'
