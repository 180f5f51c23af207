"""The paper's comparison: every applicable planner on one problem, as a table."""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias

from hdplan.api import plan
from hdplan.errors import InvalidOption, UnknownName
from hdplan.mujoco.versions import mujoco_version
from hdplan.planners import PLANNERS, PlannerSpec
from hdplan.planners.base import compared_fields
from hdplan.planners.peers import DENSE_STEP_CELLS
from hdplan.result import PlanResult
from hdplan.world import World

if TYPE_CHECKING:
    from hdplan.planners.peers import PeerResult


@dataclasses.dataclass(frozen=True)
class Entry:
    """One row of a comparison: a label, a planner and its options."""

    label: str
    planner: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)


def default_entries(ndim: int) -> list[Entry]:
    """The paper's line-up: BF, A*, Class1 CW and CCW (2-D only), HD-I; then D* Lite.

    Every registered planner that plans in ``ndim``, in registry order, one row per
    combination of the values its options class compares (:func:`planner_entries`).
    """
    return [e for spec in PLANNERS.values() if spec.applies_to(ndim) for e in planner_entries(spec)]


def planner_entries(spec: PlannerSpec) -> list[Entry]:
    """A planner's rows: one per combination of its options' ``compare`` values
    (Class1's two directions, labelled "Class1 CW" and "Class1 CCW"), else one."""
    varied = compared_fields(spec.options)
    out = []
    for combo in itertools.product(*(f.metadata["compare"] for f in varied)):
        opts = {f.name: v for f, v in zip(varied, combo, strict=True)}
        out.append(Entry(spec.label_for(opts), spec.name, opts))
    return out


def entries_from_names(names: Sequence[str], ndim: int) -> list[Entry]:
    """Entries for planner names ("class1" expands to both directions)."""
    if not names:
        raise InvalidOption(f"no planner named; choose from {', '.join(PLANNERS)}")
    out: list[Entry] = []
    for name in names:
        if name not in PLANNERS:
            raise UnknownName("planner", name, PLANNERS)
        if not PLANNERS[name].applies_to(ndim):
            raise InvalidOption(f"planner {name!r} does not apply to a {ndim}-D problem")
        out += planner_entries(PLANNERS[name])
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
    options: Mapping[str, Any] | None = None,
    on_result: Callable[[Entry, PlanResult], None] | None = None,
) -> list[tuple[Entry, PlanResult]]:
    """Run each entry on the same problem (each with a fresh sensor).

    Args:
      alpha, lookahead: Override HD-I's (and Class1's and D* Lite's lookahead) defaults.
      options: More options by name (None values left out); each goes to the
        entries whose planner takes it (its options class has the field), where
        the entry does not set it.
      eager: Model-based planners (BF, A*) plan on the fully classified grid.
      refine: Also find each sensor-based planner's learned path (P_refined):
        the shortest path through the cells it sensed as Free.
      on_result: Called with each entry and its result as soon as it is planned
        (progress lines).
    """
    out = []
    given = {"alpha": alpha, "lookahead": lookahead, **(options or {})}
    for e in entries:
        spec = PLANNERS[e.planner]
        opts = dict(e.options)
        for name, value in given.items():
            if value is not None and name in spec.option_names:
                opts.setdefault(name, value)
        res = plan(
            world,
            start,
            goal,
            planner=e.planner,
            corner_cutting=corner_cutting,
            eager=eager and not spec.sensor_based,
            max_expansions=max_expansions,
            time_limit=time_limit,
            refine=refine and spec.sensor_based,
            **opts,
        )
        out.append((e, res))
        if on_result is not None:
            on_result(e, res)
    return out


COLUMNS = ("planner", "status", "N", "S", "S_lb", "S_route", "P", "checks", "hits", "time_s")

# With OMPL's planners beside (hdplan.planners.peers): checks while simplifying the path, the
# path's joint-space length [rad], and whether a dense MuJoCo re-check found it free.
PEER_COLUMNS = (*COLUMNS, "checks_simplify", "P_rad", "dense_ok")

# A row of a comparison: an hdplan planner's result, or an OMPL peer's.
Result: TypeAlias = "PlanResult | PeerResult"

#: compare --simulate: the simulated execution time of the motion and of the path [s].
SIM_COLUMNS = ("T_motion_s", "T_path_s")

# Extra columns for an hdplan result (e.g. its path re-checked in joint space).
Extra = Callable[[PlanResult], Mapping[str, Any]]


def rows(
    results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None
) -> list[dict[str, Any]]:
    """One dict per result with the table's columns.

    Args:
      results: hdplan results and OMPL peers' (:class:`hdplan.planners.peers.PeerResult`).
      extra: Adds columns to each hdplan result's row (the peers' columns).
    """
    out = []
    for e, r in results:
        if not isinstance(r, PlanResult):
            out.append(r.row())
            continue
        row = {
            "planner": e.label,
            **r.metrics(),
            **({} if r.P_refined is None else {"P_refined": r.P_refined}),
            "time_s": r.wall_time,
            **({} if r.refine_time is None else {"refine_s": r.refine_time}),
            "startup_s": r.startup_time,
            "options": r.options,
            "sensing": r.sensing,
        }
        if extra is not None:
            row.update(extra(r))
        out.append(row)
    return out


def _columns(table: Sequence[Mapping[str, Any]]) -> tuple[str, ...]:
    cols: tuple[str, ...] = PEER_COLUMNS if any("P_rad" in r for r in table) else COLUMNS
    if any("P_refined" in r for r in table):  # learned paths (compare(refine=True))
        i = cols.index("P") + 1
        cols = (*cols[:i], "P_refined", *cols[i:])
    if any("refine_s" in r for r in table):  # the learned path's search, its own time
        i = cols.index("time_s") + 1
        cols = (*cols[:i], "refine_s", *cols[i:])
    # The simulated execution times (compare --simulate, hdplan.motion.simulate).
    cols += tuple(c for c in SIM_COLUMNS if any(c in r for r in table))
    return cols


def legend(results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None) -> list[str]:
    """Lines that explain the table's less obvious columns (those it has)."""
    cols = _columns(rows(results, extra=extra))
    out = ["time_s: planning alone (not compiling or loading the kernels: startup_s in JSON)"]
    if "refine_s" in cols:
        out.append("refine_s: the learned path's search (P_refined), apart from time_s")
    if "dense_ok" in cols:
        out.append(
            "dense_ok: the path re-checked with plain MuJoCo every "
            f"{DENSE_STEP_CELLS:g} cell on each joint (hdplan.planners.peers.dense_check); "
            "NO: a collision between the states the planner checked"
        )
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) < 100 else f"{v:.0f}"
    return str(v)


def format_text(results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None) -> str:
    """A fixed-width table for the terminal (``extra``: as for :func:`rows`)."""
    table_rows = rows(results, extra=extra)
    cols = _columns(table_rows)
    table = [[_fmt(r.get(c)) for c in cols] for r in table_rows]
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


def markdown_row(cells: Iterable[object]) -> str:
    """One row of a GitHub Markdown table."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def markdown_head(columns: Sequence[str], *, left: int) -> list[str]:
    """A GitHub Markdown table's header row and rule: the first ``left`` columns
    aligned left, the others right."""
    return [markdown_row(columns), "|" + "---|" * left + "--:|" * (len(columns) - left)]


def format_markdown(results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None) -> str:
    """A GitHub Markdown table."""
    table_rows = rows(results, extra=extra)
    cols = _columns(table_rows)
    out = markdown_head(cols, left=len(cols))
    for r in table_rows:
        out.append(markdown_row(_fmt(r.get(c)) for c in cols))
    return "\n".join(out) + "\n"


def format_csv(results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None) -> str:
    table_rows = rows(results, extra=extra)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(_columns(table_rows)), extrasaction="ignore")
    w.writeheader()
    for r in table_rows:
        w.writerow(r)
    return buf.getvalue()


def format_json(results: Sequence[tuple[Entry, Result]], *, extra: Extra | None = None) -> str:
    # Each row names the MuJoCo version that compiled the scene and checked its cells.
    version = mujoco_version()
    return (
        json.dumps([{**r, "mujoco": version} for r in rows(results, extra=extra)], indent=1) + "\n"
    )
