"""Sweeps on real Dask (a LocalCluster of worker processes): same rows as serial, no row
lost or doubled when a worker or the client dies, damaged results files handled, and
the summary's hold-rates checked against a direct count."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import distributed
import numpy as np
import pytest
from PIL import Image

from conftest import BENCHMARKS, MODELS
from hdplan import cli
from hdplan.sweeps import (
    RUN_FIELDS,
    ProblemSource,
    SweepFileError,
    build_tasks,
    option_grid,
    random_pairs,
    read_rows,
    run_tasks,
    scenario_problems,
)
from hdplan.sweeps.summary import summarize

SRC = Path(__file__).resolve().parents[1] / "src"


def _map_file(folder: Path, name: str, n: int, seed: int) -> Path:
    """A seeded random map of rectangles, n x n, written as a PNG (dark = Obs)."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((n, n), dtype=bool)
    for _ in range(n // 4):
        r, c = rng.integers(0, n, 2)
        h, w = rng.integers(2, max(3, n // 6), 2)
        occ[r : r + h, c : c + w] = True
    path = folder / f"{name}.png"
    Image.fromarray(np.where(occ, 0, 255).astype(np.uint8), mode="L").save(path)
    return path


def _comparable(rows: Any) -> dict[str, dict[str, Any]]:
    """Rows by key, without the fields that differ between two runs (time, worker)."""
    return {r["key"]: {k: v for k, v in r.items() if k not in RUN_FIELDS} for r in rows}


@pytest.fixture(scope="module")
def client() -> Any:
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        yield c


@pytest.fixture(scope="module")
def small_tasks(tmp_path_factory: pytest.TempPathFactory) -> list[Any]:
    """2 maps x 10 random pairs x BF, A*, Class1 CW/CCW, HD-I = 100 small tasks."""
    folder = tmp_path_factory.mktemp("maps")
    files = [_map_file(folder, f"rect-{i}", 32, seed=i) for i in range(2)]
    source = ProblemSource(pairs=10, seed=3, min_distance=12, min_hits=1)
    return build_tasks(files, source, option_grid(["bf", "astar", "class1", "hdi"], {}))


def test_two_workers_give_exactly_the_serial_rows(
    client: Any, small_tasks: list[Any], tmp_path: Path
) -> None:
    """Rows from 2 Dask worker processes equal rows run one by one in this process."""
    assert len({(t.target, t.problem.id) for t in small_tasks}) >= 20
    assert len(small_tasks) >= 40
    serial = run_tasks(small_tasks, tmp_path / "serial.jsonl", workers=0, progress=False)
    dask = run_tasks(small_tasks, tmp_path / "dask.jsonl", client=client, progress=False)
    assert serial.ran == dask.ran == len(small_tasks)
    a = read_rows(tmp_path / "serial.jsonl").rows
    b = read_rows(tmp_path / "dask.jsonl").rows
    assert _comparable(a) == _comparable(b)
    assert {r["worker"] for r in b} == {"0", "1"}  # both workers took part
    assert all(r["status"] == "success" for r in a)
    # "At least one hit": every HD-I run hit an obstacle.
    assert all(r["hits"] >= 1 for r in a if r["planner"] == "hdi")


def test_a_worker_killed_mid_sweep_loses_no_row_and_doubles_none(
    client: Any, small_tasks: list[Any], tmp_path: Path
) -> None:
    """Killing a worker process after a few rows: Dask reruns its tasks; each row once."""
    out = tmp_path / "killed.jsonl"
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    seen: list[str] = []

    def kill_after_five(row: dict[str, Any]) -> None:
        seen.append(row["key"])
        if len(seen) == 5:
            os.kill(victim, signal.SIGKILL)

    report = run_tasks(small_tasks, out, client=client, progress=False, on_row=kill_after_five)
    rows = read_rows(out).rows
    keys = [r["key"] for r in rows]
    assert sorted(keys) == sorted(t.key for t in small_tasks)  # none missing, none twice
    assert report.ran == len(small_tasks)
    assert [r.get("error") for r in rows if r["status"] == "error"] == []
    client.wait_for_workers(2, timeout=30)  # the nanny restarted it (the next tests use it)
    assert victim not in client.run(os.getpid).values()  # the worker really died


def test_distributed_classification_is_bit_for_bit_the_local_batch(
    client: Any, tmp_path: Path
) -> None:
    """sample on the cluster (small chunks, l = 4) caches the grid the local batch gives."""
    from hdplan.mujoco.scene import Scene
    from hdplan.sweeps.cluster import classify_on_cluster

    scene = Scene.from_file(MODELS / "hd_arm" / "scene.xml")
    local = scene.world(4, lazy=True, cache_dir=tmp_path / "local").occupancy()
    world = scene.world(4, lazy=True, cache_dir=tmp_path / "dask")
    grid = world.occupancy(classify=lambda w: classify_on_cluster(w, client, chunk=1000))
    assert grid.dtype == bool and grid.shape == (16, 16, 16)
    assert np.array_equal(grid, local)
    assert 0 < grid.sum() < grid.size
    again = scene.world(4, lazy=True, cache_dir=tmp_path / "dask")
    assert np.array_equal(again.occupancy(), local) and again.cache_hit


def test_distributed_certified_classification_is_the_local_certified_grid(
    client: Any, tmp_path: Path
) -> None:
    """Certified cells on the workers (their own certifier): the local certified grid."""
    from hdplan.mujoco.scene import Scene
    from hdplan.sweeps.cluster import classify_on_cluster

    scene = Scene.from_file(MODELS / "hd_arm" / "scene_plate.xml")
    local = scene.world(5, lazy=True, cache_dir=tmp_path / "l", cells="certified").occupancy()
    world = scene.world(5, lazy=True, cache_dir=tmp_path / "d", cells="certified")
    grid = world.occupancy(classify=lambda w: classify_on_cluster(w, client, chunk=4096))
    centre = scene.world(5, lazy=True, cache_dir=tmp_path / "c").occupancy()
    assert np.array_equal(grid, local)
    assert (grid & ~centre).any() and not (centre & ~grid).any()  # certified is stricter


def test_an_interrupted_sweep_resumes_with_only_the_missing_tasks(tmp_path: Path) -> None:
    """The client process killed mid-sweep (SIGKILL); a rerun runs only what is missing."""
    files = [_map_file(tmp_path, f"big-{i}", 128, seed=10 + i) for i in range(2)]
    out = tmp_path / "resume.jsonl"
    argv = [sys.executable, "-m", "hdplan", "sweep", *map(str, files), "--planners", "astar",
            "--pairs", "40", "--seed", "1", "--min-distance", "64", "--out", str(out),
            "--workers", "1", "--no-progress"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and out.read_bytes().count(b"\n") >= 5:
                break
            time.sleep(0.005)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = read_rows(out)
    assert 5 <= len(before.rows) < 80
    tasks = build_tasks(
        files,
        ProblemSource(pairs=40, seed=1, min_distance=64),
        option_grid(["astar"], {}),
    )
    ran: list[str] = []
    report = run_tasks(tasks, out, workers=0, progress=False, on_row=lambda r: ran.append(r["key"]))
    done = {r["key"] for r in before.rows}
    assert sorted(ran) == sorted(t.key for t in tasks if t.key not in done)
    assert report.skipped == len(done) and report.ran == len(tasks) - len(done)
    after = read_rows(out)
    assert not after.dropped
    assert sorted(r["key"] for r in after.rows) == sorted(t.key for t in tasks)


def _serial_file(tmp_path: Path, tasks: list[Any]) -> Path:
    out = tmp_path / "r.jsonl"
    run_tasks(tasks, out, workers=0, progress=False)
    return out


def test_a_truncated_last_line_is_redone(small_tasks: list[Any], tmp_path: Path) -> None:
    """A row cut off mid-write (no newline) is dropped and its run done again, once."""
    tasks = small_tasks[:12]
    out = _serial_file(tmp_path, tasks)
    data = out.read_bytes()
    cut = data.rstrip(b"\n").rfind(b"\n") + 1
    out.write_bytes(data[: cut + 40])  # the last row, half written
    read = read_rows(out)
    assert len(read.rows) == 11 and "incomplete" in read.dropped
    ran: list[str] = []
    report = run_tasks(tasks, out, workers=0, progress=False, on_row=lambda r: ran.append(r["key"]))
    assert report.ran == 1 and report.redone
    assert sorted(r["key"] for r in read_rows(out).rows) == sorted(t.key for t in tasks)
    assert out.read_bytes().endswith(b"\n")


def test_a_damaged_line_mid_file_is_a_clear_error_never_a_traceback(
    small_tasks: list[Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Garbage before the last row: SweepFileError naming the line; the CLI exits 2."""
    tasks = small_tasks[:6]
    out = _serial_file(tmp_path, tasks)
    lines = out.read_text().splitlines(keepends=True)
    lines[2] = "{not json\n"
    out.write_text("".join(lines))
    original = out.read_bytes()
    with pytest.raises(SweepFileError, match="line 3"):
        run_tasks(tasks, out, workers=0, progress=False)
    assert out.read_bytes() == original  # the file is left as it was
    target = tasks[0].target
    rc = cli.main(["sweep", target, "--pairs", "2", "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err
    assert rc == cli.EXIT_ERROR
    assert "line 3 is not a sweep result row" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    rc = cli.main(["sweep", "--summary", str(out)])
    assert rc == cli.EXIT_ERROR and "line 3" in capsys.readouterr().err


def test_the_results_file_is_never_an_input(small_tasks: list[Any], tmp_path: Path) -> None:
    """--out naming a target map, or a file that is not JSON Lines rows, is refused."""
    target = small_tasks[0].target
    before = Path(target).read_bytes()
    rc = cli.main(["sweep", target, "--pairs", "2", "--out", target, "--workers", "0"])
    assert rc == cli.EXIT_ERROR
    assert Path(target).read_bytes() == before
    text = tmp_path / "notes.jsonl"
    for content in ("hello\nworld\n", "hello"):
        text.write_text(content)
        with pytest.raises(SweepFileError, match="line 1"):
            read_rows(text)
        rc = cli.main(["sweep", target, "--pairs", "2", "--out", str(text), "--workers", "0"])
        assert rc == cli.EXIT_ERROR and text.read_text() == content  # left as it was


def test_summary_hold_rates_match_a_direct_count(small_tasks: list[Any], tmp_path: Path) -> None:
    """N(BF) > N(HD-I) and P(A*) shortest: the summary's counts equal counting the rows."""
    rows = read_rows(_serial_file(tmp_path, small_tasks)).rows
    by_problem: dict[tuple[str, str], dict[str, dict[str, Any]]] = {}
    for r in rows:
        by_problem.setdefault((r["target_hash"], r["problem"]), {})[r["label"]] = r
    bf_hdi = [p["BF"]["N"] > p["HD-I"]["N"] for p in by_problem.values()]
    shortest = [
        p["A*"]["P"] <= min(v["P"] for k, v in p.items() if k != "A*") + 1e-9
        for p in by_problem.values()
    ]
    s = summarize(rows)
    got = {r.relation: r for r in s.relations}
    assert s.problems == len(by_problem) == 20
    assert got["N(BF) > N(HD-I)"].held == sum(bf_hdi)
    assert got["N(BF) > N(HD-I)"].problems == 20
    assert got["P(A*) shortest"].held == sum(shortest) == 20  # A* is optimal
    ratios = sorted(p["BF"]["N"] / p["HD-I"]["N"] for p in by_problem.values())
    assert got["N(BF) > N(HD-I)"].quartiles.median == pytest.approx(float(np.median(ratios)))
    assert "N(BF) > N(HD-I)" in s.markdown()


def test_option_grids_and_the_registry() -> None:
    """--alpha LIST gives one HD-I per alpha; Class1 both directions; unknown names listed."""
    grid = option_grid(["bf", "class1", "hdi"], {"alpha": [0.03, 0.1, 0.5]})
    assert grid == [
        ("bf", {}),
        ("class1", {"direction": "cw"}),
        ("class1", {"direction": "ccw"}),
        ("hdi", {"alpha": 0.03}),
        ("hdi", {"alpha": 0.1}),
        ("hdi", {"alpha": 0.5}),
    ]
    with pytest.raises(Exception, match="known planners"):
        option_grid(["nope"], {})
    with pytest.raises(Exception, match="--alpha is an option of hdi"):
        option_grid(["bf"], {"alpha": [0.1]})


def test_random_pairs_are_free_far_apart_and_seeded() -> None:
    """Pairs: Free endpoints, distance >= the minimum, segment through Obs; same seed, same."""
    occ = np.zeros((40, 40), dtype=bool)
    occ[10:30, 18:22] = True

    def is_obs(c: np.ndarray) -> np.ndarray:
        return occ[tuple(c.T)]

    a = random_pairs(occ.shape, is_obs, 15, seed=5, min_distance=15, min_hits=1)
    b = random_pairs(occ.shape, is_obs, 15, seed=5, min_distance=15, min_hits=1)
    assert a == b
    for p in a:
        assert not occ[p.start] and not occ[p.goal]
        assert max(abs(x - y) for x, y in zip(p.start, p.goal, strict=True)) >= 10
        lo, hi = sorted((p.start[1], p.goal[1]))
        assert lo < 18 and hi > 21  # the segment crosses the wall's columns


@pytest.mark.skipif(not (BENCHMARKS / "arena.map.scen").is_file(), reason="no Moving AI maps")
def test_scenario_selection() -> None:
    """all, a bucket range (both ends included) and a seeded sample of arena.map.scen."""
    m = BENCHMARKS / "arena.map"
    every = scenario_problems(m, "all")
    assert len(every) == 160
    some = scenario_problems(m, "2:3")
    assert some and {p.info["bucket"] for p in some} == {2, 3}
    s1, s2 = scenario_problems(m, "7", seed=1), scenario_problems(m, "7", seed=1)
    assert s1 == s2 and len(s1) == 7 and len({p.id for p in s1}) == 7
    with pytest.raises(Exception, match="bucket range"):
        scenario_problems(m, "x")


def test_cli_sweep_writes_rows_and_summary(
    small_tasks: list[Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """hdplan sweep ... --out: rows with P and status; the summary beside; a rerun skips all."""
    target = small_tasks[0].target
    out = tmp_path / "cli.jsonl"
    argv = ["sweep", target, "--planners", "bf,hdi", "--pairs", "3", "--alpha", "0.03,0.5",
            "--out", str(out), "--workers", "0", "--no-progress"]  # fmt: skip
    assert cli.main(argv) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(rows) == 9 and all("P" in r and r["status"] == "success" for r in rows)
    assert (tmp_path / "cli.summary.md").is_file() and (tmp_path / "cli.summary.png").is_file()
    assert cli.main(argv) == 0
    assert "9 already there, 0 run now" in capsys.readouterr().out
    assert len(out.read_text().splitlines()) == 9


@pytest.mark.skipif(not (BENCHMARKS / "arena.map.scen").is_file(), reason="no Moving AI maps")
def test_readme_sweep_example_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """docs/sweeps.md's hdplan.sweep example, run in this process (workers=0) in a temp folder."""
    import re

    readme = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    m = re.search(r"From Python \(a script that starts.*?```python\n(.*?)```", readme, re.S)
    assert m is not None, "docs/sweeps.md lost its sweep example"
    code = m.group(1).replace("workers=2", "workers=0")
    code = code.replace("models/maps/movingai/arena.map", str(BENCHMARKS / "arena.map"))
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, Any] = {"__name__": "__main__"}
    exec(code, namespace)
    assert namespace["report"].ran == 40 * 4  # 40 scenarios x BF, A*, HD-I at two alphas
    assert len((tmp_path / "arena.jsonl").read_text().splitlines()) == 40 * 4


def test_two_sweeps_never_write_one_file(small_tasks: list[Any], tmp_path: Path) -> None:
    """While one sweep holds the results file, a second is refused with a clear message."""
    import fcntl

    out = tmp_path / "shared.jsonl"
    with out.open("a") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)  # as a running sweep holds it
        with pytest.raises(SweepFileError, match="being written by another sweep"):
            run_tasks(small_tasks[:3], out, workers=0, progress=False)
    assert run_tasks(small_tasks[:3], out, workers=0, progress=False).ran == 3


def test_random_paper_maps_and_the_table1_sweep(tmp_path: Path) -> None:
    """Random-only Table-1 maps: 12-13 % Obs, corners Free and joined; the sweep's tasks."""
    from scipy import ndimage

    from hdplan.reproduce import statistics
    from hdplan.reproduce.paper_map import PAPER_MAP_GOAL, PAPER_MAP_START, draw_paper_map

    a = draw_paper_map(5, designed=False)
    assert 0.12 <= a.mean() <= 0.13
    assert not a[PAPER_MAP_START] and not a[PAPER_MAP_GOAL]
    labels, _ = ndimage.label(~a, structure=np.ones((3, 3), dtype=bool))
    assert labels[PAPER_MAP_START] == labels[PAPER_MAP_GOAL]
    assert not np.array_equal(a, draw_paper_map(6, designed=False))
    scale = statistics.Scale("tiny", maps=1, pairs=2, maze=0, arena=2, scene_pairs=0, seed=5)
    tasks = statistics.table1_tasks(scale, tmp_path, client=None)
    assert (tmp_path / "paper-random-0005.png").is_file()
    fams = {(t.family, t.problem.id) for t in tasks}
    assert ("paper-random", "corners") in fams
    assert sum(1 for f, _ in fams if f == "paper") == 2
    assert {t.planner for t in tasks} == {"bf", "astar", "class1", "hdi"}
    per_problem = {len([t for t in tasks if (t.family, t.problem.id) == k]) for k in fams}
    assert per_problem == {5}  # BF, A*, Class1 CW and CCW, HD-I


def test_ompl_planners_join_a_scene_sweep_and_are_left_out_on_maps(tmp_path: Path) -> None:
    """The sweep accepts OMPL's planners: rows with P, checks and the dense re-check,
    no N or S; a map target leaves them out and says so; the summary still adds up."""
    if os.environ.get("HDPLAN_REQUIRE_PEERS"):
        from hdplan.planners import peers

        peers.require_ompl()
    else:
        pytest.importorskip("ompl", reason="OMPL is the extra hdplan[peers]")
    from hdplan.sweeps import sweep

    said: list[str] = []
    out = tmp_path / "peers.jsonl"
    report = sweep(
        [MODELS / "hd_arm" / "scene.xml", _map_file(tmp_path, "m", 16, seed=3)],
        out=out, planners=["hdi", "rrtconnect"], options={"seed": [1, 2]}, pairs=2, seed=1,
        resolution=5, workers=0, time_limit=2.0, progress=False, log=said.append,
        cache_dir=tmp_path / "cache",
    )  # fmt: skip
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    peer_rows = [r for r in rows if r["planner"] == "rrtconnect"]
    assert {r["options"]["seed"] for r in peer_rows} == {1, 2}
    for r in peer_rows:
        assert r["kind"] == "scene" and r["status"] == "success"
        assert r["N"] is None and r["S"] is None and r["P"] > 0 and r["checks"] > 0
        assert r["dense_ok"] in (True, False)
    assert any("rrtconnect left out" in s for s in said)
    assert report is not None


def test_scene_families_keep_two_scene_xml_files_apart() -> None:
    """models/arm6/scene.xml is family "arm6", not the default scene's "scene"."""
    from hdplan.sweeps import family_of

    assert family_of(MODELS / "hd_arm" / "scene.xml") == "scene"
    assert family_of(MODELS / "arm6" / "scene.xml") == "arm6"
    assert family_of(MODELS / "hd_arm" / "scene_mesh.xml") == "scene_mesh"
    assert family_of(Path("maps/random-0042.png")) == "random"


def test_scene_rows_carry_between_cells_as_the_plan_json_has_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scene sweep's rows carry ``between_cells``: for the keyframe problem, the same
    as ``hdplan plan --json`` writes for the same plan (the centre path through the
    2 mm plate at l = 5 collides there)."""
    from hdplan.sweeps import sweep

    plate = MODELS / "hd_arm" / "scene_plate.xml"
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "plate.jsonl"
    sweep(
        [plate], out=out, planners=["hdi"], pairs=1,
        seed=1, keyframes=["start:goal"], resolution=5, workers=0, progress=False,
        summary=False, cache_dir=tmp_path / "cache",
    )  # fmt: skip
    rows = read_rows(out).rows
    scene_rows = [r for r in rows if r["kind"] == "scene"]
    assert len(scene_rows) == 2 and all(r["status"] == "success" for r in scene_rows)
    for r in scene_rows:
        b = r["between_cells"]
        assert 1 <= b["segments"] and 0 <= b["colliding"] <= b["segments"]
    doc_path = tmp_path / "plan.json"
    assert cli.main(["plan", str(plate), "-l", "5", f"--json={doc_path}"]) == 0
    doc = json.loads(doc_path.read_text())
    (key_row,) = [r for r in scene_rows if r["problem"] == "key:start:goal"]
    assert [key_row[k] for k in ("N", "S", "P")] == [doc[k] for k in ("N", "S", "P")]
    assert key_row["between_cells"] == doc["between_cells"]
    assert key_row["between_cells"]["colliding"] >= 1  # the plate, cut between cells


def test_rows_and_tables_say_d_star_lite_and_keep_the_planner_key(
    small_tasks: list[Any], tmp_path: Path
) -> None:
    """Rows label every registry planner as the tables do ("D* Lite", "Class1 CW");
    ``planner`` stays the machine key (``dstar_lite``). Rows written before, labelled
    by the key, fall into the same summary group. Map rows carry no between_cells."""
    tasks = [t for t in small_tasks if t.planner == "hdi"][:4]
    tasks += build_tasks(
        sorted({Path(t.target) for t in tasks}),
        ProblemSource(pairs=2, seed=3, min_distance=12, min_hits=1),
        option_grid(["dstar_lite"], {}),
    )
    out = tmp_path / "d.jsonl"
    run_tasks(tasks, out, workers=0, progress=False)
    rows = read_rows(out).rows
    labels = {r["planner"]: r["label"] for r in rows}
    assert labels == {"hdi": "HD-I", "dstar_lite": "D* Lite"}
    assert all("between_cells" not in r for r in rows)
    table = summarize(rows).markdown()
    assert "D* Lite" in table and "dstar_lite" not in table
    old = [{**r, "label": r["planner"]} if r["planner"] == "dstar_lite" else r for r in rows]
    assert summarize(old).markdown() == table
