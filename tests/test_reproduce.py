"""hdplan.reproduce: the relation checker, the Table-1 map, the table writers, the sweep."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

import hdplan.reproduce as rp
from conftest import BENCHMARKS
from hdplan import maps
from hdplan.reproduce import _common
from hdplan.reproduce._common import ALPHA, NONE
from hdplan.reproduce.bench import bench_astar_vs_mcp, bench_lines, bench_markdown
from hdplan.reproduce.maze import load_maze
from hdplan.reproduce.paper_map import (
    PAPER_MAP_GOAL,
    PAPER_MAP_OBS,
    PAPER_MAP_START,
    draw_paper_map,
    load_paper_map,
    save_map_png,
)
from hdplan.reproduce.results import write_results
from hdplan.reproduce.sweep import alpha_sweep, plot_alpha_sweep, sweep_markdown
from hdplan.reproduce.table_outputs import map_pictures, table_markdown, table_text, write_table
from hdplan.reproduce.table_runs import TableRun, run_table, table1_entries
from hdplan.sweeps.relations import (
    MUCH,
    PAPER_TABLE1,
    RELATIONS,
    Numbers,
    Relation,
    RelationSpec,
    check_relations,
)
from hdplan.targets import benchmarks_dir, models_dir
from hdplan.world import ArrayWorld

# -- the relation checker -------------------------------------------------------------


def by_text(relations: tuple[Relation, ...]) -> dict[str, Relation]:
    return {r.spec.text: r for r in relations}


def test_relations_held_with_ratios_on_the_papers_numbers() -> None:
    rel = by_text(check_relations(PAPER_TABLE1, paper=PAPER_TABLE1))
    assert all(r.held for r in rel.values()), [r.line() for r in rel.values()]
    r = rel["N(A*) ≫ N(BF)"]
    assert r.ratio == pytest.approx(186384 / 30633)
    assert r.paper_ratio == pytest.approx(186384 / 30633) and r.paper_held
    assert rel["S(BF) ≫ S(HD-I)"].ratio == pytest.approx(2359953 / 2466)
    short = rel["P(A*) shortest"]
    assert short.right_label == "BF" and short.ratio == pytest.approx(1308 / 922)
    assert len(rel) == len(RELATIONS)


def test_much_greater_needs_the_ratio_five() -> None:
    spec = [RelationSpec("N", "A*", ">>", "BF")]
    held = check_relations({"A*": Numbers(500, 1, 1), "BF": Numbers(100, 1, 1)}, specs=spec)
    failed = check_relations({"A*": Numbers(499, 1, 1), "BF": Numbers(100, 1, 1)}, specs=spec)
    assert MUCH == 5.0
    assert held[0].held is True and held[0].ratio == pytest.approx(5.0)
    assert failed[0].held is False and failed[0].ratio == pytest.approx(4.99)
    assert "FAILED" in failed[0].line() and "4.99" in failed[0].line()
    assert "needs ≥ 5" in failed[0].line()


def test_greater_is_strict_and_shortest_allows_ties() -> None:
    m = {
        "A*": Numbers(10, 10, 100.0),
        "BF": Numbers(5, 5, 100.0),
        "HD-I": Numbers(5, 1, 150.0),
    }
    rel = by_text(check_relations(m))
    assert rel["N(BF) > N(HD-I)"].held is False
    assert rel["N(BF) > N(HD-I)"].ratio == pytest.approx(1.0)
    assert rel["P(A*) shortest"].held is True  # a tie with BF
    m["BF"] = Numbers(5, 5, 99.0)
    short = by_text(check_relations(m))["P(A*) shortest"]
    assert short.held is False and short.right_label == "BF"
    assert short.ratio == pytest.approx(0.99)


def test_rows_that_failed_are_not_evaluated_and_absent_rows_are_skipped() -> None:
    m: dict[str, Numbers | None] = {
        "A*": Numbers(1000, 1000, 10.0),
        "BF": None,
        "HD-I": Numbers(10, 10, 20.0),
    }
    rel = by_text(check_relations(m))
    assert "N(Class1 CW) > N(HD-I)" not in rel  # 3-D: no Class1 rows
    assert rel["N(A*) ≫ N(BF)"].held is None
    assert "n/a" in rel["N(A*) ≫ N(BF)"].line()
    assert "BF did not reach the goal" in rel["N(A*) ≫ N(BF)"].line()
    assert rel["P(A*) shortest"].held is True  # among the rows that reached the goal
    with pytest.raises(ValueError):
        check_relations(m, much=1.0)


# -- the Table-1 map ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_map() -> np.ndarray:
    return load_paper_map()


def test_paper_map_has_about_the_papers_obstacle_share(paper_map: np.ndarray) -> None:
    assert paper_map.shape == (512, 512) and paper_map.dtype == np.bool_
    share = paper_map.mean()
    assert abs(share - 0.12) <= 0.03, share
    assert share >= PAPER_MAP_OBS / paper_map.size  # filled up to the paper's count


def test_paper_map_start_and_goal_are_free_and_connected(paper_map: np.ndarray) -> None:
    s, g = PAPER_MAP_START, PAPER_MAP_GOAL
    assert not paper_map[s] and not paper_map[g]
    assert s[0] > 256 > s[1] and g[0] < 256 < g[1]  # lower left, upper right
    labels, _ = ndimage.label(~paper_map, structure=np.ones((3, 3), dtype=bool))
    assert labels[s] == labels[g] != 0


def test_the_generator_draws_the_shipped_map(paper_map: np.ndarray) -> None:
    drawn = draw_paper_map()
    # Pure numpy geometry: identical here; allow a few boundary cells elsewhere.
    assert int((drawn != paper_map).sum()) <= 20


def test_map_png_round_trip(tmp_path) -> None:
    occ = np.zeros((8, 10), dtype=bool)
    occ[2:5, 3] = True
    p = save_map_png(occ, tmp_path / "m.png")
    np.testing.assert_array_equal(maps.load(p), occ)


def test_load_maze_is_none_without_the_files(tmp_path) -> None:
    assert load_maze(tmp_path) is None


@pytest.mark.skipif(not (BENCHMARKS / "maze512-1-1.map.scen").is_file(), reason="no benchmarks")
def test_load_maze_picks_the_last_problem() -> None:
    m = load_maze(BENCHMARKS)
    assert m is not None
    assert m.index == m.count - 1
    problems = maps.load_scenarios(BENCHMARKS / "maze512-1-1.map.scen")
    assert m.scenario == problems[-1]
    assert m.scenario.bucket == max(p.bucket for p in problems)


# -- one table on a small map --------------------------------------------------------------


def small_map() -> tuple[np.ndarray, tuple[int, int], tuple[int, int]]:
    """A 48x48 map with a cup facing the start (lower left) and a wall."""
    occ = np.zeros((48, 48), dtype=bool)
    occ[18:21, 12:30] = True  # the cup's back
    occ[18:34, 27:30] = True  # its right side
    occ[8:11, 30:44] = True  # a wall near the goal
    return occ, (44, 20), (3, 40)


@pytest.fixture(scope="module")
def small_run() -> TableRun:
    occ, s, g = small_map()
    return run_table(
        "table1_small",
        "Table 1 on a small map",
        ArrayWorld(occ),
        s,
        g,
        table1_entries(),
        paper_table=1,
        problem="A 48x48 test map.",
        info={"obs": int(occ.sum()), "free": int((~occ).sum())},
        notes=["a note"],
    )


LABELS = ("BF", "A*", "Class1 CW", "Class1 CCW", "HD-I", "D* Lite")


def test_run_table_runs_every_row_and_checks_relations(small_run: TableRun) -> None:
    assert [e.label for e, _ in small_run.results] == list(LABELS)
    assert all(r.success for _, r in small_run.results)
    assert small_run.result("HD-I").options["alpha"] == 0.03  # type: ignore[union-attr]
    assert len(small_run.relations) == len(RELATIONS)
    astar = small_run.result("A*")
    assert astar is not None
    assert all(astar.P <= r.P + 1e-9 for _, r in small_run.results)
    rel = by_text(small_run.relations)
    assert rel["P(A*) shortest"].held is True
    failed = [r for r in small_run.relations if r.held is False]
    assert len(small_run.explanations) == len(failed)


def test_markdown_has_every_row_the_papers_numbers_and_the_relations(
    small_run: TableRun,
) -> None:
    md = table_markdown(small_run)
    table = [ln for ln in md.splitlines() if ln.startswith("| ")]
    assert table[0].startswith("| planner | status | N | S | S_lb | S_route | P | checks")
    assert "paper N" in table[0]
    for label in LABELS:
        row = next(ln for ln in table if ln.startswith(f"| {label} |"))
        if label not in PAPER_TABLE1:  # D* Lite is not in the paper
            assert row.rstrip(" |").endswith(" | ".join([NONE] * 3))
            continue
        paper = PAPER_TABLE1[label]
        assert row.rstrip(" |").endswith(str(int(paper.P)))
        assert str(int(paper.N)) in row
    hdi, dsl = small_run.result("HD-I"), small_run.result("D* Lite")
    assert hdi is not None and dsl is not None
    assert f"- N: HD-I {hdi.N}, D* Lite {dsl.N}; N(D* Lite)/N(HD-I) = {dsl.N / hdi.N:.2f}" in md
    for r in small_run.relations:
        assert r.line() in md
    assert "a note" in md and "ratio ≥ 5" in md
    text = table_text(small_run)
    assert all(label in text for label in LABELS)


def test_json_document_and_files(small_run: TableRun, tmp_path) -> None:
    files = write_table(small_run, tmp_path)
    assert [p.name for p in files] == ["table1_small.md", "table1_small.json"]
    doc = json.loads((tmp_path / "table1_small.json").read_text())
    assert [row["planner"] for row in doc["rows"]] == list(LABELS)
    for row, (_, r) in zip(doc["rows"], small_run.results, strict=True):
        assert (row["N"], row["P"], row["checks"]) == (r.N, r.P, r.checks)
        paper = PAPER_TABLE1.get(row["planner"])
        assert row["paper"] == (None if paper is None else dataclasses.asdict(paper))
    assert [v["metric"] for v in doc["versus"]] == ["N", "S", "P", "checks"]
    assert all(v["left"] == "HD-I" and v["right"] == "D* Lite" for v in doc["versus"])
    assert len(doc["relations"]) == len(small_run.relations)
    assert {"held", "ratio", "paper_ratio", "line"} <= set(doc["relations"][0])
    assert doc["much"] == 5.0 and doc["markdown"] == table_markdown(small_run)


def test_pictures_and_results_page(small_run: TableRun, tmp_path) -> None:
    occ, _, _ = small_map()
    files = map_pictures(small_run, occ, tmp_path)
    names = sorted(p.name for p in files)
    assert "table1_small.png" in names and "table1_small_hdi.png" in names
    assert len(files) == len(LABELS) + 1
    from PIL import Image

    from hdplan.render.mapimage import LABEL_MARGIN

    with Image.open(tmp_path / "table1_small_astar.png") as im:
        # 10 pixels a cell (at least 512 // 48), and the margins of the axis labels.
        assert im.size == (480 + LABEL_MARGIN, 480 + LABEL_MARGIN)
    write_table(small_run, tmp_path)
    # write_results reads the known table keys: save the small table under one.
    doc = json.loads((tmp_path / "table1_small.json").read_text())
    (tmp_path / "table1_paper.json").write_text(json.dumps(doc))
    page = write_results(tmp_path).read_text()
    assert page.startswith("## Results")
    assert "Table 1 on a small map" in page
    assert "python scripts/reproduce_tables.py" in page
    assert "run `python scripts/bench.py`" in page  # not measured yet
    assert "Not run: the maze was not found" in page


# -- the alpha sweep --------------------------------------------------------------------------


def test_alpha_sweep_table_and_plot(tmp_path) -> None:
    occ, s, g = small_map()
    pts = alpha_sweep(occ, s, g, (0.03, 0.5))
    assert [p.alpha for p in pts] == [0.03, 0.5]
    assert all(p.status == "success" and p.P > 0 and p.N > 0 for p in pts)
    md = sweep_markdown({"small": pts})
    assert md.splitlines()[0].startswith(f"| {ALPHA} | small: N | small: S | small: P |")
    assert len(md.splitlines()) == 2 + len(pts)
    out = plot_alpha_sweep(
        {"small": pts}, tmp_path / "sweep.png", marks={"small": 0.03}, shortest={"small": 40.0}
    )
    assert out.is_file() and out.stat().st_size > 1000


# -- the benchmark helpers ------------------------------------------------------------------


def test_astar_and_mcp_find_the_same_length() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((20, 20, 20)) < 0.25
    s, g = (0, 0, 0), (19, 19, 19)
    occ[s] = occ[g] = False
    labels, _ = ndimage.label(~occ, structure=np.ones((3, 3, 3), dtype=bool))
    assert labels[s] == labels[g]
    out = bench_astar_vs_mcp(occ, s, g)
    assert out["astar_P"] == pytest.approx(out["mcp_cost"], rel=1e-9)
    assert out["mcp_path_length"] == pytest.approx(out["mcp_cost"], rel=1e-9)
    assert math.isfinite(out["ratio"]) and out["ratio"] > 0


def test_bench_lines_format_a_document() -> None:
    doc = {
        "scene": "scene",
        "resolution": 7,
        "cpus": 2,
        "mujoco": "x",
        "classification": {
            "cells": 100,
            "free": 80,
            "project_s": 1.0,
            "project_cfg_per_s": 100.0,
            "threads": 2,
            "loop_samples": 10,
            "loop_s": 0.2,
            "loop_cfg_per_s": 50.0,
            "loop_extrapolated_s": 2.0,
            "ratio": 2.0,
            "agree": 10,
        },
        "astar_vs_mcp": {
            "astar_s": 1.0,
            "astar_P": 5.0,
            "astar_N": 7,
            "mcp_s": 0.5,
            "mcp_cost": 5.0,
            "mcp_path_length": 5.0,
            "ratio": 0.5,
        },
        "lazy_vs_eager": {
            "lazy_s": 0.1,
            "lazy_checks": 10,
            "eager_s": 2.0,
            "eager_checks": 100,
            "time_ratio": 20.0,
            "checks_ratio": 10.0,
            "same_result": True,
        },
        "rendering": {"error": "no GL"},
        "total_s": 3.0,
    }
    text = "\n".join(bench_lines(doc))
    assert "ratio (loop / project): 2.00x" in text
    assert "same length: True" in text
    assert "20x time, 10x checks" in text
    assert "unavailable (no GL)" in text
    assert bench_markdown(doc).startswith("# Benchmarks")


# -- the package's surface, its templates, the benchmark folder ----------------------------


def test_reproduce_exports_its_entry_points_only() -> None:
    """reproduce/ is a library with three entry points; the rest lives in its modules."""
    assert {"reproduce", "run_bench", "draw_paper_map"} <= set(rp.__all__)
    assert len(rp.__all__) <= 10
    assert all(callable(getattr(rp, name)) for name in rp.__all__)


def test_every_prose_key_used_is_a_template() -> None:
    """Each prose("key", ...) of the reproduce modules names a section of prose.md (shipped
    as package data), and every section is used."""
    sections = set(_common._prose())
    src = Path(_common.__file__).parent
    code = "\n".join(p.read_text() for p in src.glob("*.py"))
    used = set(re.findall(r'prose\(\s*"(\w+)"', code)) | set(re.findall(r'"(took_\w+)"', code))
    assert used == sections
    assert all(_common._prose()[k] for k in sections)  # none empty


def test_benchmarks_dir_is_the_environment_or_the_shipped_maps(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("HDPLAN_BENCHMARKS", str(tmp_path))
    assert benchmarks_dir() == tmp_path
    monkeypatch.delenv("HDPLAN_BENCHMARKS")
    assert benchmarks_dir() == models_dir() / "maps" / "movingai"
