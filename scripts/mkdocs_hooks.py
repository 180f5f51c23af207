"""mkdocs hooks (mkdocs.yml: ``hooks``): the docs read the repository's files in place.

The pages in ``docs/`` link to the repository's outputs as GitHub resolves them from
``docs/`` (``../renders/tables/table1_paper.png``). For the site:

- every picture and video under ``renders/`` and ``models/`` joins the site at its
  path in the repository (``renders/tables/table1_paper.png``), and a page's links
  that climb out of ``docs/`` are rewritten to point there;
- a line ``<!-- include --> [text](../renders/tables/RESULTS.md)`` is replaced by
  that file (on GitHub only the link shows). Its headings are shifted to sit under
  the heading the line stands in, a first heading that repeats that heading is
  dropped, and its links, written relative to the repository root as
  ``hdplan.reproduce`` writes them, are made relative to the page.

So a results table is written once, by the script that measures it, and the site
shows it without a copy in ``docs/``.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
MEDIA_DIRS = ("renders", "models")
MEDIA = {".png", ".jpg", ".jpeg", ".gif", ".svg", ".mp4", ".webm", ".pdf"}

INCLUDE = re.compile(r"^<!-- include --> \[[^\]]*\]\(([^)\s]+)\)\s*$")
LINK = re.compile(r"(!?\[(?:[^\]\\]|\\.)*\]\()([^)\s]+)(\))")
HEADING = re.compile(r"^(#{1,6})(\s+.*)$")
FENCE = re.compile(r"^\s*(```|~~~)")


def on_files(files: Files, config: Any) -> Files:
    """Add the repository's pictures and videos at their repository paths."""
    for top in MEDIA_DIRS:
        for path in sorted((ROOT / top).rglob("*")):
            if path.suffix.lower() in MEDIA and path.is_file():
                uri = path.relative_to(ROOT).as_posix()
                if files.get_file_from_path(uri) is None:
                    files.append(File.generated(config, uri, abs_src_path=str(path)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """Expand the include lines, then point the links out of docs/ into the site."""
    depth = page.file.src_uri.count("/")
    up = "../" * (depth + 1)  # from the page's folder to the repository root
    out: list[str] = []
    heading_level, heading_text = 1, ""
    fenced = False
    for line in markdown.splitlines():
        if FENCE.match(line):
            fenced = not fenced
        m = None if fenced else INCLUDE.match(line)
        if m is None:
            h = None if fenced else HEADING.match(line)
            if h:
                heading_level, heading_text = len(h.group(1)), h.group(2).strip()
            out.append(_from_docs(line, up, depth) if not fenced else line)
            continue
        target = m.group(1)
        if not target.startswith(up):
            raise PluginError(f"{page.file.src_uri}: include {target!r} is not in the repository")
        path = ROOT / target[len(up) :]
        if not path.is_file():
            raise PluginError(f"{page.file.src_uri}: include {target!r}: no such file {path}")
        out += _included(path.read_text(), heading_level, heading_text, depth)
    return "\n".join(out) + "\n"


def _from_docs(line: str, up: str, depth: int) -> str:
    """A page's links that climb out of docs/ (``../renders/x.png``) as site paths."""

    def fix(m: re.Match[str]) -> str:
        url = m.group(2)
        if not url.startswith(up) or url.startswith(up + "docs/"):
            return m.group(0)
        return m.group(1) + "../" * depth + url[len(up) :] + m.group(3)

    return LINK.sub(fix, line)


def _included(text: str, level: int, title: str, depth: int) -> list[str]:
    """An included file's lines: headings under ``level``, links from the root."""
    lines = text.splitlines()
    fenced = False
    levels = []
    for line in lines:
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced and (h := HEADING.match(line)):
            levels.append(len(h.group(1)))
    first = next((i for i, s in enumerate(lines) if s.strip()), None)
    if first is not None and (h := HEADING.match(lines[first])) and h.group(2).strip() == title:
        lines = lines[first + 1 :]
        levels = levels[1:]
    shift = level + 1 - min(levels) if levels else 0
    out = []
    fenced = False
    for line in lines:
        if FENCE.match(line):
            fenced = not fenced
        if fenced or FENCE.match(line):
            out.append(line)
            continue
        if h := HEADING.match(line):
            line = "#" * max(1, min(6, len(h.group(1)) + shift)) + h.group(2)
        out.append(LINK.sub(lambda m: _root_link(m, depth), line))
    return out


def _root_link(m: re.Match[str], depth: int) -> str:
    """A link written relative to the repository root, made relative to the page."""
    url = m.group(2)
    if re.match(r"^[a-z][a-z0-9+.-]*:|^#|^/", url):
        return m.group(0)
    return m.group(1) + "../" * depth + posixpath.normpath(url) + m.group(3)
