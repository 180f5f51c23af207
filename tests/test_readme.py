"""The README is a front page whose commands are the real ones, and every link and
picture in it and in docs/ leads to a file of the repository."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
import tomllib
import unicodedata
from pathlib import Path

import pytest

from conftest import REPO

README = (REPO / "README.md").read_text()
TEST_COMMAND = 'pip install -e ".[test]" && python -m pytest'
RUN_COMMAND = "pip install -e . && python scripts/run_scene.py"

# Markdown links and pictures: [text](target) and ![alt](target).
LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def _pages() -> list[Path]:
    return [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


def _links(text: str) -> list[str]:
    """The link targets of a Markdown text, outside code blocks and code spans."""
    out: list[str] = []
    fenced = False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out += LINK.findall(re.sub(r"`[^`]*`", "", line))
    return out


def _slug(heading: str) -> str:
    """A heading's anchor as MkDocs makes it (GitHub's differs only in runs of '-')."""
    text = re.sub(r"`|\*|\\", "", heading)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def _anchors(page: Path) -> set[str]:
    fenced = False
    out = set()
    for line in page.read_text().splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced and (m := re.match(r"^#{1,6}\s+(.*)$", line)):
            out.add(_slug(m.group(1)))
    return out


def _resolves(page: Path, target: str) -> str | None:
    """None when a relative link of page leads to a file (and heading) of the
    repository, else what is wrong."""
    if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:
        return None
    path_part, _, anchor = target.partition("#")
    dest = (page.parent / path_part).resolve() if path_part else page
    if not dest.is_relative_to(REPO):
        return f"{target} leaves the repository"
    if not dest.exists():
        return f"{target}: no such file {dest.relative_to(REPO)}"
    if anchor and dest.suffix == ".md":
        if re.sub("-+", "-", anchor) not in _anchors(dest):
            return f"{target}: {dest.name} has no heading #{anchor}"
    return None


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_link_and_picture_leads_to_a_file(page: Path) -> None:
    wrong = [w for t in _links(page.read_text()) if (w := _resolves(page, t))]
    assert not wrong, f"{page.relative_to(REPO)}: " + "; ".join(wrong)


def test_the_link_check_sees_a_broken_link(tmp_path: Path) -> None:
    """The check above is not vacuous: it reports a missing file and a missing heading."""
    assert _resolves(REPO / "README.md", "docs/nope.md") is not None
    assert _resolves(REPO / "README.md", "docs/guide.md#no-such-heading") is not None
    assert _resolves(REPO / "README.md", "renders/gallery/no_such_picture.png") is not None
    assert _resolves(REPO / "README.md", "docs/guide.md#using-it") is None
    assert _resolves(REPO / "docs" / "guide.md", "../renders/tables/table1_paper.png") is None


def test_readme_is_a_front_page() -> None:
    assert len(README.splitlines()) <= 250
    for page in ("guide", "cli", "own-scene", "joints", "certified", "simulation", "sweeps",
                 "results", "design"):  # fmt: skip
        assert f"(docs/{page}.md" in README, f"the README does not link docs/{page}.md"


def test_two_commands_are_in_ci() -> None:
    ci = (REPO / ".ci" / "run").read_text()
    assert TEST_COMMAND in README
    assert TEST_COMMAND in ci
    assert RUN_COMMAND in README


def test_two_commands_name_what_exists() -> None:
    """The extra the test command installs is declared, and the script the first
    command runs starts (its --help, which imports hdplan and parses its options)."""
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    assert "pytest>=8" in " ".join(extras["test"])
    run = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "run_scene.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert "usage: run_scene.py" in run.stdout


def test_tour_commands_parse_with_the_real_parser() -> None:
    """Every line of the README's tour is a command hdplan's parser accepts as written."""
    from hdplan.cli import _parser

    tour = re.search(r"## A ten-line tour\n\n```bash\n(.*?)```", README, re.S)
    assert tour is not None, "the README lost its tour"
    lines = [ln.split("  #")[0].strip() for ln in tour.group(1).splitlines() if ln.strip()]
    assert len(lines) == 10
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "hdplan", line
        try:
            args = _parser().parse_args(argv[1:])
        except SystemExit as e:
            pytest.fail(f"hdplan's parser refuses the README's {line!r} (exit {e.code})")
        assert hasattr(args, "run"), line
