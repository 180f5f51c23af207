"""``RESULTS.md`` (the README's Results section), assembled from the JSON files of a run.

:func:`write_results` reads what ``scripts/reproduce_tables.py`` and
``scripts/bench.py`` wrote into ``renders/tables/``; either may run first.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hdplan.files import write_text
from hdplan.reproduce._common import ALPHA, NONE, _repo_relative, prose
from hdplan.sweeps.compare import markdown_head, markdown_row
from hdplan.sweeps.relations import MUCH

TABLE_ORDER = ("table1_paper", "table1_maze", "table2_scene", "table2_scene_mesh")


def _read_json(p: Path) -> Any:
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _sweep_findings(sweeps: Any, table1: Any) -> list[str]:
    """Lines on what the sweep shows: the range of N, S, P per map, HD-I against Class1."""
    if not isinstance(sweeps, dict):
        return []
    out = []
    for name, pts in sweeps.items():
        ok = [p for p in pts if p["status"] == "success"]
        if not ok:
            continue
        best = min(ok, key=lambda p: (p["N"], p["alpha"]))
        lo = {m: min(p[m] for p in ok) for m in "NSP"}
        hi = {m: max(p[m] for p in ok) for m in "NSP"}
        ranges = {f"{m.lower()}_{end}": v[m] for end, v in (("lo", lo), ("hi", hi)) for m in v}
        out.append(prose("sweep_finding", name=name, best=best["alpha"], **ranges))
    two_d = next((v for k, v in sweeps.items() if k.startswith("2-D")), None)
    if isinstance(table1, dict) and two_d:
        class1 = {r["planner"]: r["N"] for r in table1["rows"] if r["planner"].startswith("Class1")}
        if class1:
            low = min(p["N"] for p in two_d)
            side = "above" if low > max(class1.values()) else "not always above"
            listed = ", ".join(f"{k} {v}" for k, v in class1.items())
            out.append(prose("sweep_vs_class1", side=side, class1=listed, low=low))
    return [*out, ""] if out else []


def _relation_summary(docs: Mapping[str, Any]) -> list[str]:
    """A table: one row per relation, one column per table, held or FAILED with the ratio."""
    if not docs:
        return []
    order: list[str] = []
    cells: dict[tuple[str, str], str] = {}
    for key, doc in docs.items():
        for r in doc["relations"]:
            if r["relation"] not in order:
                order.append(r["relation"])
            verdict = {True: "held", False: "**FAILED**", None: "n/a"}[r["held"]]
            ratio = f" {r['ratio']:.2f}" if r["ratio"] is not None else ""
            cells[(r["relation"], key)] = verdict + ratio
    names = {
        "table1_paper": "T1 paper512",
        "table1_maze": "T1 maze",
        "table2_scene": "T2 scene",
        "table2_scene_mesh": "T2 scene_mesh",
    }
    head = ["relation (ratio)", *(names.get(k, k) for k in docs), "paper"]
    out = [
        prose("relations_summary", much=MUCH),
        "",
        *markdown_head(head, left=len(head)),
    ]
    for rel_text in order:
        paper: dict[int, str] = {}
        for doc in docs.values():
            for r in doc["relations"]:
                if r["relation"] == rel_text and r["paper_ratio"] is not None:
                    paper.setdefault(
                        doc["paper_table"], f"{r['paper_ratio']:.2f} (T{doc['paper_table']})"
                    )
        row = [
            rel_text,
            *(cells.get((rel_text, k), NONE) for k in docs),
            ", ".join(paper[t] for t in sorted(paper)),
        ]
        out.append(markdown_row(row))
    return [*out, ""]


def write_results(out_dir: str | os.PathLike[str]) -> Path:
    """Assemble ``RESULTS.md`` (the README's Results section) from the JSON files in out_dir.

    Either script may run first; what has not been made yet is named with the
    command that makes it.
    """
    d = Path(out_dir)
    rel = _repo_relative(d)
    run_doc = _read_json(d / "run.json") or {}
    times = run_doc.get("times_s", {})
    lines = ["## Results", ""]
    total = times.get("total")
    classify = sum(v for k, v in times.items() if k.startswith("classify_"))
    cached = all(run_doc.get("cache_hits", {}).values())
    bench_doc = _read_json(d / "bench.json") or {}
    first = bench_doc.get("classification", {}).get("project_s")
    when = ""
    if total is not None:
        took = "took_uncached" if not cached else "took_cached_first" if first else "took_cached"
        cpus = run_doc.get("cpus", "?")
        when = " " + prose(took, total=total, cpus=cpus, classify=classify, first=first)
    lines += [
        prose("results_intro", rel=rel, when=when, mujoco=run_doc.get("mujoco", "?")),
        "",
        prose("columns", much=MUCH),
        "",
    ]
    made = run_doc.get("tables", TABLE_ORDER)
    docs = {k: _read_json(d / f"{k}.json") if k in made else None for k in TABLE_ORDER}
    lines += _relation_summary({k: v for k, v in docs.items() if v is not None})
    for key in TABLE_ORDER:
        doc = docs[key]
        if doc is None:
            if key == "table1_maze":
                lines += ["### Table 1 on the Moving AI maze", "", prose("maze_not_run"), ""]
            continue
        lines.append(doc["markdown"])
        pic = d / f"{key}.png"
        if pic.is_file():
            lines += [f"![{doc['title']}]({rel}/{pic.name})", ""]
        lines += [prose("regenerate_table", rel=rel, key=key), ""]
    sweep = d / "alpha_sweep.md"
    if sweep.is_file():
        lines += [
            f"### HD-I's {ALPHA}",
            "",
            prose("alpha_sweep"),
            "",
            sweep.read_text().split("\n", 2)[2],
            *_sweep_findings(
                _read_json(d / "alpha_sweep.json"), _read_json(d / "table1_paper.json")
            ),
            f"![HD-I's N, S, P against {ALPHA}]({rel}/alpha_sweep.png)",
            "",
            prose("regenerate_sweep", rel=rel),
            "",
        ]
    bench = d / "bench.md"
    lines += ["### hdplan against its peers", ""]
    if bench.is_file():
        lines += [
            bench.read_text().split("\n", 2)[2],
            prose("regenerate_bench", rel=rel),
        ]
    else:
        lines += [prose("bench_missing"), ""]
    return write_text(d / "RESULTS.md", "\n".join(lines).rstrip() + "\n")
