"""The wheel runs anywhere: it carries the shipped models (the data package
``hdplan.models``), so an installed ``hdplan`` plans its default scene from any
folder, without the repository and without ``HDPLAN_MODELS``.

The test builds the wheel from a copy of the sources (the repository's own build/
folder is left alone), installs it with no dependencies into a fresh virtual
environment whose dependencies come from this one, and runs ``hdplan plan``,
``hdplan scenes`` and ``python -m hdplan`` from an empty temporary folder.
About 30 s: slow, but always run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import venv
import zipfile
from pathlib import Path

import pytest

from hdplan.targets import models_dir, packaged_models_dir

REPO = Path(__file__).resolve().parents[1]


def _packages_under_src() -> set[str]:
    src = REPO / "src"
    return {
        ".".join(p.parent.relative_to(src).parts)
        for p in src.rglob("__init__.py")
        if "__pycache__" not in p.parts
    }


def test_the_package_list_names_every_package_and_the_models() -> None:
    # pyproject lists the packages by hand (the models are mapped from outside src/):
    # a new subpackage missing from the list would be missing from the wheel.
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert set(cfg["packages"]) == _packages_under_src() | {"hdplan.models"}
    assert cfg["package-dir"]["hdplan.models"] == "models"


def test_a_clone_uses_the_repository_models(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("HDPLAN_MODELS", raising=False)
    assert not packaged_models_dir().exists()  # src/hdplan/models: only in a wheel
    assert models_dir() == REPO / "models"
    monkeypatch.setenv("HDPLAN_MODELS", "/elsewhere/models")
    assert models_dir() == Path("/elsewhere/models")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO / name, src / name)
    for name in ("src", "models"):
        shutil.copytree(REPO / name, src / name, ignore=ignore)
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(out), str(src)],
        check=True,
        timeout=300,
    )
    (whl,) = out.glob("hdplan-*.whl")
    return whl


def test_the_wheel_carries_every_model_file(wheel: Path) -> None:
    shipped = {
        p.relative_to(REPO / "models").as_posix()
        for p in (REPO / "models").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }
    names = set(zipfile.ZipFile(wheel).namelist())
    inside = {n.removeprefix("hdplan/models/") for n in names if n.startswith("hdplan/models/")}
    assert shipped == inside
    assert "hdplan/models/hd_arm/scene.xml" in names


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with the wheel; its dependencies are this environment's packages."""
    env_dir = tmp_path_factory.mktemp("venv")
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True,
        timeout=300,
    )
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    # This environment's site-packages as a plain path (no .pth of it is read, so the
    # editable hdplan of this environment is not importable there: the wheel's is).
    deps = sysconfig.get_paths()["purelib"]
    (Path(site) / "hdplan_test_deps.pth").write_text(deps + "\n")
    return env_dir


def _run(env_dir: Path, args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HDPLAN_MODELS", "PYTHONPATH")}
    return subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300, check=False
    )


def test_the_installed_wheel_plans_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    python = str(installed / "bin" / "python")
    where = _run(installed, [python, "-c", "import hdplan, hdplan.targets as t; "
                             "print(hdplan.__file__); print(t.models_dir())"], empty)  # fmt: skip
    assert where.returncode == 0, where.stderr
    module, models = where.stdout.split()
    assert Path(module).is_relative_to(installed), module  # the wheel's hdplan, not the clone
    assert Path(models) == Path(module).parent / "models"

    planned = _run(installed, [str(installed / "bin" / "hdplan"), "plan"], empty)
    assert planned.returncode == 0, planned.stderr
    assert "hdi: success" in planned.stdout, planned.stdout
    assert "scene.xml" in planned.stdout

    listed = _run(installed, [str(installed / "bin" / "hdplan"), "scenes"], empty)
    assert listed.returncode == 0, listed.stderr
    assert "(default)" in listed.stdout and "scene_mesh" in listed.stdout

    described = _run(installed, [python, "-m", "hdplan", "scenes", "scene_mesh"], empty)
    assert described.returncode == 0, described.stderr
    assert "keyframes: home, start, goal" in described.stdout
    assert list(empty.iterdir()) == []  # planning without output options writes nothing
