"""The hdplan command, run as a user runs it: in a subprocess, on shipped scenes and maps."""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import BENCHMARKS, DEFAULT_SCENE, fresh_contacts
from hdplan import cli
from hdplan.grid import path_length
from hdplan.targets import load_target

ARENA = BENCHMARKS / "arena.map"
RES = 5  # 32^3: fast, still a real problem


def hdplan_cmd(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env.setdefault("HDPLAN_CACHE", str(Path(cwd or ".").resolve() / ".cache"))
    return subprocess.run(
        [sys.executable, "-m", "hdplan", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
        env=env,
    )


def recheck_collision_free(scene_path: Path, joint_names: list[str], q_rows: list) -> list:
    """Rows of joint values [rad] at which a fresh MuJoCo model reports a contact."""
    hits = fresh_contacts(scene_path, joint_names, q_rows)
    return [q for q, hit in zip(q_rows, hits, strict=True) if hit]


@pytest.mark.parametrize("planner", ["hdi", "astar", "dstar_lite"])
def test_plan_scene_json_path_is_collision_free(tmp_path: Path, planner: str) -> None:
    out = tmp_path / "r.json"
    r = hdplan_cmd("plan", str(DEFAULT_SCENE), "-l", str(RES), "--planner", planner,
                   f"--json={out}", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert f"{planner}: success" in r.stdout
    doc = json.loads(out.read_text())
    assert doc["success"] and doc["planner"] == planner
    grid = doc["grid"]
    assert grid["shape"] == [2**RES] * 3
    assert grid["joint_names"] == ["base_yaw", "shoulder_pitch", "elbow_pitch"]
    assert np.asarray(grid["ranges_rad"]).shape == (3, 2)
    path = [tuple(c) for c in doc["path"]]
    assert len(doc["path_q_rad"]) == len(path) > 1
    # P recomputes from the path
    assert doc["P"] == pytest.approx(path_length(path), abs=1e-9)
    # every cell centre of the path is collision free, by a fresh MuJoCo model
    assert recheck_collision_free(DEFAULT_SCENE, grid["joint_names"], doc["path_q_rad"]) == []
    # the joint values are the cell centres of the ranges
    lo, hi = np.asarray(grid["ranges_rad"]).T
    centre = lo + (np.asarray(path[0]) + 0.5) * (hi - lo) / 2**RES
    np.testing.assert_allclose(doc["path_q_rad"][0], centre, atol=1e-12)


@pytest.mark.skipif(not ARENA.is_file(), reason=f"benchmark maps absent ({BENCHMARKS})")
def test_plan_map_scenario_matches_optimal(tmp_path: Path) -> None:
    from hdplan import maps

    scen = maps.load_scenarios(ARENA.with_name("arena.map.scen"))
    out = tmp_path / "a.json"
    r = hdplan_cmd("plan", str(ARENA), "--scenario", "120", "--planner", "astar",
                   "--no-corner-cutting", f"--json={out}",
                   f"--picture={tmp_path / 'a.png'}")  # fmt: skip
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc["P"] == pytest.approx(scen[120].optimal, abs=1e-3)
    assert (tmp_path / "a.png").stat().st_size > 0


@pytest.mark.skipif(not ARENA.is_file(), reason=f"benchmark maps absent ({BENCHMARKS})")
def test_compare_map_prints_every_planner(tmp_path: Path) -> None:
    md = tmp_path / "t.md"
    r = hdplan_cmd("compare", str(ARENA), "--scenario", "150", "--markdown", str(md))
    assert r.returncode == 0, r.stderr
    for label in ("BF", "A*", "Class1 CW", "Class1 CCW", "HD-I", "D* Lite"):
        assert f"\n{label} " in r.stdout
        assert f"| {label} |" in md.read_text()


def test_compare_scene_prints_every_planner(tmp_path: Path) -> None:
    csv = tmp_path / "t.csv"
    r = hdplan_cmd("compare", str(DEFAULT_SCENE), "-l", str(RES), "--csv", str(csv))
    assert r.returncode == 0, r.stderr
    for label in ("BF", "A*", "HD-I", "D* Lite"):
        assert f"\n{label} " in r.stdout
    assert "Class1" not in r.stdout  # 2-D only
    assert len(csv.read_text().splitlines()) == 5


def test_render_saved_result_and_scenes_and_sample(tmp_path: Path) -> None:
    out = tmp_path / "hdi.json"
    r = hdplan_cmd("plan", "scene", "-l", str(RES), f"--json={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    strip = tmp_path / "strip.png"
    r = hdplan_cmd("render", str(out), f"--strip={strip}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert strip.stat().st_size > 10_000

    free = tmp_path / "free.png"
    camera = ["--azimuth", "80", "--elevation=-20", "--distance", "2.2", "--lookat", "0,0,0.5"]
    r = hdplan_cmd("render", str(out), f"--strip={free}", *camera, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert free.stat().st_size > 10_000

    r = hdplan_cmd("scenes")
    assert r.returncode == 0, r.stderr
    for name in ("scene", "scene_mesh", "scene_ring"):
        assert name in r.stdout
    assert "keyframes: " in r.stdout

    r = hdplan_cmd("sample", "scene", "-l", "4", "--cache-dir", str(tmp_path / "c"))
    assert r.returncode == 0, r.stderr
    assert "Free" in r.stdout and "Obs" in r.stdout
    r = hdplan_cmd("sample", "scene", "-l", "4", "--cache-dir", str(tmp_path / "c"))
    assert "from the cache" in r.stdout


def test_default_outputs_go_under_renders_in_a_fresh_folder(tmp_path: Path) -> None:
    from PIL import Image

    png = tmp_path / "room.png"
    img = np.full((40, 40), 255, dtype=np.uint8)
    img[5:35, 20] = 0  # a wall between start and goal
    Image.fromarray(img).save(png)
    r = hdplan_cmd("plan", str(png), "--start", "20,2", "--goal", "20,38", "--planner", "class1",
                   "--picture", "--json", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    # A user's file gets renders/<stem>-<8 hex>/: never the folder of a shipped scene.
    (folder,) = (tmp_path / "renders").glob("room-*")
    assert len(folder.name) == len("room-") + 8
    assert (folder / "class1_map.png").stat().st_size > 0
    assert (folder / "class1.json").is_file()
    r = hdplan_cmd("compare", str(png), "--start", "20,2", "--goal", "20,38", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_no_path_scene_exits_1_with_status(tmp_path: Path) -> None:
    r = hdplan_cmd("plan", "scene_ring", "-l", "4", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "no_path" in r.stdout
    assert "Traceback" not in r.stderr
    r = hdplan_cmd("compare", "scene_ring", "-l", "4", cwd=tmp_path)
    assert r.returncode == 1, r.stdout + r.stderr
    assert r.stdout.count("no_path") == 4  # BF, A*, HD-I, D* Lite


def _colliding_degrees() -> str:
    from hdplan.mujoco.scene import Scene

    scene = Scene.from_file(DEFAULT_SCENE)
    rng = np.random.default_rng(3)
    lo, hi = scene.ranges.T
    for _ in range(1000):
        q = rng.uniform(lo, hi)
        if scene.in_collision(q):
            return ",".join(f"{v:.3f}" for v in np.degrees(q))
    raise AssertionError("no colliding configuration found")


BAD_MJCF = "<mujoco><worldbody><body><geom type='sphere'/></body></worldbody>"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "no/such/file.xml"], "neither a file nor a shipped scene"),
        (["plan", "{bad_xml}"], "MuJoCo cannot load"),
        (["plan", "scene", "--joints", "base_yaw,wrist,elbow_pitch"], "unknown joint 'wrist'"),
        (["plan", "scene", "--start", "nokey"], "known keyframes: 'goal', 'home', 'start'"),
        (["plan", "scene", "--hold", "nokey"], "nokey"),
        (["plan", "scene", "--planner", "dijkstra"], "known planners: 'astar', 'bf'"),
        (["plan", "scene", "--start", "10,20,x"], "comma-separated joint values in degrees"),
        (["plan", "scene", "--start", "10,20"], "needs 3 joint values"),
        (["plan", "scene", "--goal", "999,0,0"], "outside the joint range"),
        (["plan", "scene", "--start={colliding}"], "is in collision in scene"),
        (["plan", "scene", "--planner", "class1"], "2-D maps only"),
        (["plan", "scene", "--alpha", "1.5"], "alpha must lie in (0, 1)"),
        (["plan", "{bad_map}", "--start", "0,0", "--goal", "1,1"], "bad.map"),
        (["plan", "{bad_map}"], "bad.map"),
        (["render", "{missing_json}", "--strip"], "not found"),
        (["plan", "scene", "--video", "--camera", "overview", "--azimuth", "30"], "not both"),
        (["compare", "{png}", "--start", "0,0", "--goal", "9,9", "--planners", ","], "no planner"),
        (["render", "{incomplete_json}", "--strip"], "not a complete hdplan result"),
        (["plan", "scene", "--strip", "--joint-speed", "nan"], "--joint-speed must be a number"),
        (
            [
                "plan",
                "{png}",
                "--start",
                "0,0",
                "--goal",
                "9,9",
                "--planner",
                "bf",
                "--lookahead",
                "2",
            ],
            "--lookahead is an option of class1, hdi and dstar_lite",
        ),
        (
            [
                "compare",
                "{png}",
                "--start",
                "0,0",
                "--goal",
                "9,9",
                "--planners",
                "bf",
                "--alpha",
                "0.5",
            ],
            "--alpha is an option of hdi",
        ),
        (["plan", "{png}", "--start", "0,0", "--goal", "9,9", "--eager"], "--eager applies"),
        (
            ["plan", "{png}", "--start", "0,0", "--goal", "9,9", "-l", "5"],
            "to MJCF scenes, not to map files",
        ),
        (["plan", "{png}", "--start", "0,0", "--goal", "9,9", "--video"], "need an MJCF scene"),
        (["sample", "{png}"], "is a map file"),
        (["plan", "scene", "--strip", "--lookat", "1,2"], "expected 'x,y,z'"),
        (["sample", "scene", "-l", "40"], "resolution"),
    ],
)
def test_bad_input_exits_nonzero_with_message(tmp_path: Path, args: list, message: str) -> None:
    bad_xml = tmp_path / "bad.xml"
    bad_xml.write_text(BAD_MJCF)
    bad_map = tmp_path / "bad.map"
    bad_map.write_text("type octile\nheight 2\nwidth 2\nmap\n.?\n..\n")
    png = tmp_path / "m.png"
    from PIL import Image

    Image.fromarray(np.full((10, 10), 255, dtype=np.uint8)).save(png)
    incomplete = tmp_path / "incomplete.json"
    incomplete.write_text('{"format": "hdplan-result/1"}')
    subst = {
        "{png}": str(png),
        "{incomplete_json}": str(incomplete),
        "{bad_xml}": str(bad_xml),
        "{bad_map}": str(bad_map),
        "{missing_json}": str(tmp_path / "none.json"),
    }
    if any("{colliding}" in a for a in args):
        subst["{colliding}"] = _colliding_degrees()
    argv = list(args)
    for key, value in subst.items():
        argv = [a.replace(key, value) for a in argv]
    is_scene = argv[0] == "plan" and (argv[1] == "scene" or argv[1].endswith(".xml"))
    r = hdplan_cmd(*argv, "-l", "4") if is_scene and "-l" not in argv else hdplan_cmd(*argv)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr, r.stderr
    assert message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) <= 3, r.stderr


def test_a_very_long_walk_gets_a_note_before_planning(capsys: pytest.CaptureFixture[str]) -> None:
    """At l = 22 the default scene's start and goal are over a million cells apart:
    the user hears it will be long, and how to keep it short, unless a time limit is set."""
    target = load_target(DEFAULT_SCENE, resolution=22)
    cli._warn(argparse.Namespace(command="plan", time_limit=None), target)
    err = capsys.readouterr().err
    assert "cells apart on one axis" in err and "--time-limit" in err
    cli._warn(argparse.Namespace(command="plan", time_limit=5.0), target)
    assert "cells apart" not in capsys.readouterr().err
    cli._warn(argparse.Namespace(command="plan", time_limit=None), load_target(DEFAULT_SCENE))
    assert "cells apart" not in capsys.readouterr().err  # l = 7: nothing to say


def test_the_cli_imports_no_heavy_library() -> None:
    """``import hdplan.cli`` and its parser leave mujoco (MUJOCO_GL and --gl are read on
    its first import), Dask, matplotlib, trimesh, scikit-image and MuJoCo Studio to
    the commands that use them."""
    heavy = ("mujoco", "mujoco.studio", "dask", "distributed", "matplotlib", "trimesh",
             "skimage")  # fmt: skip
    code = (
        "import sys, hdplan.cli; hdplan.cli.build_parser(); "
        f"print(','.join(m for m in {heavy!r} if m in sys.modules))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "", f"import hdplan.cli imported {r.stdout.strip()}"


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"width": 0}, "--width must be a number > 0, got 0"),
        ({"height": 9000}, "--height must be at most 8192 pixels, got 9000"),
        ({"fps": float("nan")}, "--fps must be a number > 0, got nan"),
        ({"joint_speed_deg": -1.0}, "--joint-speed must be a number > 0, got -1.0"),
        ({"duration": 0.0}, "--duration must be a number of seconds > 0"),
        ({"duration": 4000.0, "fps": 30.0}, "at most 100,000 frames at 30 fps, got 4000.0"),
        ({"show": "sideways"}, "show must be one of 'path', 'motion', 'refined'"),
    ],
)
def test_render_options_are_checked_when_made(values: dict, message: str) -> None:
    from hdplan.errors import InvalidOption
    from hdplan.render.options import RenderOptions

    with pytest.raises(InvalidOption, match=re.escape(message)):
        RenderOptions(**values)
    RenderOptions(duration=3333.0, fps=30.0)  # 99,990 frames: within the limit
