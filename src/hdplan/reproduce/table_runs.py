"""One table: every planner on one problem, the relations, and its outputs.

:func:`run_table` runs the rows (:func:`table1_entries`, :func:`table2_entries`)
and evaluates the paper's relations; :func:`explain` says why failed ones failed.
Its writers and pictures are :mod:`hdplan.reproduce.table_outputs`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hdplan.grid import Cell, distance
from hdplan.planners.backtrack import backtracking
from hdplan.reproduce._common import BoolGrid, Log, _num, default_out_dir, prose
from hdplan.result import PlanResult
from hdplan.sweeps.compare import Entry, compare, default_entries
from hdplan.sweeps.relations import (
    MUCH,
    PAPER_ALPHA,
    PAPER_CELLS,
    PAPER_FREE,
    PAPER_TABLE1,
    PAPER_TABLE2,
    Numbers,
    Relation,
    check_relations,
    numbers_of,
)
from hdplan.world import World

if TYPE_CHECKING:
    pass


def _paper_entries(ndim: int, alpha: float) -> list[Entry]:
    """The comparison's line-up (:func:`hdplan.sweeps.compare.default_entries`), HD-I at alpha."""
    return [
        dataclasses.replace(e, options={**e.options, "alpha": alpha}) if e.planner == "hdi" else e
        for e in default_entries(ndim)
    ]


def table1_entries(alpha: float = PAPER_ALPHA[1]) -> list[Entry]:
    """BF, A*, Class1 CW and CCW, HD-I at alpha (Table 1's rows), and D* Lite."""
    return _paper_entries(2, alpha)


def table2_entries(alpha: float = PAPER_ALPHA[2]) -> list[Entry]:
    """BF, A*, HD-I at alpha (Table 2's rows), and D* Lite."""
    return _paper_entries(3, alpha)


#: The row label of D* Lite, the sensor-based planner HD-I is compared with beside
#: the paper's rows (same sensing, same metrics; it is not in the paper).
DSTAR = "D* Lite"

#: What HD-I and D* Lite are compared on; fewer is better for each.
VERSUS_METRICS = ("N", "S", "P", "checks")


def versus(run: TableRun, left: str = "HD-I", right: str = DSTAR) -> list[dict[str, Any]]:
    """The two sensor-based rows side by side: per metric both values, right / left,
    and which is lower ("tie" within 1e-9 relative). Empty unless both reached the goal."""
    a, b = run.result(left), run.result(right)
    if a is None or b is None or not (a.success and b.success):
        return []
    out = []
    for metric in VERSUS_METRICS:
        va, vb = float(getattr(a, metric)), float(getattr(b, metric))
        ratio = vb / va if va > 0 else math.inf
        lower = "tie" if math.isclose(va, vb, rel_tol=1e-9) else (left if va < vb else right)
        out.append(
            {"metric": metric, "left": left, "right": right, "left_value": va,
             "right_value": vb, "ratio": ratio, "lower": lower}
        )  # fmt: skip
    return out


def versus_lines(run: TableRun) -> list[str]:
    """:func:`versus` as one line per metric."""
    lines = []
    for v in versus(run):
        m = v["metric"]
        value = (lambda x: str(int(x))) if m in ("N", "checks") else _num
        lines.append(
            f"{m}: {v['left']} {value(v['left_value'])}, {v['right']} "
            f"{value(v['right_value'])}; {m}({v['right']})/{m}({v['left']}) = "
            f"{v['ratio']:.2f}, lower: {v['lower']}"
        )
    return lines


@dataclasses.dataclass(frozen=True)
class TableRun:
    """One table: every planner on one problem, the paper's numbers and the relations.

    Attributes:
      key: File stem of its outputs ("table1_paper").
      title: Heading.
      paper_table: 1 or 2, the paper's table it reproduces.
      problem: One line: the map or scene, start, goal, how it was sensed.
      results: (entry, result) per row, in order.
      paper: The paper's numbers by row label.
      relations: The paper's relations, evaluated.
      info: Map facts: shape, cells, free (None if not classified), obs, start,
        goal, d(start, goal), source, sensing.
      notes: Extra lines (checks against references).
      explanations: Why failed relations failed, with the measured numbers.
      wall_time: Time to run every row [s].
    """

    key: str
    title: str
    paper_table: int
    problem: str
    results: tuple[tuple[Entry, PlanResult], ...]
    paper: Mapping[str, Numbers]
    relations: tuple[Relation, ...]
    info: Mapping[str, Any]
    notes: tuple[str, ...] = ()
    explanations: tuple[str, ...] = ()
    wall_time: float = 0.0

    def result(self, label: str) -> PlanResult | None:
        for e, r in self.results:
            if e.label == label:
                return r
        return None


def run_table(
    key: str,
    title: str,
    world: World,
    start: Cell,
    goal: Cell,
    entries: Sequence[Entry] | None,
    *,
    paper_table: int,
    problem: str,
    info: Mapping[str, Any] | None = None,
    notes: Sequence[str] = (),
    corner_cutting: bool = True,
    log: Log | None = None,
) -> TableRun:
    """Run every entry on one problem (lazily sensed) and evaluate the relations.

    Args:
      world: What the planners sense; each entry gets a fresh sensor.
      entries: The rows; None: the paper table's (:func:`table1_entries`,
        :func:`table2_entries`).
      paper_table: 1 or 2, whose numbers go beside and set the relations' paper ratios.
      info: Map facts for the outputs (shape, free, obs, source...).
    """
    if paper_table not in (1, 2):
        raise ValueError(f"paper_table must be 1 or 2, got {paper_table}")
    paper = PAPER_TABLE1 if paper_table == 1 else PAPER_TABLE2
    if entries is None:
        entries = table1_entries() if paper_table == 1 else table2_entries()

    def report(e: Entry, r: PlanResult) -> None:
        if log is not None:
            log(f"  {e.label:11} {r.summary()}")

    t0 = time.perf_counter()
    results = compare(world, start, goal, entries, corner_cutting=corner_cutting, on_result=report)
    wall = time.perf_counter() - t0
    measured = {e.label: numbers_of(r) for e, r in results}
    relations = check_relations(measured, paper={k: v for k, v in paper.items()})
    facts: dict[str, Any] = {
        "shape": list(world.shape),
        "cells": math.prod(world.shape),
        "start": list(start),
        "goal": list(goal),
        "d_start_goal": distance(start, goal),
        "corner_cutting": corner_cutting,
        **(info or {}),
    }
    run = TableRun(
        key=key,
        title=title,
        paper_table=paper_table,
        problem=problem,
        results=tuple(results),
        paper=paper,
        relations=relations,
        info=facts,
        notes=tuple(notes),
        wall_time=wall,
    )
    return dataclasses.replace(run, explanations=tuple(explain(run)))


def map_facts(occupancy: BoolGrid) -> dict[str, int]:
    """Obs, Free, and Free cells next to an Obs cell (3^m - 1 neighbours, outside = Obs)."""
    from scipy import ndimage

    occ = np.asarray(occupancy, dtype=bool)
    padded = np.pad(occ, 1, constant_values=True)
    near = ndimage.binary_dilation(padded, structure=np.ones((3,) * occ.ndim, dtype=bool))
    inner = near[(slice(1, -1),) * occ.ndim]
    obs = int(occ.sum())
    return {"obs": obs, "free": occ.size - obs, "boundary_free": int((inner & ~occ).sum())}


def with_free_cells(run: TableRun, occupancy: BoolGrid) -> TableRun:
    """The run with its map's Free and Obs counts (once the grid is classified)."""
    info = {**run.info, **map_facts(occupancy)}
    p = run.paper_table
    problem = prose(
        "free_cells", problem=run.problem, free=info["free"], obs=info["obs"],
        paper_free=PAPER_FREE[p], paper_obs=PAPER_CELLS[p] - PAPER_FREE[p],
    )  # fmt: skip
    run = dataclasses.replace(run, info=info, problem=problem)
    return dataclasses.replace(run, explanations=tuple(explain(run)))


# -- explaining failed relations ---------------------------------------------------


def _share(n: float, free: int | None) -> str:
    return f"{100 * n / free:.1f} %" if free else "?"


@dataclasses.dataclass(frozen=True)
class SweepStats:
    """What the statistics sweeps measured (their ``*.summary.json``), to set one
    problem's failed relation beside its family's hold-rate and HD-I's S split.

    Attributes:
      relations: (family, relation text) -> the summary's relation entry.
      planners: (family, planner label, options text) -> metric quartiles, from the
        alpha sweep (part 3) and the tables.
      size: The sweep size read ("full" or "reduced").
    """

    relations: Mapping[tuple[str, str], Mapping[str, Any]]
    planners: Mapping[tuple[str, str, str], Mapping[str, Any]]
    size: str

    @classmethod
    def load(cls, folder: Path) -> SweepStats | None:
        """The summaries in ``folder`` (full size if there, else reduced), or None."""
        for size in ("full", "reduced"):
            files = sorted(folder.glob(f"*-{size}.summary.json"))
            if not files:
                continue
            rels: dict[tuple[str, str], Mapping[str, Any]] = {}
            plans: dict[tuple[str, str, str], Mapping[str, Any]] = {}
            for f in files:
                doc = json.loads(f.read_text())
                for r in doc["relations"]:
                    if r["problems"] and not r["variant"]:
                        rels[(r["family"], r["relation"])] = r
                for p in doc["planners"]:
                    plans[(p["family"], p["label"], p["options"])] = p["metrics"]
            return cls(rels, plans, size)
        return None


def _family(run: TableRun) -> str:
    """The sweep family of a worked example: ``table1_paper`` -> ``paper``."""
    return run.key.split("_", 1)[1]


def explain(run: TableRun, sweep: SweepStats | None = None) -> list[str]:
    """For each failed relation, the measured numbers that say why it failed: this
    problem's and its family's hold-rate in the statistics sweep; the last failed
    relation that involves HD-I also says where HD-I's S went (``sweep``: default,
    the summaries under ``renders/tables/statistics``)."""
    if sweep is None:
        sweep = _sweep_stats()
    out: list[str] = []
    last_hdi: int | None = None  # the last failed relation with HD-I gets its S split
    free = run.info.get("free")
    pfree = PAPER_FREE[run.paper_table]
    d0 = float(run.info["d_start_goal"])
    for rel in run.relations:
        if rel.held is not False:
            continue
        s = rel.spec
        text = _EXPLAIN.get((s.metric, s.left, s.op, s.right))
        if text is None:
            parts = [prose("explain_failed", text=s.text, line=rel.line())]
        else:
            parts = [text(run, rel, free, pfree, d0)]
        got = sweep.relations.get((_family(run), s.text)) if sweep else None
        if got is not None and sweep is not None:
            q = got["ratio"]
            parts.append(prose(
                "explain_sweep", held=100 * got["hold_rate"], n=got["problems"],
                family=_family(run), median=q["median"], q1=q["q1"], q3=q["q3"],
                size=sweep.size,
            ))  # fmt: skip
        out.append(" ".join(parts))
        if "HD-I" in (s.left, s.right):
            last_hdi = len(out) - 1
    if last_hdi is not None and run.result("HD-I") is not None:
        out[last_hdi] += " " + _hdi_split(run, sweep)
    return out


def _sweep_stats() -> SweepStats | None:
    return SweepStats.load(default_out_dir() / "statistics")


def _hdi_split(run: TableRun, sweep: SweepStats | None) -> str:
    """Where this run's HD-I S went, and at the sweep's alphas on the Table-1 maps."""
    h = _r(run, "HD-I")
    b = backtracking(h.motion, h.goal)
    row = b.row()
    text = prose(
        "explain_hdi_split", s=b.S, p=h.P, new=100 * b.S_new / b.S,
        steps=row["steps_back"], step_share=100 * (b.S_back - b.S_switch) / b.S,
        switches=b.switches, switch_share=100 * b.S_switch / b.S,
        walk=row["switch_walk_median"] or 0.0, gain=row["switch_gain_median"] or 0.0,
        alpha=h.options.get("alpha"),
    )  # fmt: skip
    if sweep is None:
        return text
    by_alpha = [
        (a, m)
        for (fam, label, opts), m in sweep.planners.items()
        if fam == _family(run) and label == "HD-I" and (a := _alpha_of(opts)) is not None
    ]
    if len(by_alpha) >= 2:
        by_alpha.sort(key=lambda am: am[0])
        shares = ", ".join(
            prose(
                "explain_hdi_alpha",
                alpha=a,
                share=100 * m["S_switch/S"]["median"],
                sp=m["S/P"]["median"],
            )
            for a, m in by_alpha
            if m.get("S_switch/S", {}).get("n")
        )
        text += " " + prose("explain_hdi_sweep", family=_family(run), shares=shares)
    return text


def _alpha_of(options: str) -> float | None:
    """alpha from a summary's options text ("alpha=0.03"), or None."""
    for part in options.split(", "):
        if part.startswith("alpha="):
            return float(part.removeprefix("alpha="))
    return None


def _r(run: TableRun, label: str) -> PlanResult:
    r = run.result(label)
    assert r is not None
    return r


def _explain_n_astar_bf(
    run: TableRun, rel: Relation, free: int | None, pfree: int, d0: float
) -> str:
    a, b = _r(run, "A*"), _r(run, "BF")
    pa, pb = run.paper["A*"], run.paper["BF"]
    first = prose(
        "explain_n_astar_bf", text=rel.spec.text, ratio=rel.ratio, much=MUCH,
        a_share=_share(a.N, free), pa_share=_share(pa.N, pfree),
        b_share=_share(b.N, free), pb_share=_share(pb.N, pfree),
    )  # fmt: skip
    parts = [first]
    if free and a.N / free < pa.N / pfree:
        parts.append(prose("explain_n_astar_bf_detour", p=a.P, detour=a.P / d0))
    if free and b.N / free > pb.N / pfree:
        parts.append(prose("explain_n_astar_bf_pockets"))
    return " ".join(parts)


def _explain_n_bf_hdi(run: TableRun, rel: Relation, free: int | None, pfree: int, d0: float) -> str:
    b, h = _r(run, "BF"), _r(run, "HD-I")
    text = prose(
        "explain_n_bf_hdi", text=rel.spec.text, ratio=rel.ratio, hits=h.hits, n=h.N,
        share=_share(h.N, free), bf_n=b.N,
    )  # fmt: skip
    edge = run.info.get("boundary_free")
    if edge is not None and free:
        text += " " + prose("explain_n_bf_hdi_edge", edge_share=_share(edge, free))
        text += prose("explain_n_bf_hdi_wide_edge") if edge / free >= 0.5 else "."
    return text


def _explain_n_class1_hdi(
    run: TableRun, rel: Relation, free: int | None, pfree: int, d0: float
) -> str:
    c, h, a = _r(run, rel.spec.left), _r(run, "HD-I"), _r(run, "A*")
    pc, ph, pa = run.paper[rel.spec.left], run.paper["HD-I"], run.paper["A*"]
    alpha = h.options.get("alpha")
    return prose(
        "explain_n_class1_hdi", text=rel.spec.text, ratio=rel.ratio, left=rel.spec.left,
        walk=c.P / a.P, paper_walk=pc.P / pa.P, alpha=alpha, s=h.S, p=h.P, sp=h.S / h.P,
        paper_sp=ph.S / ph.P, n=h.N, hits=h.hits, paper_n=ph.N,
    )  # fmt: skip


def _explain_s_bf_hdi(run: TableRun, rel: Relation, free: int | None, pfree: int, d0: float) -> str:
    b, h = _r(run, "BF"), _r(run, "HD-I")
    return prose(
        "explain_s_bf_hdi", text=rel.spec.text, ratio=rel.ratio, b_slb=b.S_lb,
        h_sroute=h.S_route, b_sroute=b.S_route, route_ratio=b.S_route / h.S_route, n=h.N,
        hits=h.hits,
    )  # fmt: skip


def _explain_s_astar_bf(
    run: TableRun, rel: Relation, free: int | None, pfree: int, d0: float
) -> str:
    a, b = _r(run, "A*"), _r(run, "BF")
    return prose(
        "explain_s_astar_bf", text=rel.spec.text, ratio=rel.ratio, a_n=a.N, b_n=b.N,
        a_sroute=a.S_route, b_sroute=b.S_route,
    )  # fmt: skip


_EXPLAIN: Mapping[
    tuple[str, str, str, str | None], Callable[[TableRun, Relation, int | None, int, float], str]
] = {
    ("N", "A*", ">>", "BF"): _explain_n_astar_bf,
    ("N", "BF", ">", "HD-I"): _explain_n_bf_hdi,
    ("N", "Class1 CW", ">", "HD-I"): _explain_n_class1_hdi,
    ("N", "Class1 CCW", ">", "HD-I"): _explain_n_class1_hdi,
    ("S", "BF", ">>", "HD-I"): _explain_s_bf_hdi,
    ("S", "A*", ">", "BF"): _explain_s_astar_bf,
}
