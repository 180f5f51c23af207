"""One table's outputs: Markdown, fixed-width text and JSON, and its pictures.

:func:`write_table` writes a :class:`hdplan.reproduce.table_runs.TableRun` as
Markdown and JSON (:func:`table_markdown`, :func:`table_document`; the terminal's
:func:`table_text`); :func:`map_pictures` and :func:`cspace_pictures` draw Fig. 2-6
and Fig. 10 styles, with a :func:`montage`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

import hdplan.render as hr
from hdplan.files import atomic_output, write_text
from hdplan.mujoco.versions import mujoco_version
from hdplan.render.outputs import save_result_picture
from hdplan.reproduce._common import NONE, BoolGrid, _num, prose
from hdplan.reproduce.table_runs import DSTAR, TableRun, versus, versus_lines
from hdplan.sweeps.compare import markdown_head, markdown_row, rows
from hdplan.sweeps.relations import MUCH
from hdplan.targets import SceneTarget

if TYPE_CHECKING:
    from hdplan.targets import Target

__all__ = [
    "TABLE_COLUMNS",
    "cspace_pictures",
    "map_pictures",
    "montage",
    "table_document",
    "table_markdown",
    "table_text",
    "write_table",
]

# -- formatting --------------------------------------------------------------------

TABLE_COLUMNS = (
    "planner",
    "status",
    "N",
    "S",
    "S_lb",
    "S_route",
    "P",
    "checks",
    "hits",
    "time [s]",
    "paper N",
    "paper S",
    "paper P",
)


def _cells(run: TableRun) -> list[list[str]]:
    out = []
    for e, r in run.results:
        p = run.paper.get(e.label)
        out.append(
            [
                e.label,
                r.status.value,
                str(r.N),
                _num(r.S),
                _num(r.S_lb),
                _num(r.S_route),
                _num(r.P),
                str(r.checks),
                str(r.hits),
                f"{r.wall_time:.2f}",
                _num(p.N) if p else NONE,
                _num(p.S) if p else NONE,
                _num(p.P) if p else NONE,
            ]
        )
    return out


def table_markdown(run: TableRun, *, heading: str = "###") -> str:
    """The table (with the paper's numbers beside), its relations and notes, as Markdown."""
    lines = [f"{heading} {run.title}", "", run.problem, ""]
    lines += [prose("made_with", mujoco=mujoco_version()), ""]
    lines += markdown_head(TABLE_COLUMNS, left=2)
    lines += [markdown_row(row) for row in _cells(run)]
    lines += ["", prose("relations_heading", much=MUCH), ""]
    lines += [f"- {rel.line()}" for rel in run.relations]
    vs = versus_lines(run)
    if vs:
        lines += ["", prose("versus_heading", dstar=DSTAR), ""]
        lines += [f"- {x}" for x in vs]
    if run.notes:
        lines += [""] + [f"- {n}" for n in run.notes]
    if run.explanations:
        lines += ["", prose("why_heading"), ""]
        lines += [f"- {x}" for x in run.explanations]
    return "\n".join(lines) + "\n"


def table_text(run: TableRun) -> str:
    """The table, relations and notes for the terminal (fixed width)."""
    table = [list(TABLE_COLUMNS), *_cells(run)]
    widths = [max(len(t[i]) for t in table) for i in range(len(TABLE_COLUMNS))]

    def fmt(t: list[str]) -> str:
        return "  ".join(
            v.ljust(w) if i < 2 else v.rjust(w)
            for i, (v, w) in enumerate(zip(t, widths, strict=True))
        )

    head = fmt(table[0])
    lines = [run.title, run.problem, head, "-" * len(head)]
    lines += [fmt(t) for t in table[1:]]
    lines += [f"relations (≫: ratio ≥ {MUCH:g}):"]
    lines += [f"  {rel.line()}" for rel in run.relations]
    lines += [f"  HD-I vs {DSTAR}: {x}" for x in versus_lines(run)]
    lines += [f"  note: {n}" for n in run.notes]
    return "\n".join(lines)


def table_document(run: TableRun) -> dict[str, Any]:
    """The JSON document of a table."""
    table_rows = rows(list(run.results))
    for row, (e, _) in zip(table_rows, run.results, strict=True):
        p = run.paper.get(e.label)
        row["paper"] = dataclasses.asdict(p) if p else None
    return {
        "format": "hdplan-table/1",
        "mujoco": mujoco_version(),
        "key": run.key,
        "title": run.title,
        "paper_table": run.paper_table,
        "problem": run.problem,
        "info": dict(run.info),
        "much": MUCH,
        "rows": table_rows,
        "relations": [rel.to_dict() for rel in run.relations],
        "versus": versus(run),
        "notes": list(run.notes),
        "explanations": list(run.explanations),
        "wall_time": run.wall_time,
        "markdown": table_markdown(run),
    }


def write_table(run: TableRun, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write ``<key>.md`` and ``<key>.json`` into out_dir."""
    d = Path(out_dir)
    return [
        write_text(d / f"{run.key}.md", table_markdown(run, heading="#")),
        write_text(d / f"{run.key}.json", json.dumps(table_document(run), indent=1) + "\n"),
    ]


# -- pictures ------------------------------------------------------------------------


def _slug(label: str) -> str:
    return label.lower().replace("*", "star").replace("-", "").replace(" ", "_")


def map_pictures(run: TableRun, occupancy: BoolGrid, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Fig. 2-6: one picture per planner (Obs, visited cells, motion, path), and a montage.

    Files: ``<key>_<planner>.png`` and ``<key>.png`` (all side by side).
    """
    d = Path(out_dir)
    written, panels = [], []
    for e, r in run.results:
        p = d / f"{run.key}_{_slug(e.label)}.png"
        image = save_result_picture(occupancy, r, p)
        written.append(p)
        panels.append((f"{e.label}: N={r.N} S={r.S:.0f} P={r.P:.0f}", image))
    written.append(montage(panels, d / f"{run.key}.png"))
    return written


def cspace_pictures(
    run: TableRun, target: Target, out_dir: str | os.PathLike[str], *, progress: bool = False
) -> list[Path]:
    """Fig. 10: one C-space view per planner on the classified grid, and a montage.

    Classifies the whole grid (cached) if it is not yet: call it after planning, so
    that planning stays lazy.
    """
    assert isinstance(target, SceneTarget)
    occ = target.full_occupancy(progress=progress)
    d = Path(out_dir)
    written, panels = [], []
    for e, r in run.results:
        p = d / f"{run.key}_{_slug(e.label)}.png"
        image = hr.render_cspace(
            occ,
            p,
            path_cells=r.path,
            visited_cells=r.visited,
            ranges_rad=target.scene.ranges,
            joint_names=target.scene.joint_names,
            title=f"{target.name}: {e.label}, N={r.N}, P={r.P:.0f}",
        )
        written.append(p)
        panels.append((e.label, image))
    written.append(montage(panels, d / f"{run.key}.png"))
    return written


def montage(
    panels: Sequence[tuple[str, npt.NDArray[np.uint8]]],
    out_path: str | os.PathLike[str],
    *,
    gap: int = 12,
    caption_px: int = 18,
) -> Path:
    """Pictures side by side, each with a caption above, as one PNG."""
    from PIL import Image, ImageDraw, ImageFont

    if not panels:
        raise ValueError("montage needs at least one picture")
    font: Any
    try:
        font = ImageFont.load_default(size=caption_px)
    except (TypeError, OSError):  # Pillow without FreeType: the bitmap font
        font = ImageFont.load_default()
    top = caption_px + 10
    width = sum(im.shape[1] for _, im in panels) + gap * (len(panels) + 1)
    height = max(im.shape[0] for _, im in panels) + top + gap
    canvas = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    x = gap
    for caption, im in panels:
        canvas.paste(Image.fromarray(np.asarray(im, dtype=np.uint8)), (x, top))
        draw.text((x, 4), caption, fill=(0, 0, 0), font=font)
        x += im.shape[1] + gap
    out = Path(out_path)
    with atomic_output(out) as tmp:
        canvas.save(tmp, format="PNG")
    return out
