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
from hdplan.reproduce._common import ALPHA, NONE, _repo_relative, default_out_dir
from hdplan.reproduce.relations import MUCH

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
        out.append(
            f"- {name}: N from {min(p['N'] for p in ok)} to {max(p['N'] for p in ok)}, "
            f"S from {min(p['S'] for p in ok):.0f} to {max(p['S'] for p in ok):.0f}, "
            f"P from {min(p['P'] for p in ok):.1f} to {max(p['P'] for p in ok):.1f}; "
            f"fewest visited nodes at {ALPHA} = {best['alpha']:g}."
        )
    two_d = next((v for k, v in sweeps.items() if k.startswith("2-D")), None)
    if isinstance(table1, dict) and two_d:
        class1 = {r["planner"]: r["N"] for r in table1["rows"] if r["planner"].startswith("Class1")}
        if class1:
            low = min(p["N"] for p in two_d)
            side = "above" if low > max(class1.values()) else "not always above"
            out.append(
                f"- On the Table-1 map HD-I's N is {side} Class1's "
                f"({', '.join(f'{k} {v}' for k, v in class1.items())}) at every {ALPHA} swept "
                f"(lowest {low})."
            )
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
        f"Summary of the paper's relations on each table (ratio left/right; for P(A*) "
        f"shortest: the next shortest P over P(A*); ≫ needs {MUCH:g}):",
        "",
        "| " + " | ".join(head) + " |",
        "|---|" + "---|" * (len(head) - 1),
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
        out.append("| " + " | ".join(row) + " |")
    return [*out, ""]


def write_results(out_dir: str | os.PathLike[str] | None = None) -> Path:
    """Assemble ``RESULTS.md`` (the README's Results section) from the JSON files in out_dir.

    Either script may run first; what has not been made yet is named with the
    command that makes it.
    """
    d = Path(out_dir) if out_dir is not None else default_out_dir()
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
        when = f" It took {total:.0f} s on this {run_doc.get('cpus', '?')}-core machine"
        if not cached:
            when += (
                f" ({classify:.0f} s of it classifying the 128³ grids for the C-space views; "
                "later runs load them from the cache)."
            )
        else:
            when += " with the classified 128³ grids in the cache; a first run classifies them"
            when += (
                f" too (about {first:.0f} s each here, benchmark [1] below)." if first else " too."
            )
    lines += [
        f"Everything below is regenerated by `python scripts/reproduce_tables.py` "
        f"(tables, relations, pictures, {ALPHA} sweep, into `{rel}/`).{when} The benchmark "
        "numbers come from `python scripts/bench.py`.",
        "",
        "Columns: N visited nodes, S the sum of moving distances (BF and A*: the "
        "paper's straight-segment lower bound S_lb; Class1, HD-I and D* Lite: the real "
        "motion S_route), P the path length, checks the distinct cells classified (collision "
        "checks), hits the hit nodes, time the planning time including sensing. "
        "The paper's numbers are beside; they come from other maps, so compare the "
        f'relations, not the numbers. "≫" is taken to mean a ratio of at least {MUCH:g}.',
        "",
    ]
    made = run_doc.get("tables", TABLE_ORDER)
    docs = {k: _read_json(d / f"{k}.json") if k in made else None for k in TABLE_ORDER}
    lines += _relation_summary({k: v for k, v in docs.items() if v is not None})
    regen = "Regenerate: `python scripts/reproduce_tables.py`"
    for key in TABLE_ORDER:
        doc = docs[key]
        if doc is None:
            if key == "table1_maze":
                lines += [
                    "### Table 1 on the Moving AI maze",
                    "",
                    "Not run: the maze was not found (`HDPLAN_BENCHMARKS`), or `--no-maze`.",
                    "",
                ]
            continue
        lines.append(doc["markdown"])
        pic = d / f"{key}.png"
        if pic.is_file():
            lines += [f"![{doc['title']}]({rel}/{pic.name})", ""]
        lines += [
            f"{regen} (`{rel}/{key}.md`, `.json`, one picture per planner "
            f"`{rel}/{key}_<planner>.png`).",
            "",
        ]
    sweep = d / "alpha_sweep.md"
    if sweep.is_file():
        lines += [
            f"### HD-I's {ALPHA}",
            "",
            f"HD-I scores OPEN nodes by q = {ALPHA}·m + h (m: the robot's route to the node, h: "
            f"its distance to the goal). N, S and P of HD-I for {ALPHA} from 0.01 to 0.99, on the "
            "Table-1 map and on the default scene (128³, planned on the classified grid: "
            "the same N, S and P as lazily).",
            "",
            sweep.read_text().split("\n", 2)[2],
            *_sweep_findings(
                _read_json(d / "alpha_sweep.json"), _read_json(d / "table1_paper.json")
            ),
            f"![HD-I's N, S, P against {ALPHA}]({rel}/alpha_sweep.png)",
            "",
            f"{regen} (`{rel}/alpha_sweep.png`, `.md`, `.json`).",
            "",
        ]
    bench = d / "bench.md"
    lines += ["### hdplan against its peers", ""]
    if bench.is_file():
        lines += [
            bench.read_text().split("\n", 2)[2],
            f"Regenerate: `python scripts/bench.py` (`{rel}/bench.md`, `.json`).",
        ]
    else:
        lines += ["Not measured yet: run `python scripts/bench.py`.", ""]
    return write_text(d / "RESULTS.md", "\n".join(lines).rstrip() + "\n")
