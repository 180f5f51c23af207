"""The front door: bad input is refused before any work, no command destroys a file.

The catalogue ``REFUSED`` lists command lines that must end with exit status 2, a
short message naming what was wrong (the fragment), no traceback, and every input
file unchanged; the next bad input is one more line. Most cases run the CLI's
``main`` in this process (fast); ``SUBPROCESS`` repeats a few as a user runs them.
Below it, the API's option checks, the inputs read right, the limits that hold,
the outputs' names and portable results, and what a kill leaves behind.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

import hdplan
from conftest import MODELS
from hdplan.cli import main
from hdplan.errors import InvalidOption, InvalidProblem, MapFormatError

SCENE = MODELS / "hd_arm" / "scene.xml"


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``hdplan ARGV`` in this process: (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as e:  # argparse's usage errors
            rc = int(e.code or 0)
    return rc, out.getvalue(), err.getvalue()


# -- the files the catalogue reads -------------------------------------------------------


def _write_png(path: Path, array: np.ndarray) -> Path:
    Image.fromarray(array).save(path)
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("front_door")
    f: dict[str, Path] = {"dir": d}
    room = np.full((12, 12), 255, dtype=np.uint8)
    room[2:10, 6] = 0
    f["png"] = _write_png(d / "room.png", room)
    f["map"] = d / "victim.map"
    f["map"].write_text("type octile\nheight 5\nwidth 5\nmap\n" + ".....\n" * 5)
    f["scen"] = d / "victim.map.scen"
    f["scen"].write_text("version 1\n0\tvictim.map\t5\t5\t0\t0\t4\t4\t5.65685425\n")
    f["xml"] = d / "mine.xml"
    f["xml"].write_text(SCENE.read_text().replace('file="', f'file="{SCENE.parent}/'))
    f["neg3d"] = d / "neg.3dmap"
    f["neg3d"].write_text("voxel -6 6 6\n")
    f["huge3d"] = d / "huge.3dmap"
    f["huge3d"].write_text("voxel 100000 100000 100000\n")
    f["bigpng"] = d / "big.png"
    Image.new("1", (20000, 20000), 1).save(f["bigpng"])
    f["short_key"] = d / "short_key.xml"
    f["short_key"].write_text(
        textwrap.dedent("""\
        <mujoco><worldbody><body>
          <joint name="a" type="hinge" range="-90 90"/><joint name="b" type="hinge" range="-90 90"/>
          <joint name="c" type="hinge" range="-90 90"/>
          <geom type="sphere" size="0.1" mass="1"/>
        </body></worldbody>
        <keyframe><key name="start" qpos="0.1 0.2"/><key name="goal" qpos="0 0 0"/></keyframe>
        </mujoco>""")
    )
    # A result of the shipped scene, and edited copies of it.
    f["result"] = d / "hdi.json"
    rc, _, err = run_cli(["plan", "scene", "-l", "4", f"--json={f['result']}"])
    assert rc == 0, err
    doc = json.loads(f["result"].read_text())
    for name, edit in (
        ("res_abc", lambda d: d["source"].__setitem__("resolution", "abc")),
        ("out_of_grid", lambda d: d["path"].__setitem__(1, [99, 0, 0])),
        ("jump", lambda d: d["path"].insert(1, [0, 0, 0])),
    ):
        edited = json.loads(json.dumps(doc))
        edit(edited)
        f[name] = d / f"{name}.json"
        f[name].write_text(json.dumps(edited))
    return f


def _digests(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()
    }


MAP = ["{map}", "--start", "0,0", "--goal", "4,4"]
PNG = ["{png}", "--start", "1,1", "--goal", "10,10"]

# (command line, message fragment): each must exit 2 before any work.
REFUSED: list[tuple[list[str], str]] = [
    # 1. outputs never replace inputs; PATH only after '='
    (["plan", *MAP, "--json", "{map}"], "take their file after '='"),
    (["plan", *MAP, "--json={map}"], "give a file ending in .json"),
    (["plan", *PNG, "--picture={png}"], "is an input of this command"),
    (["plan", "{map}", "--scenario", "0", "--picture={scen}"], "give a file ending in .png"),
    (["render", "{result}", "--strip={result}"], "give a file ending in .png"),
    (["render", "{result}", "--video={result}"], "ending in .mp4 or .gif"),
    (["compare", *MAP, "--json", "{xml}"], "give a file ending in .json"),
    (["compare", *MAP, "--markdown", "{map}"], "ending in .md"),
    (["plan", "scene", "-l", "4", "--strip={dir}/a.png", "--cspace={dir}/a.png"], "both write"),
    (["plan", *PNG, "--picture={dir}"], "give a file ending in"),
    # 2. limits and planner options
    (["plan", *MAP, "--time-limit", "nan"], "--time-limit must be a number of seconds > 0"),
    (["plan", *MAP, "--time-limit=-1"], "--time-limit must be"),
    (["plan", *MAP, "--time-limit", "0"], "--time-limit must be"),
    (["plan", *MAP, "--max-expansions=-5"], "--max-expansions must be an integer >= 1"),
    (["plan", *MAP, "--max-expansions", "0"], "--max-expansions must be"),
    (["plan", *MAP, "--max-expansions", "2.5"], "invalid int value"),
    (["plan", *MAP, "--alpha", "nan"], "--alpha must lie in (0, 1)"),
    (["plan", *MAP, "--lookahead=-1"], "--lookahead must be an integer >= 0"),
    (["compare", *MAP, "--time-limit", "inf"], "--time-limit must be"),
    (["plan", "scene", "-l", "4", "--margin=-1"], "--margin must be a number >= 0"),
    (["sample", "scene", "-l", "4", "--margin=nan"], "--margin must be"),
    # 3. everything validated before the work
    (["plan", "scene", "-l", "4", "--video={dir}/x.avi"], "ending in .mp4 or .gif"),
    (["plan", "scene", "-l", "4", "--video={dir}/x"], "ending in .mp4 or .gif"),
    (["plan", "scene", "-l", "4", "--strip={dir}/x.bmp"], "ending in .png or .jpg"),
    (["plan", "scene", "-l", "4", "--video", "--fps", "1000000"], "lower --fps"),
    (["plan", "scene", "-l", "4", "--strip", "--joint-speed", "1e-6"], "raise --joint-speed"),
    (["plan", "scene", "-l", "4", "--video", "--width", "0"], "--width must be a number > 0"),
    (["plan", "scene", "-l", "4", "--video", "--height", "100000"], "at most 8192 pixels"),
    (["plan", "scene", "-l", "13", "--cspace"], "or leave out --cspace"),
    (["plan", *MAP, "--fps", "10"], "--fps shapes --video"),
    (["plan", *PNG, "--picture", "--camera", "top"], "--camera shapes --video or --strip"),
    (["plan", "scene", "-l", "4", "--show", "motion"], "--show shapes"),
    (["render", "{result}"], "nothing to render"),
    # 4. inputs read right
    (["plan", "{bigpng}", "--start", "0,0", "--goal", "1,1"], "too large to read safely"),
    (["plan", "{neg3d}", "--start", "0,0,0", "--goal", "1,1,1"], "every size must be >= 1"),
    (["plan", "{huge3d}", "--start", "0,0,0", "--goal", "1,1,1"], "cells is more than"),
    (["plan", "{short_key}", "-l", "3"], "gives 2 qpos values"),
    (["plan", "scene", "-l", "4", "--start=nan,0,0"], "non-finite"),
    (["render", "{res_abc}", "--strip"], "resolution must be an integer"),
    (["render", "{out_of_grid}", "--strip"], "lies outside"),
    (["render", "{jump}", "--strip"], "are not neighbours"),
    # 5. shipped targets by name, and a clear error for a missing one
    (["plan", "no_such_map", "--start", "0,0", "--goal", "1,1"], "maps: "),
]

# Run as a user runs them too (the interpreter's start-up is the cost: a few).
SUBPROCESS = {0, 2, 11, 22, 35}


def _argv(args: list[str], files: dict[str, Path]) -> list[str]:
    out = []
    for a in args:
        for key, path in files.items():
            a = a.replace("{" + key + "}", str(path))
        out.append(a)
    return out


@pytest.mark.parametrize(("args", "fragment"), REFUSED, ids=[" ".join(a) for a, _ in REFUSED])
def test_refused_with_one_message_and_nothing_changed(
    files: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    fragment: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    before = _digests(files["dir"])
    rc, out, err = run_cli(_argv(args, files))
    assert rc == 2, (out, err)
    assert fragment in err, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 2 and (len(lines) == 1 or lines[1].startswith("see ")), err
    assert _digests(files["dir"]) == before, "an input file changed"
    assert not (tmp_path / "renders").exists(), "something was written before the refusal"


@pytest.mark.parametrize("index", sorted(SUBPROCESS))
def test_refused_as_a_user_runs_it(files: dict[str, Path], tmp_path: Path, index: int) -> None:
    args, fragment = REFUSED[index]
    env = {**os.environ, "HDPLAN_CACHE": str(tmp_path / "cache")}
    r = subprocess.run(
        [sys.executable, "-m", "hdplan", *_argv(args, files)],
        capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert fragment in r.stderr and "Traceback" not in r.stderr


def test_a_bare_output_flag_never_swallows_the_input(
    files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """`plan --json victim.map` plans victim.map; the map is unchanged."""
    monkeypatch.chdir(tmp_path)
    before = files["map"].read_bytes()
    rc, _out, err = run_cli(
        ["plan", "--json", str(files["map"]), "--start", "0,0", "--goal", "4,4"]
    )
    assert rc == 0, err
    assert files["map"].read_bytes() == before
    (written,) = (tmp_path / "renders").glob("victim-*/hdi.json")
    assert json.loads(written.read_text())["success"]


# -- the API's options -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"max_expansions": 2.5}, "max_expansions must be an integer"),
        ({"max_expansions": 0}, "max_expansions must be an integer >= 1"),
        ({"max_expansions": True}, "max_expansions must be an integer"),
        ({"time_limit": math.nan}, "time_limit must be a finite number"),
        ({"time_limit": -1.0}, "time_limit must be"),
        ({"time_limit": 0}, "time_limit must be"),
        ({"time_limit": "1"}, "time_limit must be"),
        ({"corner_cutting": "no"}, "corner_cutting must be True or False"),
        ({"eager": 1}, "eager must be True or False"),
        ({"alpha": "x"}, "alpha must be a number"),
        ({"lookahead": 1.5}, "lookahead must be an integer"),
    ],
)
def test_api_refuses_bad_options(kwargs: dict, fragment: str) -> None:
    occ = np.zeros((5, 5), dtype=bool)
    with pytest.raises(InvalidOption, match=fragment.replace("(", r"\(")):
        hdplan.plan(occ, (0, 0), (4, 4), **kwargs)


def test_scene_refuses_nan_and_wrong_length_configurations() -> None:
    scene = hdplan.Scene.from_file(SCENE)
    with pytest.raises(InvalidProblem, match="must be finite"):
        scene.cell([math.nan, 0.0, 0.0], 5)
    with pytest.raises(InvalidProblem, match=r"got shape \(2,\)"):
        scene.cell([0.0, 0.0], 5)


# -- inputs read right -------------------------------------------------------------------


def test_16_bit_greyscale_is_scaled_by_its_depth(tmp_path: Path) -> None:
    a = np.full((8, 8), 65535, dtype=np.uint16)
    a[1:4, 1:4] = round(0.46 * 65535)  # 46 % grey: darker than the threshold 128/255
    a[5, 5] = round(0.60 * 65535)  # 60 % grey: lighter
    p = _write_png(tmp_path / "g16.png", a)
    assert Image.open(p).mode.startswith("I")
    occ = hdplan.maps.load(p)
    expected = np.zeros((8, 8), dtype=bool)
    expected[1:4, 1:4] = True
    np.testing.assert_array_equal(occ, expected)


def test_transparent_pixels_are_free(tmp_path: Path) -> None:
    rgba = np.zeros((6, 6, 4), dtype=np.uint8)  # black everywhere
    rgba[:3, :, 3] = 255  # the top half opaque, the bottom half transparent
    occ = hdplan.maps.load(_write_png(tmp_path / "t.png", rgba))
    assert occ[:3].all() and not occ[3:].any()


def test_oversized_map_headers_are_refused(tmp_path: Path) -> None:
    p = tmp_path / "m.map"
    p.write_text("type octile\nheight 100000\nwidth 100000\nmap\n")
    with pytest.raises(MapFormatError, match="cells is more than"):
        hdplan.maps.load(p)


# -- limits hold in every phase ------------------------------------------------------------


@pytest.mark.parametrize("planner", ["hdi", "class1"])
def test_time_limit_holds_in_a_long_straight_move(planner: str) -> None:
    """An empty 3 x 3,000,000 corridor: the straight move alone took 24 s before."""
    occ = np.zeros((3, 3_000_000), dtype=bool)
    t0 = time.perf_counter()
    r = hdplan.plan(occ, (1, 0), (1, 2_999_999), planner=planner, time_limit=0.3)
    wall = time.perf_counter() - t0
    assert r.status is hdplan.Status.TIME_LIMIT
    assert wall < 0.3 + 1.0  # 0.1 s tolerance, plus slack for a loaded CI machine
    assert r.wall_time == pytest.approx(wall, abs=0.05)
    assert r.path == ()


def test_time_limit_bounds_eager_classification(tmp_path: Path) -> None:
    scene = hdplan.Scene.from_file(SCENE)
    world = scene.world(7, cache_dir=tmp_path)  # 2 million cells, an empty cache
    start = scene.cell(scene.keyframe("start"), 7)
    goal = scene.cell(scene.keyframe("goal"), 7)
    t0 = time.perf_counter()
    r = hdplan.plan(world, start, goal, planner="astar", eager=True, time_limit=0.2)
    wall = time.perf_counter() - t0
    assert r.status is hdplan.Status.TIME_LIMIT
    assert wall < 0.2 + 1.0
    assert r.wall_time == pytest.approx(wall, abs=0.05)
    assert not list(tmp_path.glob("*.npz")), "a partial grid was cached"


def test_limits_do_not_change_a_run_that_finishes_first() -> None:
    occ = hdplan.maps.load(MODELS / "maps" / "movingai" / "arena.map")
    s, g = (3, 3), (45, 45)
    for planner in ("bf", "astar", "hdi", "class1"):
        free = hdplan.plan(occ, s, g, planner=planner)
        limited = hdplan.plan(occ, s, g, planner=planner, time_limit=60.0, max_expansions=10**9)
        assert (free.status, free.path, free.motion, free.visited, free.S, free.S_route) == (
            limited.status, limited.path, limited.motion, limited.visited, limited.S,
            limited.S_route,
        )  # fmt: skip


# -- outputs: names, folders, portable results -------------------------------------------


def test_each_output_kind_has_its_own_default_name() -> None:
    from hdplan.render.outputs import default_output_names

    path = default_output_names("renders/scene/hdi", show="path")
    motion = default_output_names("renders/scene/hdi", show="motion")
    assert motion["video"] == Path("renders/scene/hdi_motion.mp4") != path["video"]
    assert motion["strip"] != path["strip"]
    assert len(set(path.values())) == len(path)


def test_default_folders_differ_for_user_files_of_one_name(tmp_path: Path) -> None:
    from hdplan.render.outputs import default_output_dir

    a, b = tmp_path / "a" / "scene.xml", tmp_path / "b" / "scene.xml"
    assert default_output_dir(SCENE, "renders") == Path("renders/scene")
    da, db = default_output_dir(a, "renders"), default_output_dir(b, "renders")
    assert len({da, db, Path("renders/scene")}) == 3
    assert da.name.startswith("scene-")


def test_result_json_is_portable(files: dict[str, Path]) -> None:
    doc = json.loads(files["result"].read_text())
    src = doc["source"]
    assert "abs_path" not in src and not Path(src["path"]).is_absolute()
    assert not any(isinstance(v, str) and v.startswith("/") for v in src.values())
    assert src["shipped"] == "hd_arm/scene.xml"
    assert src["sha256"] == hashlib.sha256(SCENE.read_bytes()).hexdigest()
    assert len(src["model_sha256"]) == 64


def test_render_warns_when_the_scene_changed(
    files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    doc = json.loads(files["result"].read_text())
    doc["source"]["sha256"] = "0" * 64
    edited = tmp_path / "changed.json"
    edited.write_text(json.dumps(doc))
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    rc, _, err = run_cli(["render", str(edited), f"--picture={tmp_path / 'p.png'}"])
    assert rc == 2 and "--picture draws 2-D maps" in err  # checked before rendering
    rc, _out, err = run_cli(["render", str(edited), f"--cspace={tmp_path / 'c.png'}"])
    assert rc == 0, err
    assert "changed since the result was written" in err


def test_pictures_are_written_in_the_format_of_their_suffix(
    files: dict[str, Path], tmp_path: Path
) -> None:
    outs = {s: tmp_path / f"m{s}" for s in (".jpg", ".svg", ".pdf")}
    for _suffix, path in outs.items():
        rc, _, err = run_cli(["plan", str(files["png"]), "--start", "1,1", "--goal", "10,10",
                              f"--picture={path}"])  # fmt: skip
        assert rc == 0, err
    assert outs[".jpg"].read_bytes()[:3] == b"\xff\xd8\xff"
    assert outs[".pdf"].read_bytes()[:5] == b"%PDF-"
    assert b"<svg" in outs[".svg"].read_bytes()[:400]


def test_sample_does_not_claim_a_cache_it_could_not_write(tmp_path: Path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("a file where the cache folder should be")
    rc, out, err = run_cli(["sample", "scene", "-l", "3", "--cache-dir", str(blocker / "c")])
    assert rc == 0, err
    assert "cache:" not in out and "cache: not written" in err


# -- clean after a kill --------------------------------------------------------------------


def _killed_writer_temporary(folder: Path, name: str) -> Path:
    """The temporary file a writer killed mid-write leaves (a real atomic_output, os._exit)."""
    code = textwrap.dedent(f"""\
        import os
        from hdplan.files import atomic_output
        with atomic_output({str(folder / name)!r}) as tmp:
            tmp.write_bytes(b"half a file")
            print(tmp, flush=True)
            os._exit(9)
        """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 9, r.stderr
    return Path(r.stdout.strip())


def test_stale_temporary_files_are_removed_by_the_next_write(tmp_path: Path) -> None:
    """A killed writer's temporary goes with the next write into the folder; a live
    writer's stays, and so does every file hdplan did not make, whatever its name."""
    from hdplan.files import TMP_DIR, write_text

    stale = _killed_writer_temporary(tmp_path, "hdi.mp4")
    assert stale.parent == tmp_path / TMP_DIR and stale.read_bytes() == b"half a file"
    forged = _killed_writer_temporary(tmp_path, "hdi.png")
    renamed = forged.with_name("1" + forged.name)  # its mark no longer fits its name
    forged.rename(renamed)
    old = time.time() - 3600
    users = [
        tmp_path / ".notes.999999-deadbeef.tmp.txt",  # the old pattern of hdplan's names
        tmp_path / TMP_DIR / "999999-deadbeef-00000000.tmp.txt",  # our folder, no mark
        tmp_path / TMP_DIR / "notes.txt",
    ]
    for f in users:
        f.write_text("n\n")
    for f in (stale, renamed, *users):
        os.utime(f, (old, old))
    from hdplan.files import atomic_output

    with atomic_output(tmp_path / "live.png") as live:  # a writer still running
        os.utime(live, (old, old))
        write_text(tmp_path / "table.md", "x\n")
        assert live.exists()
    assert not stale.exists()
    assert renamed.exists() and all(f.read_text() == "n\n" for f in users)


def test_ffmpeg_dies_with_its_parent(tmp_path: Path) -> None:
    """kill -9 of a process writing an MP4 takes its ffmpeg child along."""
    script = textwrap.dedent(f"""\
        import sys, time, numpy as np
        from hdplan.render.video import write_video
        def frames():
            for i in range(100000):
                if i == 3:
                    print("writing", flush=True)
                time.sleep(0.01)
                yield np.full((16, 16, 3), i % 255, dtype=np.uint8)
        write_video(frames(), {str(tmp_path / "v.mp4")!r}, fps=30)
        """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
        children = _children(proc.pid)
        assert children, "no ffmpeg child found"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_running(c) for c in children):
            time.sleep(0.05)
        assert not any(_running(c) for c in children), "ffmpeg outlived its parent"
        # Killed, not finishing the file on its own: no MP4 index ('moov') was written.
        (tmp,) = tmp_path.glob(".hdplan-tmp/*.tmp.mp4")
        assert b"moov" not in tmp.read_bytes(), "ffmpeg went on writing after the kill"
    finally:
        if proc.poll() is None:
            proc.kill()


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        out += [int(c) for c in text]
    return out


def _running(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    state = next(line for line in status.splitlines() if line.startswith("State:"))
    return "Z" not in state.split()[1]  # a zombie is dead, waiting to be reaped


def test_sample_reports_progress_when_stderr_is_not_a_terminal(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hdplan.mujoco.world as mw

    monkeypatch.setattr(mw, "PROGRESS_EVERY", 0.0)  # a line every batch
    rc, out, err = run_cli(["sample", "scene", "-l", "4", "--cache-dir", str(tmp_path)])
    assert rc == 0, err
    assert "classifying scene at l=4: " in err and "cells (" in err
    assert f"cache: {tmp_path}" in out


# == input validation: the catalogue's second part (issue 23 items 7-15, issue 25) ========
#
# Each table below holds command lines that must end with exit status 2, one line on
# stderr holding the fragment (two when argparse adds its "see 'hdplan -h'" line), no
# traceback, no input file changed and nothing written in the working folder. The
# families: joint ranges, one-cell problems, non-finite and out-of-range numbers,
# strict parsing (maps, results, ASCII digits), ignored options, hints, long messages.

ARM_XML = """<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 .1"/>
    {wall}
    <body name="upper" pos="0 0 .5">
      <joint name="j1" type="hinge" axis="0 0 1" {j1}/>
      <geom name="link1" type="capsule" fromto="0 0 0 .3 0 0" size=".03"/>
      <body name="fore" pos=".3 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" range="-90 90"/>
        <geom name="link2" type="capsule" fromto="0 0 0 .3 0 0" size=".03"/>
      </body>
    </body>
  </worldbody>
  <keyframe><key name="start" qpos="0 0"/><key name="goal" qpos="{goal}"/></keyframe>
</mujoco>"""
WALL = '<geom name="wall" type="box" pos="0 .45 .5" size=".3 .02 .3"/>'


def arm_xml(j1: str, *, wall: bool = False, goal: str = "0.5 0.5", radian: bool = False) -> str:
    """A 2-hinge arm; ``j1`` holds the first joint's range attributes."""
    xml = ARM_XML.format(j1=j1, wall=WALL if wall else "", goal=goal)
    return xml.replace("<mujoco>", '<mujoco><compiler angle="radian"/>') if radian else xml


def _hinges(n: int) -> str:
    """n hinges in a chain whose geoms never collide."""
    bodies = "".join(
        f'<body pos="0 0 .01"><joint name="h{i}" type="hinge" range="-90 90"/>'
        '<geom size=".01" contype="0" conaffinity="0"/>'
        for i in range(n)
    )
    return f"<mujoco><worldbody>{bodies}{'</body>' * n}</worldbody></mujoco>"


def _edited_result(doc: dict, edit: str) -> dict:
    d = json.loads(json.dumps(doc))
    if edit == "no_source":
        del d["source"]
    elif edit == "path_list":
        d["source"]["path"] = ["a", "b"]
    elif edit == "float_cell":
        d["path"][1][0] = 1.5
    elif edit == "bool_cell":
        d["path"][1][0] = True
    elif edit == "string_cell":
        d["path"][1][0] = "1"
    elif edit == "grid_shape":
        d["grid"]["shape"] = [8, 8, 8]
    elif edit == "class1_3d":
        d["planner"], d["options"] = "class1", {}
    elif edit == "no_planner":
        d["planner"] = "dijkstra"
    elif edit == "float_N":
        d["N"] = 2.5
    return d


@pytest.fixture(scope="module")
def inputs(files: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The files of the input-validation tables (the shipped scene's result: ``files``)."""
    d = tmp_path_factory.mktemp("input_door")
    f: dict[str, Path] = {"dir": d}

    def put(name: str, text: str | bytes) -> None:
        f[name.replace(".", "_")] = d / name
        if name.endswith((".xml", ".json")):
            f[Path(name).stem] = d / name
        if isinstance(text, bytes):
            (d / name).write_bytes(text)
        else:
            (d / name).write_text(text, encoding="utf-8")

    # 7. joint ranges (MJCF values in degrees unless angle="radian")
    for name, attrs in (
        ("r00", 'range="0 0"'), ("r11", 'range="1.1 1.1"'), ("r2m2", 'range="2.0 -2.0"'),
        ("rnan", 'range="nan 2.0"'), ("rbig", 'range="-1e300 1e300"'),
        ("rinf", 'range="-inf 90"'), ("rtrue00", 'limited="true" range="0 0"'),
    ):  # fmt: skip
        put(f"{name}.xml", arm_xml(attrs))
    put("two.xml", arm_xml('range="-180 180"'))
    put("h30.xml", _hinges(30))
    put("bad_mjcf.xml", "<mujoco><worldbody><body><joint rnge='1 2'/></body></worldbody></mujoco>")
    # 12. maps against their headers, text and digits
    put("wide.map", "type octile\nheight 2\nwidth 3\nmap\n....\n...\n")
    put("tall.map", "type octile\nheight 2\nwidth 3\nmap\n...\n...\n...\n")
    put("dup.map", "type octile\nheight 2\nheight 3\nwidth 3\nmap\n...\n...\n...\n")
    put("arabic.map", "type octile\nheight \u0662\nwidth 3\nmap\n...\n...\n")
    put("latin1.map", b"type octile\nheight 2\nwidth 3\nmap\n..\xe9\n...\n")
    put("latin1.3dmap", b"voxel 4 4 4\n1 1 \xe9\n")
    put("arabic.3dmap", "voxel 4 4 4\n1 1 \u0661\n")
    put("room.webp", b"RIFF\x00\x00\x00\x00WEBPVP8 ")
    # 10/12. results: the shipped scene's, edited
    doc = json.loads(files["result"].read_text())
    for edit in ("no_source", "path_list", "float_cell", "bool_cell", "string_cell",
                 "grid_shape", "class1_3d", "no_planner", "float_N"):  # fmt: skip
        put(f"{edit}.json", json.dumps(_edited_result(doc, edit)))
    text = files["result"].read_text()
    put("digits.json", text.replace('"path": [\n  [', '"path": [\n  [' + "9" * 5000 + ", ", 1))
    put("doc.json", text)  # an intact copy
    return f


# A valid 30-value configuration for the 30-hinge scene.
Z30, G30 = ",".join(["0"] * 30), ",".join(["10"] * 30)
SWEEP = ["sweep", "scene", "-l", "3", "--out=s.jsonl", "--workers", "0"]
STRIP = ["plan", "scene", "-l", "4", "--strip=s.png"]

INPUT_REFUSED: list[tuple[list[str], str]] = [
    # 7. degenerate or non-finite joint ranges, naming the joint
    (["plan", "{r00}", "-l", "3"], "joint 'j1' of scene 'r00'"),
    (["plan", "{r11}", "-l", "3"], 'has range="1.1 1.1", which is empty'),
    (["plan", "{r2m2}", "-l", "3"], 'has range="2.0 -2.0"'),
    (["plan", "{rnan}", "-l", "3"], 'has range="nan 2.0"'),
    (["plan", "{rbig}", "-l", "3"], "range of joint 'j1'"),
    (["plan", "{rinf}", "-l", "3"], "must be finite with low < high"),
    (["plan", "{rtrue00}", "-l", "3"], "range[0] should be smaller than range[1]"),
    (["scenes", "{r11}"], "joint 'j1'"),
    (["sample", "{rnan}", "-l", "3"], "joint 'j1'"),
    # 8. start and goal in one cell: the motion between them collides
    (["plan", "scene", "-l", "1"], "start and goal lie in one cell (1, 1, 1) at resolution 1"),
    (["compare", "scene", "-l", "1"], "choose a finer --resolution (-l 2"),
    # 9./10. camera options: finite and sensible, before rendering
    ([*STRIP, "--azimuth", "nan"], "--azimuth must be a finite angle"),
    ([*STRIP, "--azimuth", "inf"], "--azimuth must be a finite angle"),
    ([*STRIP, "--elevation", "nan"], "--elevation must be an angle in (-90, 90)"),
    ([*STRIP, "--elevation", "inf"], "--elevation must be"),
    ([*STRIP, "--elevation=-90"], "--elevation must be"),
    ([*STRIP, "--distance", "nan"], "--distance must be a number of metres"),
    ([*STRIP, "--distance", "inf"], "--distance must be"),
    ([*STRIP, "--distance", "1e308"], "--distance must be"),
    ([*STRIP, "--distance", "0"], "--distance must be"),
    ([*STRIP, "--distance", "1000"], "beyond the scene's far clipping plane"),
    ([*STRIP, "--lookat", "nan,0,0"], "--lookat must be 3 finite coordinates"),
    ([*STRIP, "--lookat", "1e308,0,0"], "--lookat must be"),
    ([*STRIP, "--lookat", "500,0,0"], "beyond its far clipping plane"),
    (["plan", "scene", "-l", "4", "--video=v.mp4", "--azimuth", "nan"], "--azimuth must be"),
    (["render", "{doc}", "--strip=s.png", "--distance", "inf"], "--distance must be"),
    # 10. tracebacks before: now one line
    (["render", "{no_source}", "--strip=s.png"], "no 'source' object"),
    (["render", "{path_list}", "--strip=s.png"], "source.path must be a file name"),
    (["render", "{digits}", "--strip=s.png"], "is not a JSON result file"),
    (["view", "{no_source}"], "no 'source' object"),
    (["plan", "{latin1_map}", "--start", "0,0", "--goal", "1,1"], "is not text (UTF-8)"),
    (["plan", "{latin1_3dmap}", "--start", "0,0,0", "--goal", "1,1,1"], "is not text"),
    (["plan", "scene", "-l", "4", "--strip", "--joint-speed", "1e-308"], "raise --joint-speed"),
    (["view", "{result}", "--joint-speed", "1e-308"], "raise --joint-speed"),
    (["plan", *MAP, "--planner", "astar", "--max-expansions", "9" * 23], "(at most 2^62)"),
    ([*SWEEP, "--max-expansions", "9" * 23], "(at most 2^62)"),
    (
        ["plan", "{h30}", "--joints", "all", "-l", "7", "--start", Z30, "--goal", G30],
        "the grid 128^30 has 2^210 cells",
    ),
    ([*SWEEP, "--seed=-1", "--pairs", "2"], "--seed must be an integer >= 0"),
    ([*SWEEP[:-2], "--scheduler", "notaurl"], "is not HOST:PORT"),
    ([*SWEEP[:-2], "--scheduler", ""], "is not HOST:PORT"),
    ([*SWEEP[:-2], "--scheduler", "inproc://x"], "inproc:// is not an address"),
    ([*SWEEP[:-2], "--scheduler", "ucx://10.0.0.5:8786"], "ucx:// is not an address"),
    ([*SWEEP[:-2], "--scheduler", "tcp://host:port"], "is not HOST:PORT"),
    (["sample", "scene", "-l", "3", "--scheduler", "inproc://x"], "inproc:// is not"),
    # 11. every sweep option before any work
    ([*SWEEP, "--alpha", "0.5,nan"], "--alpha must lie in (0, 1), got nan"),
    ([*SWEEP, "--lookahead", "1,-1"], "--lookahead must be an integer >= 0, got -1"),
    ([*SWEEP, "--time-limit", "nan"], "--time-limit must be a number of seconds > 0"),
    ([*SWEEP, "--time-limit", "-1"], "--time-limit must be"),
    ([*SWEEP, "--max-expansions", "0"], "--max-expansions must be an integer >= 1"),
    ([*SWEEP, "--min-distance", "nan", "--pairs", "2"], "--min-distance must be a number"),
    ([*SWEEP, "--min-distance=-1", "--pairs", "2"], "--min-distance must be"),
    ([*SWEEP, "--min-hits=-1", "--pairs", "2"], "--min-hits must be an integer >= 0"),
    ([*SWEEP, "--pairs=-1"], "--pairs must be an integer >= 0"),
    ([*SWEEP, "--margin", "nan"], "--margin must be a number >= 0"),
    ([*SWEEP, "--peer-seeds", "0", "--planners", "rrtconnect"], "--peer-seeds must be"),
    ([*SWEEP[:2], "-l", "99", *SWEEP[4:]], "--resolution must be in [1, 30]"),
    # 12. maps against their headers; results against a schema; ASCII digits
    (["plan", "{wide_map}", "--start", "0,0", "--goal", "1,1"], "row has 4 characters"),
    (["plan", "{tall_map}", "--start", "0,0", "--goal", "1,1"], "more rows than the header"),
    (["plan", "{dup_map}", "--start", "0,0", "--goal", "1,1"], "a second 'height' line"),
    (["plan", "{arabic_map}", "--start", "0,0", "--goal", "1,1"], "integer 'height'"),
    (["plan", "{arabic_3dmap}", "--start", "0,0,0", "--goal", "1,1,1"], "ASCII digits"),
    (["render", "{float_cell}", "--strip=s.png"], "path cell 1 must be 3 integers"),
    (["render", "{bool_cell}", "--strip=s.png"], "path cell 1 must be 3 integers"),
    (["render", "{string_cell}", "--strip=s.png"], "path cell 1 must be 3 integers"),
    (["render", "{float_N}", "--strip=s.png"], "N must be an integer >= 0"),
    (["render", "{grid_shape}", "--strip=s.png"], "grid.shape [8, 8, 8] contradicts"),
    (["render", "{class1_3d}", "--strip=s.png"], "does not plan on a 3-D grid"),
    (["render", "{no_planner}", "--strip=s.png"], "planner 'dijkstra' is not one of"),
    (["plan", "scene", "-l", "\u0663"], "invalid int value"),
    (["plan", "scene", "-l", "\uff14"], "invalid int value"),
    (["plan", "scene", "-l", "4", "--margin", "\u0660.1"], "invalid float value"),
    (["plan", "scene", "-l", "4", "--start", "\u0663,0,0"], "unknown keyframe"),
    (["plan", *MAP, "--time-limit", "1_0"], "invalid float value"),
    (["plan", "{map}", "--start", "\u0660,0", "--goal", "4,4"], "is not a cell"),
    ([*SWEEP, "--alpha", "0.\u0665"], "expected comma-separated numbers"),
    ([*SWEEP, "--scenarios", "\u0663"], "--scenarios"),
    # 13. ignored options refused; formats named
    (["plan", *MAP, "--planner", "bf", "--refine"], "--refine applies to the sensor-based"),
    (["plan", *MAP, "--planner", "astar", "--refine"], "--refine applies"),
    (["compare", *MAP, "--peer-time", "5"], "--peer-time applies with --peers"),
    (["compare", *MAP, "--peer-seed", "3"], "--peer-seed applies with --peers"),
    (["compare", *MAP, "--no-peer-simplify"], "--no-peer-simplify applies with --peers"),
    (["compare", *MAP, "--planners", ""], "--planners '' names no planner"),
    (["compare", *MAP, "--planners", ","], "names no planner"),
    (["plan", "{room_webp}"], ".webp is no map format hdplan reads"),
    # 15. long messages: one line with the element and line number
    (["plan", "{bad_mjcf}"], "unrecognized attribute: 'rnge' (element 'joint', line 1)"),
    # issue 25.4: hints in CLI syntax, naming the option used
    (["plan", "scene", "--start", "-90,0,0"], "goes after '=': --start=-90,0,0"),
    (["plan", "--json", "out.json"], "after '=': --json=out.json"),
    (["plan", "scene", "-l", "4", "--video", "out/x.mp4"], "after '=': --video=out/x.mp4"),
    (["plan", "scene", "-l", "4", "--strip", "out/x.png"], "after '=': --strip=out/x.png"),
    (["plan", "{two}", "--joints", "j1,j1"], "--joints names a joint twice: j1,j1"),
    (["plan", "{two}", "--joints", "j1"], "got --joints j1; the hinges"),
]


def _input_argv(args: list[str], *folders: dict[str, Path]) -> list[str]:
    out = args
    for f in folders:
        out = _argv(out, f)
    return out


@pytest.mark.parametrize(
    ("args", "fragment"), INPUT_REFUSED, ids=[" ".join(a)[:80] for a, _ in INPUT_REFUSED]
)
def test_bad_input_is_refused_in_one_line_before_any_work(
    files: dict[str, Path],
    inputs: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    fragment: str,
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    before = {**_digests(files["dir"]), **{f"i/{k}": v for k, v in _digests(inputs["dir"]).items()}}
    rc, out, err = run_cli(_input_argv(args, inputs, files))
    assert rc == 2, (out, err)
    assert fragment in err, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 or (len(lines) == 2 and lines[1].startswith("see ")), err
    after = {**_digests(files["dir"]), **{f"i/{k}": v for k, v in _digests(inputs["dir"]).items()}}
    assert after == before, "an input file changed"
    assert not list(work.iterdir()), f"written before the refusal: {list(work.iterdir())}"


# Environment variables are read when the interpreter starts: these run as a user runs them.
ENV_REFUSED: list[tuple[dict[str, str], list[str], str]] = [
    ({"MUJOCO_GL": "garbage"}, ["plan", "scene", "-l", "3"], "MUJOCO_GL='garbage' is not"),
    ({"NUMBA_NUM_THREADS": "0"}, ["plan", "scene", "-l", "3"], "NUMBA_NUM_THREADS='0' must be"),
    ({"NUMBA_NUM_THREADS": "-2"}, ["sample", "scene", "-l", "3"], "NUMBA_NUM_THREADS='-2'"),
    ({"NUMBA_NUM_THREADS": "two"}, ["plan", "scene", "-l", "3"], "NUMBA_NUM_THREADS='two'"),
]


@pytest.mark.parametrize(
    ("env", "args", "fragment"),
    ENV_REFUSED,
    ids=[next(f"{k}={v}" for k, v in e.items()) for e, _, _ in ENV_REFUSED],
)
def test_bad_environment_is_refused_in_one_line(
    tmp_path: Path, env: dict[str, str], args: list[str], fragment: str
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    full = {**os.environ, "HDPLAN_CACHE": str(tmp_path / "cache"), **env}
    r = subprocess.run(
        [sys.executable, "-m", "hdplan", *args],
        capture_output=True, text=True, timeout=300, cwd=work, env=full,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert fragment in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not list(work.iterdir())


def test_an_ascii_terminal_gets_escapes_not_a_traceback(tmp_path: Path) -> None:
    """PYTHONIOENCODING=ascii and a scene named in Unicode: the plan runs, names escaped."""
    scene = tmp_path / "sc\u00e8ne_\u00fc.xml"
    scene.write_text(arm_xml('range="-180 180"'))
    env = {**os.environ, "HDPLAN_CACHE": str(tmp_path / "cache"), "PYTHONIOENCODING": "ascii"}
    r = subprocess.run(
        [sys.executable, "-m", "hdplan", "plan", str(scene), "-l", "3"],
        capture_output=True, timeout=300, cwd=tmp_path, env=env,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert b"sc\\xe8ne_\\xfc.xml" in r.stdout and b"Traceback" not in r.stderr


# -- 7. joint ranges follow MuJoCo's `limited` rule ---------------------------------------


@pytest.mark.parametrize(
    "j1",
    [
        "", 'limited="false"', 'limited="false" range="-30 30"', 'limited="auto"',
        'range="-90 90"', 'limited="true" range="-90 90"', 'limited="auto" range="-10 10"',
        'range="0 0"', 'range="1.1 1.1"', 'range="2 -2"', 'range="nan 2"', 'range="-inf 5"',
        'limited="auto" range="3 3"', 'limited="false" range="0 0"',
    ],
)  # fmt: skip
def test_a_joint_is_continuous_exactly_when_mujoco_leaves_it_unlimited(
    tmp_path: Path, j1: str
) -> None:
    """The rule (docs/joints.md): a hinge is continuous when MuJoCo compiles it unlimited
    (``m.jnt_limited == 0``) and the MJCF gives it no range to mean otherwise (no range,
    or ``limited="false"``); with a range MuJoCo limits it and hdplan plans that range.
    A range that MuJoCo's ``limited="auto"`` silently drops (low >= high, NaN, a written
    "0 0") is refused, naming the joint. Compared with MuJoCo's own compiled model."""
    import mujoco

    path = tmp_path / "arm.xml"
    path.write_text(arm_xml(j1))
    m = mujoco.MjModel.from_xml_path(str(path))
    limited = bool(m.jnt_limited[0])
    lo, hi = m.jnt_range[0]
    degenerate = not limited and "range" in j1 and 'limited="false"' not in j1
    if degenerate or (limited and not (math.isfinite(lo) and math.isfinite(hi))):
        with pytest.raises(hdplan.errors.SceneError, match="joint 'j1'"):
            hdplan.Scene.from_file(path)
        return
    scene = hdplan.Scene.from_file(path)
    assert scene.periodic[0] == (not limited)
    if limited:
        np.testing.assert_allclose(scene.ranges[0], m.jnt_range[0])
    else:
        np.testing.assert_allclose(scene.ranges[0], [-math.pi, math.pi])


def test_a_two_hinge_file_plans_both_by_default(inputs: dict[str, Path]) -> None:
    rc, _out, err = run_cli(["scenes", str(inputs["two_xml"])])
    assert rc == 0, err
    scene = hdplan.Scene.from_file(inputs["two_xml"])
    assert scene.joint_names == ("j1", "j2")


# -- 8. start and goal in one cell: checked densely, never a fake success -------------------


def test_one_cell_success_is_checked_against_plain_mujoco(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Degrees under angle="radian": j2's range is +-90 rad, so at l = 2 start and goal
    share a cell. The run succeeds only after the motion was checked; a plain MuJoCo
    loop at 0.05 deg steps along start -> goal and start -> centre -> goal agrees."""
    from conftest import fresh_contacts

    path = tmp_path / "rad.xml"
    path.write_text(arm_xml('range="-1.5 1.5"', goal="0.3 0.4", radian=True))
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path / "cache"))
    rc, _out, err = run_cli(["plan", str(path), "-l", "1", f"--json={tmp_path / 'r.json'}"])
    assert rc == 0, err
    assert "start and goal lie in one cell" in err and "collision free" in err
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["success"] and doc["P"] == 0
    scene = hdplan.Scene.from_file(path)
    grid = scene.grid(1)
    qs, qg = np.array([0.0, 0.0]), np.array([0.3, 0.4])
    centre = grid.centre(grid.cell(qs))
    t = np.linspace(0, 1, 2001)[:, None]
    motion = np.concatenate(
        [qs + t * (qg - qs), qs + t * (centre - qs), centre + t * (qg - centre)]
    )
    assert not fresh_contacts(path, ["j1", "j2"], motion).any()


def test_one_cell_collision_is_real(tmp_path: Path) -> None:
    """The refusal of `plan scene -l 1` is no false alarm: plain MuJoCo finds the contact."""
    from conftest import fresh_contacts

    scene = hdplan.Scene.from_file(SCENE)
    qs, qg = scene.keyframe("start"), scene.keyframe("goal")
    assert scene.grid(1).cell(qs) == scene.grid(1).cell(qg)
    t = np.linspace(0, 1, 4001)[:, None]
    assert fresh_contacts(SCENE, scene.joint_names, qs + t * (qg - qs)).any()
    with pytest.raises(InvalidProblem, match="one cell"):
        scene.check_one_cell(qs, qg, 1)
    assert scene.check_one_cell(qs, qg, 4) is None  # different cells: the planners check


def test_strict_number_parsing() -> None:
    from hdplan.numtext import parse_float, parse_int

    assert parse_int(" -12 ") == -12 and parse_float("1e-3") == 1e-3
    assert math.isnan(parse_float("nan")) and parse_float("-inf") == -math.inf
    for bad in ("\u0663", "\uff11", "1_000", "0x10", "", "1.0", "9" * 101):
        with pytest.raises(ValueError):
            parse_int(bad)
    for bad in ("\u0663.5", "1_0.5", "0x1p3", "", "."):
        with pytest.raises(ValueError):
            parse_float(bad)


def test_catalogue_size() -> None:
    """The catalogue's totals, for the closing note (each row: a refused command line)."""
    total = len(REFUSED) + len(INPUT_REFUSED) + len(ENV_REFUSED)
    assert (len(INPUT_REFUSED), len(ENV_REFUSED)) == (91, 4), total


# -- the hostile catalogue: special files, sizes, temporaries, workers ----------------------
#
# Each case runs ``hdplan ARGV`` as a user runs it, in a subprocess, in a fresh folder
# holding the hostile files the case names, under a watchdog: at most 2 GB of address
# space (RLIMIT_AS) and HOSTILE_TIMEOUT seconds. It must end with exit 2 and one line
# naming what was wrong (or exit 0 where the right result is to go on), and leave
# every file as it was: none deleted, changed, replaced or created, but the output
# the case asks for. (The foreign origins, refused by the viewer, are a table of
# requests in tests/test_view.py.)

#: Address space of one hostile run [bytes], and its time [s].
HOSTILE_MEMORY = 2 * 2**30
HOSTILE_TIMEOUT = 60.0
LONG = "n" * 245  # a 250-byte name with ".json": valid (NAME_MAX is 255)


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _old(path: Path, text: str = "n\n") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    t = time.time() - 2 * 3600
    os.utime(path, (t, t))


def _lying_zip(path: Path, *, declared: int | None = None, header_shape: int | None = None) -> None:
    """A cache file of the right name and members whose bits.npy declares ``declared``
    bytes (a zip bomb's size, the data itself small), or whose .npy header declares an
    array of ``header_shape`` bytes."""
    import zipfile

    members = {
        "format.npy": np.int64(1), "key.npy": np.str_("0" * 64),
        "shape.npy": np.asarray([16, 16, 16]), "sha256.npy": np.str_("0" * 64),
        "bits.npy": np.zeros(512, dtype=np.uint8),
    }  # fmt: skip
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, value in members.items():
            buf = io.BytesIO()
            np.save(buf, value)
            data = buf.getvalue()
            if name == "bits.npy" and header_shape is not None:
                data = data.replace(b"(512,)", f"({header_shape},)".encode())
            z.writestr(name, data)
    if declared is not None:  # the central directory's uncompressed size of bits.npy
        raw = bytearray(path.read_bytes())
        at = raw.index(b"PK\x01\x02")
        while raw[at + 46 : at + 46 + 8] != b"bits.npy":
            at = raw.index(b"PK\x01\x02", at + 4)
        raw[at + 24 : at + 28] = declared.to_bytes(4, "little")
        path.write_bytes(bytes(raw))


def _sparse(path: Path, size: int) -> None:
    """A file of ``size`` bytes that takes no disk (a hole)."""
    with path.open("wb") as f:
        f.truncate(size)


def _deep_json(path: Path, depth: int) -> None:
    path.write_text("[" * depth + "]" * depth)


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """What the cases share: a map, a planned result, the name of a cache file."""
    d = tmp_path_factory.mktemp("hostile")
    shared: dict[str, Any] = {"dir": d}
    (d / "ok.map").write_text("type octile\nheight 5\nwidth 5\nmap\n" + ".....\n" * 5)
    cache = d / "cache"
    r = subprocess.run(
        [sys.executable, "-m", "hdplan", "sample", "scene", "-l", "4"],
        capture_output=True, text=True, timeout=300, env={**os.environ, "HDPLAN_CACHE": str(cache)},
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    (npz,) = cache.glob("*.npz")
    shared["cache_name"] = npz.name
    # The kernels the cases run, compiled (or loaded) once here without the cases' tight
    # time limit: on a cold numba cache under load a first compile alone can take a
    # minute, and a case's timeout is there to catch a hang, not a compile.
    for warm in (
        ["plan", "scene", "-l", "4", "--planner", "astar", "--eager", f"--json={d}/w1.json"],
        ["plan", str(d / "ok.map"), "--start", "0,0", "--goal", "4,4", f"--json={d}/w2.json"],
        ["sweep", str(d / "ok.map"), "--pairs", "1", f"--out={d}/w3.jsonl"],
    ):
        r = subprocess.run(
            [sys.executable, "-m", "hdplan", *warm], capture_output=True, text=True,
            timeout=600, env={**os.environ, "HDPLAN_CACHE": str(cache)},
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
    from hdplan.targets import load_target

    target = load_target(SCENE, resolution=4)
    result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
    from hdplan.render.document import result_document, write_json

    doc = result_document(target, result, relative_to=d)
    write_json(d / "r.json", doc)
    # A path of 200,000 cells, back and forth between two neighbours (2.4 MB of JSON):
    # twice as many as a replay may have (the 2,000,000 only take longer).
    a, b = doc["path"][0], doc["path"][1]
    long_doc = {**doc, "path": [a, b] * 100_000, "motion": [a, b] * 100_000}
    long_doc.pop("path_q_rad")
    (d / "long.json").write_text(json.dumps(long_doc))
    return shared


def _copy_result(h: dict[str, Any], w: Path, name: str = "r.json") -> None:
    doc = json.loads((h["dir"] / name).read_text())
    doc["source"]["path"] = str(SCENE)
    (w / name).write_text(json.dumps(doc))


def _cache(h: dict[str, Any], w: Path) -> Path:
    (w / "cache").mkdir(exist_ok=True)
    return w / "cache" / h["cache_name"]


# (name, set-up of the folder, command line, expected): the expected is the fragment of
# the one-line refusal (exit 2), or ("ok", the outputs it writes, a fragment of its
# output or None). {w}: the folder; {map}: a 5x5 map in it; {scene}: the shipped scene.
Setup = Callable[[dict[str, Any], Path], None]
OK = "ok"
HOSTILE: list[tuple[str, Setup, list[str], Any]] = [
    # temporaries: a user's files, however named, stay
    ("user's .X.<pid>-<hex>.tmp file",
     lambda h, w: _old(w / "d" / ".notes.999999-deadbeef.tmp.txt"),
     ["plan", *MAP, "--json={w}/d/o.json"], (OK, ["d/o.json"], None)),
    ("user's file in .hdplan-tmp/",
     lambda h, w: _old(w / "d" / ".hdplan-tmp" / "999999-deadbeef-00000000.tmp.json"),
     ["plan", *MAP, "--json={w}/d/o.json"], (OK, ["d/o.json"], None)),
    ("user's file named .hdplan-tmp", lambda h, w: _old(w / ".hdplan-tmp"),
     ["plan", *MAP, "--json={w}/o.json"], "for its temporary files"),
    # outputs that are not regular files or new paths
    ("FIFO as --json", lambda h, w: _fifo(w / "o.json"), ["plan", *MAP, "--json={w}/o.json"],
     "is a FIFO (named pipe), not a regular file"),
    ("link to /dev/null as --json", lambda h, w: (w / "o.json").symlink_to("/dev/null"),
     ["plan", *MAP, "--json={w}/o.json"], "is under /dev"),
    ("folder as --json", lambda h, w: (w / "o.json").mkdir(), ["plan", *MAP, "--json={w}/o.json"],
     "is a folder; give a file name"),
    ("FIFO as --markdown", lambda h, w: _fifo(w / "t.md"), ["compare", *MAP, "--markdown={w}/t.md"],
     "is a FIFO"),
    ("FIFO as --strip", lambda h, w: (_copy_result(h, w), _fifo(w / "s.png")),
     ["render", "{w}/r.json", "--strip={w}/s.png"], "is a FIFO"),
    ("--strip under /proc", _copy_result, ["render", "{w}/r.json", "--strip=/proc/s.png"],
     "is under /proc"),
    ("--json whose folder is a file", lambda h, w: (w / "afile").write_text("mine\n"),
     ["plan", *MAP, "--json={w}/afile/o.json"], "is a regular file, not a folder"),
    ("--json of a 300-byte name", None, ["plan", *MAP, "--json={w}/" + "n" * 295 + ".json"],
     "more than the 255 this file system allows"),
    ("--json of a 250-byte name", None, ["plan", *MAP, "--json={w}/" + LONG + ".json"],
     (OK, [LONG + ".json"], None)),
    ("sweep --out=/dev/null", None, ["sweep", "{map}", "--pairs", "1", "--out=/dev/null"],
     "is under /dev"),
    ("sweep --out=/dev/zero", None, ["sweep", "{map}", "--pairs", "1", "--out=/dev/zero"],
     "is under /dev"),
    ("sweep --out=/dev/stdout", None, ["sweep", "{map}", "--pairs", "1", "--out=/dev/stdout"],
     "is under /dev"),
    ("FIFO as sweep --out", lambda h, w: _fifo(w / "o.jsonl"),
     ["sweep", "{map}", "--pairs", "1", "--out={w}/o.jsonl"], "is a FIFO"),
    ("folder as sweep --out", lambda h, w: (w / "o.jsonl").mkdir(),
     ["sweep", "{map}", "--pairs", "1", "--out={w}/o.jsonl"], "is a folder"),
    ("sweep --out whose summary name is too long", None,
     ["sweep", "{map}", "--pairs", "1", "--out={w}/" + LONG + ".jsonl"], "more than the 255"),
    # special files as inputs
    ("FIFO as scene", lambda h, w: _fifo(w / "s.xml"), ["plan", "{w}/s.xml"],
     "is a FIFO (named pipe), not a regular file"),
    ("/dev/zero as scene", None, ["plan", "/dev/zero"], "is a character device, not a regular"),
    ("FIFO as map", lambda h, w: _fifo(w / "f.map"), ["plan", "{w}/f.map", "--start", "0,0",
     "--goal", "1,1"], "map file '{w}/f.map' is a FIFO"),
    ("FIFO as scenario file", lambda h, w: _fifo(w / "ok.map.scen"),
     ["plan", "{map}", "--scenario", "0"], "is a FIFO"),
    ("FIFO as sweep target", lambda h, w: _fifo(w / "f.map"),
     ["sweep", "{w}/f.map", "--pairs", "1", "--out={w}/o.jsonl"], "is a FIFO"),
    ("FIFO as sweep --summary", lambda h, w: _fifo(w / "s.jsonl"),
     ["sweep", "--summary={w}/s.jsonl"], "is a FIFO"),
    ("FIFO as result (render)", lambda h, w: _fifo(w / "f.json"),
     ["render", "{w}/f.json", "--strip"], "result file '{w}/f.json' is a FIFO"),
    ("FIFO as result (view)", lambda h, w: _fifo(w / "f.json"), ["view", "{w}/f.json"],
     "result file '{w}/f.json' is a FIFO"),
    ("/dev/zero as result", None, ["render", "/dev/zero", "--strip"], "is a character device"),
    # cache entries: skipped, left alone, the grid classified again
    ("FIFO at the cache file (sample)", lambda h, w: _fifo(_cache(h, w)),
     ["sample", "scene", "-l", "4"], (OK, [], "is not a regular file (skipped, left alone)")),
    ("FIFO at the cache file (plan --eager)", lambda h, w: _fifo(_cache(h, w)),
     ["plan", "scene", "-l", "4", "--planner", "astar", "--eager"],
     (OK, [], "is not a regular file (skipped, left alone)")),
    ("folder at the cache file", lambda h, w: _cache(h, w).mkdir(),
     ["sample", "scene", "-l", "4"], (OK, [], "is not a regular file")),
    ("zip bomb at the cache file", lambda h, w: _lying_zip(_cache(h, w), declared=4_000_000_000),
     ["sample", "scene", "-l", "4"], (OK, ["{cache}"], "not decompressed")),
    ("npy header bomb at the cache file",
     lambda h, w: _lying_zip(_cache(h, w), header_shape=4_000_000_000),
     ["sample", "scene", "-l", "4"], (OK, ["{cache}"], "declares an array of 4,000,000,000 bytes")),
    ("huge file at the cache file", lambda h, w: _sparse(_cache(h, w), 2**24),
     ["sample", "scene", "-l", "4"], (OK, ["{cache}"], "a cache file of this grid has (not read)")),
    # sizes of what is read
    ("result nested 100000 deep (render)", lambda h, w: _deep_json(w / "d.json", 100_000),
     ["render", "{w}/d.json", "--strip"], "nested deeper than the 8 levels"),
    ("result nested 100000 deep (view)", lambda h, w: _deep_json(w / "d.json", 100_000),
     ["view", "{w}/d.json"], "nested deeper than the 8 levels"),
    ("result nested 50 deep", lambda h, w: _deep_json(w / "d.json", 50),
     ["render", "{w}/d.json", "--strip"], "nested deeper"),
    ("result of 100 MiB", lambda h, w: _sparse(w / "big.json", 100 * 2**20),
     ["render", "{w}/big.json", "--strip"], "more than the 64.0 MiB hdplan reads"),
    ("view of 200,000 waypoints", lambda h, w: _copy_result(h, w, "long.json"),
     ["view", "{w}/long.json"], "more than the 100,000 a replay may have"),
    ("render of 200,000 waypoints", lambda h, w: _copy_result(h, w, "long.json"),
     ["render", "{w}/long.json", "--strip={w}/s.png"], "more than the limit of 100,000 frames"),
    # workers and the viewer's address
    ("sweep --workers 99999", None, ["sweep", "{map}", "--pairs", "1", "--out={w}/o.jsonl",
     "--workers", "99999"], "--workers 99999 is more worker processes"),
    ("sample --workers 99999", None, ["sample", "scene", "-l", "4", "--workers", "99999"],
     "--workers 99999 is more worker processes"),
    ("view --port in Arabic-Indic digits", _copy_result, ["view", "{w}/r.json", "--port=\u0663"],
     "ASCII digits"),
    ("view --port in full-width digits", _copy_result,
     ["view", "{w}/r.json", "--port=\uff18\uff10"], "ASCII digits"),
    ("view --host not of this machine", _copy_result,
     ["view", "{w}/r.json", "--host", "192.0.2.1"], "is not an address of this machine"),
]  # fmt: skip


def _tree(folder: Path) -> dict[str, tuple[str, str]]:
    """Every entry under ``folder`` (not following links): its kind and, for a file, digest."""
    out: dict[str, tuple[str, str]] = {}
    for root, dirs, names in os.walk(folder):
        for name in dirs + names:
            p = Path(root) / name
            st = os.lstat(p)
            kind = stat.S_IFMT(st.st_mode)
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if stat.S_ISREG(kind) else ""
            out[str(p.relative_to(folder))] = (str(kind), digest)
    return out


def _watchdog() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (HOSTILE_MEMORY, HOSTILE_MEMORY))


@pytest.mark.parametrize(
    ("setup", "args", "expected"), [c[1:] for c in HOSTILE], ids=[c[0] for c in HOSTILE]
)
def test_hostile_case(
    hostile: dict[str, Any], tmp_path: Path, setup: Setup | None, args: list[str], expected: Any
) -> None:
    """One line and exit 2 (or the right result), no file lost, bounded memory and time."""
    w = tmp_path / "w"
    w.mkdir()
    (w / "ok.map").write_bytes((hostile["dir"] / "ok.map").read_bytes())
    if setup is not None:
        setup(hostile, w)
    fill = {"{w}": str(w), "{map}": str(w / "ok.map"), "{cache}": f"cache/{hostile['cache_name']}"}
    argv = []
    for a in args:
        for k, v in fill.items():
            a = a.replace(k, v)
        argv.append(a)
    before = _tree(w)
    dev_before = set(os.listdir("/dev"))
    env = {**os.environ, "HDPLAN_CACHE": str(w / "cache"), "PYTHONUNBUFFERED": "1"}
    try:
        r = subprocess.run(
            [sys.executable, "-m", "hdplan", *argv], cwd=w, env=env, capture_output=True,
            text=True, timeout=HOSTILE_TIMEOUT, preexec_fn=_watchdog, stdin=subprocess.DEVNULL,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail(f"hdplan {' '.join(argv)[:200]} ran past {HOSTILE_TIMEOUT:g} s")
    assert "Traceback" not in r.stderr and "MemoryError" not in r.stderr, r.stderr[-3000:]
    if isinstance(expected, str):
        assert r.returncode == 2, (r.stdout[-2000:], r.stderr[-2000:])
        lines = r.stderr.strip().splitlines()  # argparse's usage errors add "see 'hdplan -h'"
        assert len(lines) == 1 or (len(lines) == 2 and lines[1].startswith("see ")), r.stderr
        fragment = expected
        for k, v in fill.items():
            fragment = fragment.replace(k, v)
        assert fragment in lines[0], lines[0]
        allowed: list[str] = []
    else:
        _, allowed, fragment = expected
        allowed = [fill.get(a, a) for a in allowed]
        assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-2000:])
        assert fragment is None or fragment in r.stdout + r.stderr, r.stderr[-2000:]
        for name in allowed:
            assert stat.S_ISREG(os.lstat(w / name).st_mode), f"{name} was not written"
    after = _tree(w)
    lost = {k: v for k, v in before.items() if after.get(k) != v and k not in allowed}
    assert not lost, f"changed, replaced or deleted: {sorted(lost)}"
    made = set(after) - set(before) - set(allowed) - {"d", "cache"}
    made = {m for m in made if not m.startswith("cache/") or not isinstance(expected, tuple)}
    assert not made, f"created outside the requested output: {sorted(made)}"
    assert set(os.listdir("/dev")) == dev_before, "something was created in /dev"


def test_a_failed_sweep_leaves_no_results_file(tmp_path: Path) -> None:
    """A sweep whose cluster cannot be reached leaves no (empty) --out behind."""
    from hdplan.sweeps import ProblemSource, build_tasks, expand_targets, option_grid, run_tasks

    m = tmp_path / "ok.map"
    m.write_text("type octile\nheight 5\nwidth 5\nmap\n" + ".....\n" * 5)
    tasks = build_tasks(expand_targets([str(m)]), ProblemSource(pairs=1), option_grid(["bf"], {}))
    out = tmp_path / "o.jsonl"
    with pytest.raises(Exception):  # noqa: B017 - whatever Dask raises for the address
        run_tasks(tasks, out, scheduler="notaurl")
    assert not out.exists()
    out.write_text("")  # a results file of the user's, empty, is kept
    with pytest.raises(Exception):  # noqa: B017
        run_tasks(tasks, out, scheduler="notaurl")
    assert out.exists()
