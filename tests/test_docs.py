"""The pages in docs/: the CLI reference is the parser's, the navigation names every
page, the design page has every section the code cites, and the guide's example runs.

The site itself is built by ``mkdocs build --strict`` in CI (the extra ``[docs]``);
these checks need only the test extra.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
from pathlib import Path
from types import ModuleType

import pytest

from conftest import BENCHMARKS, REPO

DOCS = REPO / "docs"


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, REPO / "scripts" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cli_reference_is_the_parsers() -> None:
    """docs/cli.md is what scripts/gen_cli_reference.py writes from the parser now."""
    page = _script("gen_cli_reference").cli_reference()
    assert (DOCS / "cli.md").read_text() == page, (
        "docs/cli.md is out of date: run python scripts/gen_cli_reference.py"
    )


def test_cli_reference_names_every_command_and_option() -> None:
    """Against the parser itself: every subcommand, every option string and every
    help text appears in the generated page."""
    from hdplan.cli import _parser

    page = _script("gen_cli_reference").cli_reference()
    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 7
    for name, sp in sub.choices.items():
        section = page.split(f"## `hdplan {name}`\n", 1)
        assert len(section) == 2, f"no section for 'hdplan {name}'"
        text = section[1].split("\n## ", 1)[0]
        for action in sp._actions:
            if isinstance(action, argparse._HelpAction) or action.help is argparse.SUPPRESS:
                continue
            for flag in action.option_strings:
                assert flag in text, f"'hdplan {name}' {flag} is missing"
            first_words = " ".join((action.help or "").split()[:3])
            plain = text.replace("\\", "")
            assert first_words in plain, f"'hdplan {name}' {action.dest}: help missing"


def test_navigation_names_every_page() -> None:
    """Every docs/*.md is in mkdocs.yml's nav and every nav entry is a page."""
    config = (REPO / "mkdocs.yml").read_text()
    nav = config.split("\nnav:\n", 1)[1]
    listed = set(re.findall(r"^  - [^:#]+: (\S+\.md)\s*$", nav, re.M))
    assert listed == {p.name for p in DOCS.glob("*.md")}


def test_design_page_has_every_section_the_code_cites() -> None:
    """Docstrings and comments cite docs/design.md by section: each exists."""
    design = (DOCS / "design.md").read_text()
    sections = set(re.findall(r"^## (\d+)\. ", design, re.M))
    assert {str(i) for i in range(1, 13)} <= sections
    citation = re.compile(r"docs/design\.md,? (?:section |sections )?(\d+)")
    cited: dict[str, str] = {}
    for folder in ("src", "tests", "scripts"):
        for path in (REPO / folder).rglob("*.py"):
            for m in citation.finditer(path.read_text()):
                cited[m.group(1)] = str(path.relative_to(REPO))
    assert len(cited) >= 8
    missing = {n: where for n, where in cited.items() if n not in sections}
    assert not missing, f"cited sections not in docs/design.md: {missing}"
    stale = [p.name for p in (REPO / "src").rglob("*.py") if "algorithms.md" in p.read_text()]
    assert not stale, f"{stale} still cite algorithms.md, which is not in the repository"


# The example reads the shipped maze, relative to the repository; it runs on the
# benchmark folder's copy (``$HDPLAN_BENCHMARKS``, else the shipped one).
GUIDE_MAZE = "models/maps/movingai/maze512-1-1.map"
MAZE = BENCHMARKS / "maze512-1-1.map"


@pytest.mark.skipif(not MAZE.is_file(), reason=f"benchmark maps absent ({MAZE.parent})")
def test_guide_python_example_runs(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    guide = (DOCS / "guide.md").read_text()
    code = re.search(r"From Python:\n\n```python\n(.*?)```", guide, re.S)
    assert code is not None, "the guide lost its Python example"
    monkeypatch.chdir(REPO)
    monkeypatch.setenv("HDPLAN_CACHE", str(tmp_path))
    namespace: dict = {}
    exec(code.group(1).replace(GUIDE_MAZE, str(MAZE)), namespace)
    assert namespace["result"].success


def test_options_the_guides_name_are_the_parsers() -> None:
    """Every ``--option`` the hand-written pages name is one of hdplan's (so the
    guide's words cannot keep an option the parser has dropped or renamed)."""
    from hdplan.cli import _parser

    parser = _parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    known = {
        s for p in (parser, *sub.choices.values()) for a in p._actions for s in a.option_strings
    }
    for name in ("guide.md", "own-scene.md", "certified.md"):
        named: set[str] = set()
        for line in (DOCS / name).read_text().splitlines():
            if "scripts/" in line or "pip install" in line:
                continue  # a script's or pip's own options
            for span in re.findall(r"`([^`]*)`", line):
                named |= set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", span))
        assert len(named) >= 3 or name == "certified.md"
        unknown = sorted(named - known)
        assert not unknown, f"docs/{name} names options hdplan does not have: {unknown}"
