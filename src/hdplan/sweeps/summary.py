"""A sweep's rows as statistics: metric quartiles, and the paper's relations as hold-rates.

:func:`summarize` groups the rows of :func:`hdplan.sweeps.read_rows` by target
family and planner (medians and quartiles of N, S, P, checks and time over the
successful runs), and evaluates the paper's relations
(:data:`hdplan.sweeps.relations.RELATIONS`, with
:func:`~hdplan.sweeps.relations.check_relations`) on every problem: the share
of problems where each held, and the median ratio with its quartiles, beside the
paper's ratio. :meth:`Summary.markdown` writes the tables, :func:`plot_ratios`
the box plots.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hdplan.files import atomic_output, write_text
from hdplan.planners.backtrack import STEP_BACK
from hdplan.sweeps.compare import markdown_head, markdown_row
from hdplan.sweeps.relations import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    RELATIONS,
    Numbers,
    check_relations,
)
from hdplan.sweeps.tasks import label_of

METRICS = ("N", "S", "P", "checks", "time")
#: Derived per run: S/P, how far the robot moved per unit of the path it selected
#: (1 for a robot that walks only its path; the paper's HD-I: 2466/1365 = 1.81).
RATIO_METRICS = ("S/P",)
#: Derived per run of a sensor-based planner from its motion (:mod:`hdplan.planners.backtrack`):
#: the shares of S walked back over known cells and walked in front switches, the
#: number of front switches, and each run's median switch length and h gained.
BACKTRACK_METRICS = (
    "S_back/S",
    "S_switch/S",
    "switches",
    "switch_walk_median",
    "switch_gain_median",
)

# The columns of the two Markdown tables of Summary.markdown.
PLANNER_COLUMNS = ("family", "planner", "runs", "success", "N", "S", "P", "checks",
                   "time [s]", "S/P")  # fmt: skip
RELATION_COLUMNS = ("family", "relation", "held", "ratio: median [IQR]", "paper")

# The ratio plot is logarithmic: smaller ratios are drawn at this one (a 0 would vanish).
MIN_PLOTTED_RATIO = 1e-3


@dataclasses.dataclass(frozen=True)
class Quartiles:
    """Lower quartile, median and upper quartile of n values (NaN when n = 0)."""

    q1: float
    median: float
    q3: float
    n: int

    @classmethod
    def of(cls, values: Iterable[float | None]) -> Quartiles:
        v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
        if v.size == 0:
            return cls(math.nan, math.nan, math.nan, 0)
        q1, med, q3 = np.percentile(v, [25, 50, 75])
        return cls(float(q1), float(med), float(q3), int(v.size))

    def text(self, digits: int = 3) -> str:
        if self.n == 0:
            return "\u2013"
        return f"{_g(self.median, digits)} [{_g(self.q1, digits)}\u2013{_g(self.q3, digits)}]"


def _g(v: float, digits: int) -> str:
    if abs(v) >= 10**digits:
        return f"{v:.0f}"
    return f"{v:.{digits}g}"


@dataclasses.dataclass(frozen=True)
class PlannerStats:
    """One planner (label and options) on one family: runs, successes, metric quartiles."""

    family: str
    label: str
    options: str
    runs: int
    successes: int
    metrics: Mapping[str, Quartiles]


@dataclasses.dataclass(frozen=True)
class RelationStats:
    """One relation of the paper on one family, over its problems.

    Attributes:
      family: The target family.
      variant: HD-I's options in this evaluation ("" when the sweep has one).
      relation: The relation's text ("N(A*) ≫ N(BF)").
      problems: Problems where it could be evaluated (its rows reached the goal).
      held: Of those, where it held.
      ratios: The measured ratios (left / right; "shortest": next shortest / P(A*)).
      paper_ratio, paper_held: The paper's ratio for the family's dimension.
      not_evaluated: Problems where a row it needs failed or is missing.
    """

    family: str
    variant: str
    relation: str
    problems: int
    held: int
    ratios: tuple[float, ...]
    paper_ratio: float | None
    paper_held: bool | None
    not_evaluated: int

    @property
    def hold_rate(self) -> float:
        return self.held / self.problems if self.problems else math.nan

    @property
    def quartiles(self) -> Quartiles:
        return Quartiles.of(self.ratios)


@dataclasses.dataclass(frozen=True)
class Summary:
    """A sweep's statistics (see the module docstring)."""

    rows: int
    problems: int
    planners: tuple[PlannerStats, ...]
    relations: tuple[RelationStats, ...]
    errors: int

    def markdown(self) -> str:
        """Two tables: planners (medians [IQR]) and relations (held %, ratio [IQR], paper)."""
        out = [
            f"{self.rows} runs on {self.problems} problems"
            + (f"; {self.errors} runs ended in an error (rerun to retry)" if self.errors else "")
            + ".",
            "",
            "Per family and planner, over the successful runs: median [lower\u2013upper quartile].",
            "",
            *markdown_head(PLANNER_COLUMNS, left=2),
        ]
        for p in self.planners:
            label = p.label + (f" ({p.options})" if p.options else "")
            cells = [p.metrics[m].text() for m in (*METRICS, *RATIO_METRICS)]
            rate = f"{100 * p.successes / p.runs:.0f} %" if p.runs else "\u2013"
            out.append(markdown_row([p.family, label, p.runs, rate, *cells]))
        walked = _walked(self)
        if walked:
            out += [
                "",
                "Where the sensor-based planners' S goes (their motion, "
                "`hdplan.planners.backtrack`): "
                "the shares of S walked back over known cells and in front switches (walks back "
                f"longer than {STEP_BACK:g} cells), front switches per run, and per run the "
                "median switch length and h gained by it [cells]: median [IQR] over the runs.",
                "",
                *markdown_head(
                    [
                        "family",
                        "planner",
                        "S/P",
                        "S_back/S",
                        "S_switch/S",
                        "switches",
                        "walk per switch",
                        "h gained per switch",
                    ],
                    left=2,
                ),
            ]
            for p in walked:
                label = p.label + (f" ({p.options})" if p.options else "")
                cells = [p.metrics[m].text() for m in ("S/P", *BACKTRACK_METRICS)]
                out.append(markdown_row([p.family, label, *cells]))
        if not any(r.problems for r in self.relations):
            return "\n".join(out) + "\n"
        out += [
            "",
            "The paper's relations on each problem (≫: ratio ≥ 5): held in X % of the problems "
            "where every row it compares reached the goal; the ratio (left/right; for "
            '"P(A*) shortest": the next shortest P over P(A*)) as median [IQR].',
            "",
            *markdown_head(RELATION_COLUMNS, left=2),
        ]
        for r in self.relations:
            if not r.problems:
                continue  # a relation no problem could decide (e.g. a planner not run)
            fam = r.family + (f" ({r.variant})" if r.variant else "")
            held = f"{100 * r.hold_rate:.0f} % ({r.held}/{r.problems})" if r.problems else "\u2013"
            if r.paper_ratio is None:
                paper = "\u2013"
            else:
                paper = f"{r.paper_ratio:.2f}, {'held' if r.paper_held else 'failed'}"
            out.append(markdown_row([fam, r.relation, held, r.quartiles.text(), paper]))
        return "\n".join(out) + "\n"

    def to_dict(self) -> dict[str, Any]:
        def q(x: Quartiles) -> dict[str, Any]:
            return dataclasses.asdict(x)

        return {
            "rows": self.rows,
            "problems": self.problems,
            "errors": self.errors,
            "planners": [
                {
                    **{
                        k: getattr(p, k)
                        for k in ("family", "label", "options", "runs", "successes")
                    },
                    "metrics": {m: q(v) for m, v in p.metrics.items()},
                }
                for p in self.planners
            ],
            "relations": [
                {
                    "family": r.family,
                    "variant": r.variant,
                    "relation": r.relation,
                    "problems": r.problems,
                    "held": r.held,
                    "hold_rate": r.hold_rate,
                    "ratio": q(r.quartiles),
                    "paper_ratio": r.paper_ratio,
                    "paper_held": r.paper_held,
                    "not_evaluated": r.not_evaluated,
                }
                for r in self.relations
            ],
        }


def _options_text(options: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(options.items()) if k != "direction")


def _relabelled(row: Mapping[str, Any]) -> Mapping[str, Any]:
    """The row, with its registry label where its label is its planner's name (rows
    written before a sweep took every label from the registry said "dstar_lite" where
    the tables say "D* Lite"), so that old and new rows fall into one group."""
    planner = row.get("planner")
    if row.get("label") != planner or not isinstance(planner, str):
        return row
    label = label_of(planner, row.get("sweep_options", {}))
    return row if label == planner else {**row, "label": label}


def summarize(rows: Sequence[Mapping[str, Any]]) -> Summary:
    """The statistics of a sweep's rows (one row per key: a repeated key counts once)."""
    unique: dict[str, Mapping[str, Any]] = {}
    for r in rows:
        unique.setdefault(str(r["key"]), r)
    good = [_relabelled(r) for r in unique.values() if r.get("status") != "error"]
    errors = len(unique) - len(good)

    by_planner: dict[tuple[str, str, str], list[Mapping[str, Any]]] = {}
    for r in good:
        opts = _options_text(r.get("sweep_options", {}))
        by_planner.setdefault((r["family"], r["label"], opts), []).append(r)
    planners = []
    for (family, label, opts), rs in sorted(by_planner.items()):
        ok = [r for r in rs if r["status"] == "success"]
        # OMPL's rows have no N or S (None): they do not sense their way.
        metrics = {m: Quartiles.of(_number(r.get(m)) for r in ok) for m in METRICS}
        metrics["S/P"] = Quartiles.of(
            r["S"] / r["P"] for r in ok if r.get("S") is not None and (r.get("P") or 0) > 0
        )
        walked = [r for r in ok if r.get("S_back") is not None and (r.get("S") or 0) > 0]
        metrics["S_back/S"] = Quartiles.of(r["S_back"] / r["S"] for r in walked)
        metrics["S_switch/S"] = Quartiles.of(r["S_switch"] / r["S"] for r in walked)
        for m in BACKTRACK_METRICS[2:]:
            metrics[m] = Quartiles.of(_number(r.get(m)) for r in walked)
        planners.append(PlannerStats(family, label, opts, len(rs), len(ok), metrics))

    # Problems: one target's start/goal under one movement rule and resolution.
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    for r in good:
        pk = (r["family"], r["target_hash"], r["problem"], r["corner_cutting"], r["resolution"])
        groups.setdefault(pk, []).append(r)
    acc: dict[tuple[str, str, str], dict[str, Any]] = {}
    for (family, *_), rs in groups.items():
        hdi_variants = sorted(
            {_options_text(r.get("sweep_options", {})) for r in rs if r["label"] == "HD-I"}
        ) or [""]
        many = len(hdi_variants) > 1
        ndim = len(rs[0]["start"])
        paper = PAPER_TABLE1 if ndim == 2 else PAPER_TABLE2
        for variant in hdi_variants:
            measured: dict[str, Numbers | None] = {}
            for r in rs:
                if r["label"] == "HD-I" and _options_text(r.get("sweep_options", {})) != variant:
                    continue
                if r["label"] in measured:
                    continue
                if r.get("N") is None and r["status"] == "success":
                    continue  # OMPL's rows: no N or S, in none of the paper's relations
                ok = r["status"] == "success"
                measured[r["label"]] = Numbers(r["N"], r["S"], r["P"]) if ok else None
            for rel in check_relations(measured, paper=paper, specs=RELATIONS):
                a = acc.setdefault(
                    (family, variant if many else "", rel.spec.text),
                    {
                        "held": 0,
                        "ratios": [],
                        "na": 0,
                        "paper": rel.paper_ratio,
                        "paper_held": rel.paper_held,
                    },
                )
                if rel.held is None or rel.ratio is None:
                    a["na"] += 1
                    continue
                a["held"] += int(rel.held)
                a["ratios"].append(float(rel.ratio))
    order = {spec.text: i for i, spec in enumerate(RELATIONS)}
    relations = [
        RelationStats(
            fam,
            var,
            text,
            len(a["ratios"]),
            a["held"],
            tuple(a["ratios"]),
            a["paper"],
            a["paper_held"],
            a["na"],
        )
        for (fam, var, text), a in sorted(
            acc.items(), key=lambda kv: (kv[0][0], kv[0][1], order[kv[0][2]])
        )
    ]
    return Summary(len(unique), len(groups), tuple(planners), tuple(relations), errors)


def plot_ratios(summary: Summary, out_path: str | os.PathLike[str]) -> Path:
    """Box plots of each relation's ratios per family (log scale), the paper's ratio marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fams = sorted({(r.family, r.variant) for r in summary.relations})
    n = max(1, len(fams))
    fig = Figure(figsize=(6.5, 1.2 + 2.6 * n), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for ax, (fam, var) in zip(axes, fams, strict=False):
        rels = [r for r in summary.relations if (r.family, r.variant) == (fam, var) and r.ratios]
        if not rels:
            ax.set_axis_off()
            continue
        data = [np.clip(r.ratios, MIN_PLOTTED_RATIO, None) for r in rels]
        ax.boxplot(
            data, orientation="horizontal", whis=(5, 95), showfliers=True, flierprops={"ms": 2}
        )
        ax.set_yticks(
            range(1, len(rels) + 1),
            [f"{r.relation} ({100 * r.hold_rate:.0f} %)" for r in rels],
            fontsize="small",
        )
        for i, r in enumerate(rels, start=1):
            if r.paper_ratio is not None:
                ax.plot([r.paper_ratio], [i], "r*", ms=9, label="paper" if i == 1 else None)
        ax.axvline(1.0, color="grey", lw=0.8)
        ax.axvline(5.0, color="grey", lw=0.8, ls=":")
        ax.set_xscale("log")
        ax.invert_yaxis()
        ax.set_title(
            f"{fam}{f' ({var})' if var else ''}: ratio per problem (held %)", fontsize="medium"
        )
        ax.grid(True, which="both", axis="x", alpha=0.3)
    axes[-1].set_xlabel("ratio (left/right); 1 and 5 marked; red star: the paper")
    fig.tight_layout()
    out = Path(out_path)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format="png")
    return out


def _number(v: Any) -> float | None:
    return None if v is None else float(v)


def summary_paths(results: Path) -> dict[str, Path]:
    """Where the summary of ``results`` goes: ``<stem>.summary.md``, ``.json``, ``.png``."""
    stem = results.with_suffix("")
    return {s: stem.with_name(f"{stem.name}.summary.{s}") for s in ("md", "json", "png")}


def write_summary(results: str | os.PathLike[str], summary: Summary) -> list[Path]:
    """Write the summary's Markdown, JSON and figure beside the results file."""
    paths = summary_paths(Path(results))
    if Path(results).resolve() in {p.resolve() for p in paths.values()}:
        raise ValueError(f"the summary would overwrite {results}")
    write_text(paths["md"], summary.markdown())
    doc = _finite(summary.to_dict())
    write_text(paths["json"], json.dumps(doc, indent=1, allow_nan=False) + "\n")
    if any(r.ratios for r in summary.relations) or not _walked(summary):
        plot_ratios(summary, paths["png"])
    else:  # a sweep of one sensor-based planner (e.g. HD-I's alpha sweep): where S goes
        plot_backtracking(summary, paths["png"])
    return list(paths.values())


def _walked(summary: Summary) -> list[PlannerStats]:
    return [p for p in summary.planners if p.metrics.get("switches", Quartiles.of(())).n]


def plot_backtracking(summary: Summary, out_path: str | os.PathLike[str]) -> Path:
    """Per family, S/P and the shares of S walked back and in front switches, median
    with quartile bars, for each planner variant (e.g. HD-I at each alpha)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    walked = _walked(summary)
    fams = sorted({p.family for p in walked})
    fig = Figure(figsize=(7.5, 0.6 + 2.4 * max(1, len(fams))), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(max(1, len(fams)), 2, squeeze=False)
    for (ax_sp, ax_share), fam in zip(axes, fams, strict=False):
        ps = [p for p in walked if p.family == fam]
        x = np.arange(len(ps))
        names = [p.options or p.label for p in ps]
        for ax, keys in ((ax_sp, ("S/P",)), (ax_share, ("S_back/S", "S_switch/S"))):
            for k, key in enumerate(keys):
                q = [p.metrics[key] for p in ps]
                med = np.array([v.median for v in q])
                err = np.array([[v.median - v.q1 for v in q], [v.q3 - v.median for v in q]])
                ax.errorbar(x + 0.08 * k, med, yerr=err, marker="o", capsize=3, label=key)
            ax.set_xticks(x, names, fontsize="small")
            ax.grid(True, axis="y", alpha=0.3)
        ax_sp.set_ylabel("S/P")
        ax_sp.set_title(f"{fam}: S/P (median, quartiles)", fontsize="medium")
        ax_share.set_ylim(0, 1)
        ax_share.set_title(f"{fam}: share of S walked back", fontsize="medium")
        ax_share.legend(fontsize="small")
    fig.tight_layout()
    out = Path(out_path)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format="png")
    return out


def _finite(o: Any) -> Any:
    """The document with NaN and infinite numbers as None (strict JSON)."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    return o
