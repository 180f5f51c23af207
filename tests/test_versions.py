"""The MuJoCo version, stated truly: pyproject's range, and the version every result
JSON and table names; a result from another MuJoCo version re-renders with one note."""

from __future__ import annotations

import importlib
import json
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from packaging.requirements import Requirement
from packaging.version import Version

import hdplan
from conftest import MODELS
from hdplan import cli
from hdplan.mujoco.versions import mujoco_version
from hdplan.render.document import load_result, result_document, write_json
from hdplan.reproduce.table_outputs import table_document, table_markdown
from hdplan.reproduce.table_runs import run_table
from hdplan.sweeps.compare import default_entries, format_json
from hdplan.targets import load_target
from hdplan.world import ArrayWorld

REPO = Path(__file__).resolve().parents[1]
SCENE = MODELS / "hd_arm" / "scene.xml"


def _requirement(name: str) -> Requirement:
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (req,) = [Requirement(d) for d in deps if Requirement(d).name == name]
    return req


def test_pyproject_states_the_mujoco_range_the_code_needs() -> None:
    req = _requirement("mujoco")
    lows = [Version(s.version) for s in req.specifier if s.operator == ">="]
    highs = [Version(s.version) for s in req.specifier if s.operator == "<"]
    assert lows == [Version("4.0.0")]  # mujoco.studio is new in 4.0.0 (batch: 3.17.0)
    assert highs == [Version(f"{lows[0].major + 1}")]  # below the next major
    assert req.specifier.contains(mujoco.__version__)
    # What the code uses of those versions is there.
    batch = importlib.import_module("mujoco.batch")
    web_viewer = importlib.import_module("mujoco.studio.web_viewer")
    assert hasattr(batch, "Batch") and hasattr(web_viewer, "WebViewer")


def test_mujoco_version_is_the_imported_one() -> None:
    assert mujoco_version() == mujoco.__version__ == mujoco.mj_versionString()


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("versions")
    target = load_target(SCENE, resolution=4)
    result = hdplan.plan(target.world, target.start, target.goal, planner="hdi")
    assert result.success
    path = folder / "hdi.json"
    write_json(path, result_document(target, result, relative_to=folder))
    return path


def _edited(src: Path, dst: Path, **changes: object) -> Path:
    doc = json.loads(src.read_text())
    source = changes.pop("source", None)
    doc.update(changes)
    if isinstance(source, dict):
        doc["source"].update(source)
    dst.write_text(json.dumps(doc))
    return dst


def test_a_result_names_its_mujoco_version(saved: Path) -> None:
    doc = json.loads(saved.read_text())
    assert doc["mujoco"] == mujoco.__version__
    back = load_result(saved)
    assert back.warnings == () and back.notes == ()


def test_another_mujoco_version_is_a_note_not_a_changed_model(saved: Path) -> None:
    # A result from MuJoCo 4.0.1: its compiled-model hash is 4.0.1's MJB, which differs.
    other = _edited(saved, saved.with_name("old.json"), mujoco="4.0.1",
                    source={"model_sha256": "0" * 64})  # fmt: skip
    back = load_result(other)
    assert back.warnings == ()
    assert back.notes == (
        f"made with MuJoCo 4.0.1, re-rendered with {mujoco.__version__}: same scene file "
        "(compiled models are compared only under one MuJoCo version)",
    )
    # The same hash under this version is a changed model: the warning stays.
    same = _edited(saved, saved.with_name("same.json"), source={"model_sha256": "0" * 64})
    (w,) = load_result(same).warnings
    assert "compiled model of scene.xml changed" in w
    assert load_result(same).notes == ()
    # A result that names no version cannot tell: a changed model is a warning.
    doc = json.loads(saved.read_text())
    del doc["mujoco"]
    doc["source"]["model_sha256"] = "0" * 64
    unnamed = saved.with_name("unnamed.json")
    unnamed.write_text(json.dumps(doc))
    (w,) = load_result(unnamed).warnings
    assert "names no MuJoCo version" in w


def test_render_prints_one_note_line(
    saved: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = _edited(saved, tmp_path / "old.json", mujoco="4.0.1",
                    source={"model_sha256": "0" * 64, "path": str(SCENE)})  # fmt: skip
    assert cli.main(["render", str(other), f"--cspace={tmp_path / 'c.png'}"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [f"hdplan render: note: made with MuJoCo 4.0.1, re-rendered with "
                   f"{mujoco.__version__}: same scene file (compiled models are compared "
                   "only under one MuJoCo version)"]  # fmt: skip
    assert (tmp_path / "c.png").stat().st_size > 0


def test_tables_name_the_mujoco_version() -> None:
    world = ArrayWorld(np.zeros((8, 8), dtype=bool))
    run = run_table("table1_tiny", "T", world, (0, 0), (7, 7), default_entries(2), paper_table=1,
                    problem="p")  # fmt: skip
    assert table_document(run)["mujoco"] == mujoco.__version__
    assert f"Made with MuJoCo {mujoco.__version__}." in table_markdown(run)
    results = list(run.results)
    assert {r["mujoco"] for r in json.loads(format_json(results))} == {mujoco.__version__}
