"""A clean tree after the README's two commands: the first writes renders/scene/,
which git ignores (the README's pictures are in renders/gallery/), and MuJoCo's log
goes to the cache folder, not to the current folder."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hdplan.render.outputs import default_output_dir
from hdplan.targets import default_scene

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    shutil.which("git") is None or not (REPO / ".git").exists(),
    reason="needs a git checkout of the repository",
)


def _git(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["git", *args], cwd=REPO, capture_output=True, text=True, timeout=60, check=False
    )


def test_the_first_command_writes_where_git_does_not_track() -> None:
    out = default_output_dir(default_scene(), "renders")  # run_scene.py's default folder
    assert out == Path("renders/scene")
    for name in ("hdi.json", "hdi.mp4", "hdi_motion.mp4", "hdi_strip.png", "table.md"):
        assert _git("check-ignore", "-q", str(out / name)).returncode == 0, name
    assert _git("ls-files", "renders/scene").stdout == ""


def test_the_mujoco_log_is_untracked_and_ignored() -> None:
    assert _git("ls-files", "MUJOCO_LOG.TXT").stdout == ""
    assert _git("check-ignore", "-q", "MUJOCO_LOG.TXT").returncode == 0


def test_the_readme_pictures_are_tracked_in_the_gallery() -> None:
    readme = (REPO / "README.md").read_text()
    shown = re.findall(r"\]\((renders/[^)]+)\)", readme)
    assert "renders/gallery/hdi_strip.png" in shown
    assert not [p for p in shown if p.startswith("renders/scene/")]
    tracked = set(_git("ls-files", "renders").stdout.split())
    for p in shown:
        if p.startswith("renders/gallery/"):
            assert p in tracked, p


def test_mujoco_writes_its_log_into_the_cache_folder(tmp_path: Path) -> None:
    """A real MuJoCo warning (NaN velocity) from a process in an empty folder."""
    cwd, cache = tmp_path / "here", tmp_path / "cache"
    cwd.mkdir()
    code = (
        "import mujoco, hdplan.mujoco.scene\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/>"
        '<geom size=".1"/></body></worldbody></mujoco>\')\n'
        "d = mujoco.MjData(m)\n"
        "d.qvel[:] = float('nan')\n"
        "mujoco.mj_step(m, d)\n"
    )
    env = {**os.environ, "HDPLAN_CACHE": str(cache)}
    subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, check=True, timeout=120,
                   capture_output=True)  # fmt: skip
    assert list(cwd.iterdir()) == []
    log = (cache / "MUJOCO_LOG.TXT").read_text()
    assert "Nan, Inf or huge value in QVEL" in log


def test_a_chosen_log_file_is_kept(tmp_path: Path) -> None:
    code = (
        "import mujoco\n"
        "c = mujoco.MjLogConfig.get(); c.logfile = 'mine.txt'; c.set()\n"
        "from hdplan.mujoco.mjcf import route_mujoco_log\n"
        "assert route_mujoco_log() is None\n"
        "assert mujoco.MjLogConfig.get().logfile == 'mine.txt'\n"
    )
    env = {**os.environ, "HDPLAN_CACHE": str(tmp_path / "cache")}
    subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True, timeout=120)
