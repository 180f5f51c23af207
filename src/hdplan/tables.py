"""The paper's comparison: every applicable planner on one problem, as a table."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
from collections.abc import Sequence
from typing import Any

from hdplan.api import plan
from hdplan.planners import PLANNERS
from hdplan.result import PlanResult
from hdplan.world import World


@dataclasses.dataclass(frozen=True)
class Entry:
    """One row of a comparison: a label, a planner and its options."""

    label: str
    planner: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)


def default_entries(ndim: int) -> list[Entry]:
    """The paper's line-up: BF, A*, Class1 CW and CCW (2-D only), HD-I."""
    rows = [Entry("BF", "bf"), Entry("A*", "astar")]
    if PLANNERS["class1"].applies_to(ndim):
        rows += [
            Entry("Class1 CW", "class1", {"direction": "cw"}),
            Entry("Class1 CCW", "class1", {"direction": "ccw"}),
        ]
    rows.append(Entry("HD-I", "hdi"))
    return rows


def entries_from_names(names: Sequence[str], ndim: int) -> list[Entry]:
    """Entries for planner names ("class1" expands to both directions)."""
    from hdplan.errors import InvalidOption, UnknownName

    by_planner: dict[str, list[Entry]] = {}
    for e in default_entries(ndim):
        by_planner.setdefault(e.planner, []).append(e)
    if not names:
        raise InvalidOption(f"no planner named; choose from {', '.join(PLANNERS)}")
    out: list[Entry] = []
    for name in names:
        if name not in PLANNERS:
            raise UnknownName("planner", name, PLANNERS)
        if not PLANNERS[name].applies_to(ndim):
            raise InvalidOption(f"planner {name!r} does not apply to a {ndim}-D problem")
        out += by_planner[name]
    return out


def compare(
    world: World,
    start: Sequence[int],
    goal: Sequence[int],
    entries: Sequence[Entry],
    *,
    corner_cutting: bool = True,
    eager: bool = False,
    alpha: float | None = None,
    lookahead: int | None = None,
    max_expansions: int | None = None,
    time_limit: float | None = None,
    refine: bool = False,
) -> list[tuple[Entry, PlanResult]]:
    """Run each entry on the same problem (each with a fresh sensor).

    Args:
      alpha, lookahead: Override HD-I's (and Class1's lookahead) defaults.
      eager: Model-based planners (BF, A*) plan on the fully classified grid.
      refine: Also find each sensor-based planner's learned path (P_refined):
        the shortest path through the cells it sensed as Free.
    """
    out = []
    for e in entries:
        opts = dict(e.options)
        if e.planner == "hdi" and alpha is not None:
            opts.setdefault("alpha", alpha)
        if e.planner in ("hdi", "class1") and lookahead is not None:
            opts.setdefault("lookahead", lookahead)
        res = plan(
            world,
            start,
            goal,
            planner=e.planner,
            corner_cutting=corner_cutting,
            eager=eager and not PLANNERS[e.planner].sensor_based,
            max_expansions=max_expansions,
            time_limit=time_limit,
            refine=refine and PLANNERS[e.planner].sensor_based,
            **opts,
        )
        out.append((e, res))
    return out


COLUMNS = ("planner", "status", "N", "S", "S_lb", "S_route", "P", "checks", "hits", "time_s")
# With learned paths (compare(refine=True)), P_refined follows P.
COLUMNS_REFINED = (*COLUMNS[:7], "P_refined", *COLUMNS[7:])


def columns(results: Sequence[tuple[Entry, PlanResult]]) -> tuple[str, ...]:
    """The table's columns: P_refined appears when some result has a learned path."""
    return COLUMNS_REFINED if any(r.P_refined is not None for _, r in results) else COLUMNS


def rows(results: Sequence[tuple[Entry, PlanResult]]) -> list[dict[str, Any]]:
    """One dict per result with the table's columns."""
    return [
        {
            "planner": e.label,
            "status": r.status.value,
            "N": r.N,
            "S": r.S,
            "S_lb": r.S_lb,
            "S_route": r.S_route,
            "P": r.P,
            **({} if r.P_refined is None else {"P_refined": r.P_refined}),
            "checks": r.checks,
            "hits": r.hits,
            "time_s": r.wall_time,
            "options": r.options,
            "sensing": r.sensing,
        }
        for e, r in results
    ]


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def format_text(results: Sequence[tuple[Entry, PlanResult]]) -> str:
    """A fixed-width table for the terminal."""
    cols = columns(results)
    table = [[_fmt(r.get(c)) for c in cols] for r in rows(results)]
    widths = [max(len(c), *(len(t[i]) for t in table)) for i, c in enumerate(cols)]
    line = "  ".join(
        c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(cols, widths, strict=True))
    )
    out = [line, "-" * len(line)]
    for t in table:
        out.append(
            "  ".join(
                v.rjust(w) if i else v.ljust(w)
                for i, (v, w) in enumerate(zip(t, widths, strict=True))
            )
        )
    return "\n".join(out)


def format_markdown(results: Sequence[tuple[Entry, PlanResult]]) -> str:
    """A GitHub Markdown table."""
    cols = columns(results)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows(results):
        out.append("| " + " | ".join(_fmt(r.get(c)) for c in cols) + " |")
    return "\n".join(out) + "\n"


def format_csv(results: Sequence[tuple[Entry, PlanResult]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns(results)), extrasaction="ignore")
    w.writeheader()
    for r in rows(results):
        w.writerow(r)
    return buf.getvalue()


def format_json(results: Sequence[tuple[Entry, PlanResult]]) -> str:
    return json.dumps(rows(results), indent=1) + "\n"
