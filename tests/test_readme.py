"""The README's Python example runs as written, and its commands are the real ones."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from conftest import BENCHMARKS, REPO

README = (REPO / "README.md").read_text()


# The example reads the shipped maze, relative to the repository; it runs on the
# benchmark folder's copy (``$HDPLAN_BENCHMARKS``, else the shipped one).
README_MAZE = "models/maps/movingai/maze512-1-1.map"
MAZE = BENCHMARKS / "maze512-1-1.map"


@pytest.mark.skipif(not MAZE.is_file(), reason=f"benchmark maps absent ({MAZE.parent})")
def test_python_example_runs(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    code = re.search(r"From Python:\n\n```python\n(.*?)```", README, re.S)
    assert code is not None, "the README lost its Python example"
    monkeypatch.chdir(REPO)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path))
    namespace: dict = {}
    exec(code.group(1).replace(README_MAZE, str(MAZE)), namespace)
    assert namespace["result"].success


def test_two_commands_are_in_ci() -> None:
    ci = (REPO / ".ci" / "run").read_text()
    test_command = 'pip install -e ".[test]" && python -m pytest'
    assert test_command in README
    assert test_command in ci
    assert "pip install -e . && python scripts/run_scene.py" in README
    assert os.access(REPO / "scripts" / "run_scene.py", os.R_OK)
