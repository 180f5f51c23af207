"""What the paper reports, and its relations evaluated on measured numbers.

Noborio, Maeda, Urakawa (IROS 1999) compare BF, A*, Class1 and HD-I by the number
N of visited nodes, the sum S of moving distances and the path length P, and state
relations between them (docs/design.md, section 9). :func:`check_relations`
evaluates them on one table's numbers ("≫" means a ratio of at least :data:`MUCH`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hdplan.grid import LENGTH_TOL
from hdplan.result import PlanResult

# ---------------------------------------------------------------------------------
# What the paper reports (docs/design.md, section 9)
# ---------------------------------------------------------------------------------

#: "A ≫ B" holds when A / B is at least this ratio.
MUCH = 5.0


NONE = "\u2013"  # en dash: no number


def value_text(metric: str, v: float) -> str:
    """N as a count, S and P as lengths."""
    return str(round(v)) if metric == "N" else number_text(v)


def number_text(v: float | int | None) -> str:
    """Counts as integers; lengths with one decimal below 1000, whole above."""
    if v is None:
        return NONE
    if isinstance(v, int | np.integer):
        return str(int(v))
    return f"{v:.0f}" if abs(v) >= 1000 else f"{v:.1f}"


@dataclasses.dataclass(frozen=True)
class Numbers:
    """One row's N (visited nodes), S (sum of moving distances [cells]), P (path [cells])."""

    N: float
    S: float
    P: float

    def get(self, metric: str) -> float:
        if metric not in ("N", "S", "P"):
            raise ValueError(f"metric must be 'N', 'S' or 'P', got {metric!r}")
        return float(getattr(self, metric))


#: Table 1 of the paper: 2-D, 512 x 512, 229776 Free cells, HD-I alpha = 0.03.
PAPER_TABLE1: Mapping[str, Numbers] = {
    "BF": Numbers(30633, 2359953, 1308),
    "A*": Numbers(186384, 22497804, 922),
    "Class1 CW": Numbers(2965, 3155, 3155),
    "Class1 CCW": Numbers(2114, 2313, 2313),
    "HD-I": Numbers(1307, 2466, 1365),
}

#: Table 2 of the paper: 3-D, 128^3 C-space of a 3-DOF arm, 1700573 Free cells, alpha = 0.5.
PAPER_TABLE2: Mapping[str, Numbers] = {
    "BF": Numbers(1162, 10563, 187),
    "A*": Numbers(77058, 1528502, 138),
    "HD-I": Numbers(1082, 1930, 777),
}

#: Cells and Free cells of the paper's maps, by table number.
PAPER_CELLS = {1: 262144, 2: 2097152}
PAPER_FREE = {1: 229776, 2: 1700573}

#: HD-I's alpha in the paper's tables.
PAPER_ALPHA = {1: 0.03, 2: 0.5}

# ---------------------------------------------------------------------------------
# The relations
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RelationSpec:
    """A relation of the paper between two rows (or one row and all others).

    Attributes:
      metric: "N", "S" or "P".
      left: The row label on the left ("A*").
      op: ">>" (ratio >= :data:`MUCH`), ">" (ratio > 1), or "shortest" (left is
        no longer than any other row).
      right: The row label on the right; None for "shortest".
    """

    metric: str
    left: str
    op: str
    right: str | None = None

    @property
    def text(self) -> str:
        if self.op == "shortest":
            return f"{self.metric}({self.left}) shortest"
        sign = "≫" if self.op == ">>" else ">"
        return f"{self.metric}({self.left}) {sign} {self.metric}({self.right})"


#: The paper's relations (section 4 of the paper): N(A*) ≫ N(BF) > N(HD-I),
#: S(A*) > S(BF) ≫ S(HD-I), P(A*) the shortest, and in 2-D N(Class1) > N(HD-I).
RELATIONS = (
    RelationSpec("N", "A*", ">>", "BF"),
    RelationSpec("N", "BF", ">", "HD-I"),
    RelationSpec("N", "Class1 CW", ">", "HD-I"),
    RelationSpec("N", "Class1 CCW", ">", "HD-I"),
    RelationSpec("S", "A*", ">", "BF"),
    RelationSpec("S", "BF", ">>", "HD-I"),
    RelationSpec("P", "A*", "shortest"),
)


@dataclasses.dataclass(frozen=True)
class Relation:
    """A relation evaluated on measured numbers.

    Attributes:
      spec: The relation.
      held: Whether it held; None when it could not be evaluated (a row failed).
      ratio: left / right (for "shortest": the next shortest P / P(left)).
      left_value, right_value: The compared values (right: the next shortest).
      right_label: The right row (for "shortest": the next shortest row).
      paper_ratio, paper_held: The same on the paper's numbers (None if not given).
      reason: Why it was not evaluated, or "".
    """

    spec: RelationSpec
    held: bool | None
    ratio: float | None
    left_value: float | None
    right_value: float | None
    right_label: str | None
    paper_ratio: float | None = None
    paper_held: bool | None = None
    reason: str = ""

    @property
    def verdict(self) -> str:
        return {True: "held", False: "FAILED", None: "n/a"}[self.held]

    def line(self) -> str:
        """One line: the relation, held or not, and the ratios (measured, paper)."""
        s = self.spec
        head = f"{s.text}: {self.verdict}"
        if self.held is None:
            return f"{head} ({self.reason})"
        assert self.ratio is not None and self.left_value is not None
        assert self.right_value is not None
        if s.op == "shortest":
            body = (
                f"P({s.left}) = {number_text(self.left_value)}, next shortest "
                f"P({self.right_label}) = {number_text(self.right_value)}, ratio {self.ratio:.2f}"
            )
        else:
            need = f"≥ {MUCH:g}" if s.op == ">>" else "> 1"
            body = (
                f"{s.metric}({s.left})/{s.metric}({s.right}) = "
                f"{value_text(s.metric, self.left_value)}"
                f"/{value_text(s.metric, self.right_value)} = {self.ratio:.2f} (needs {need})"
            )
        paper = ""
        if self.paper_ratio is not None:
            ph = "held" if self.paper_held else "failed"
            paper = f"; paper: {self.paper_ratio:.2f}, {ph}"
        return f"{head}: {body}{paper}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "relation": self.spec.text,
            "metric": self.spec.metric,
            "left": self.spec.left,
            "op": self.spec.op,
            "right": self.right_label,
            "held": self.held,
            "ratio": self.ratio,
            "left_value": self.left_value,
            "right_value": self.right_value,
            "paper_ratio": self.paper_ratio,
            "paper_held": self.paper_held,
            "reason": self.reason,
            "line": self.line(),
        }


def _evaluate(
    spec: RelationSpec, values: Mapping[str, Numbers | None], much: float
) -> tuple[bool | None, float | None, float | None, float | None, str | None, str]:
    """(held, ratio, left, right, right_label, reason) of one relation on one table."""
    left = values[spec.left]
    if left is None:
        return None, None, None, None, spec.right, f"{spec.left} did not reach the goal"
    lv = left.get(spec.metric)
    if spec.op == "shortest":
        others = {k: v for k, v in values.items() if k != spec.left and v is not None}
        if not others:
            return None, None, lv, None, None, "no other row reached the goal"
        label = min(others, key=lambda k: others[k].get(spec.metric))
        rv = others[label].get(spec.metric)
        ratio = rv / lv if lv > 0 else math.inf
        return lv <= rv + LENGTH_TOL, ratio, lv, rv, label, ""
    assert spec.right is not None
    right = values[spec.right]
    if right is None:
        return None, None, lv, None, spec.right, f"{spec.right} did not reach the goal"
    rv = right.get(spec.metric)
    ratio = lv / rv if rv > 0 else math.inf
    held = ratio >= much if spec.op == ">>" else lv > rv
    return held, ratio, lv, rv, spec.right, ""


def check_relations(
    measured: Mapping[str, Numbers | None],
    *,
    paper: Mapping[str, Numbers] | None = None,
    specs: Sequence[RelationSpec] = RELATIONS,
    much: float = MUCH,
) -> tuple[Relation, ...]:
    """Evaluate the paper's relations on one table's numbers.

    Args:
      measured: Row label -> its numbers, or None for a row that did not reach the
        goal (its relations are reported as not evaluated).
      paper: The paper's numbers for the same labels, to set the paper's ratio beside.
      specs: The relations; one whose rows are not in ``measured`` is left out
        (Class1 in 3-D).
      much: The ratio that "≫" needs.

    Returns:
      One :class:`Relation` per applicable spec, in order.
    """
    if much <= 1:
        raise ValueError(f"much must be > 1 (a ratio), got {much}")
    out = []
    for spec in specs:
        needed = [spec.left] if spec.right is None else [spec.left, spec.right]
        if any(k not in measured for k in needed):
            continue
        held, ratio, lv, rv, right_label, reason = _evaluate(spec, measured, much)
        paper_ratio = paper_held = None
        if paper is not None and all(k in paper for k in needed):
            sub: dict[str, Numbers | None] = {k: paper[k] for k in paper if k in measured}
            paper_held, paper_ratio, *_ = _evaluate(spec, sub, much)
        out.append(
            Relation(spec, held, ratio, lv, rv, right_label, paper_ratio, paper_held, reason)
        )
    return tuple(out)


def numbers_of(result: PlanResult) -> Numbers | None:
    """A result's N, S, P, or None when it did not reach the goal."""
    if not result.success:
        return None
    return Numbers(result.N, result.S, result.P)
