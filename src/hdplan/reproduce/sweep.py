"""HD-I's alpha swept on a known grid: N, S and P per alpha, as a table and a plot."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from hdplan.api import plan
from hdplan.files import atomic_output
from hdplan.grid import Cell
from hdplan.reproduce._common import ALPHA, BoolGrid, Log, _num
from hdplan.sweeps.compare import markdown_head, markdown_row
from hdplan.world import ArrayWorld

#: The alpha sweep.
ALPHAS = (0.01, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 0.99)


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    """HD-I at one alpha: N, S, P, hits, status."""

    alpha: float
    N: int
    S: float
    P: float
    hits: int
    status: str


def alpha_sweep(
    occupancy: BoolGrid,
    start: Cell,
    goal: Cell,
    alphas: Sequence[float] = ALPHAS,
    *,
    log: Log | None = None,
) -> list[SweepPoint]:
    """HD-I's N, S, P at each alpha on a known grid.

    Planning on the array gives the same N, S and P as planning lazily on the world
    it was classified from (only checks and time differ).
    """
    out = []
    for a in alphas:
        r = plan(ArrayWorld(occupancy), start, goal, planner="hdi", alpha=float(a))
        out.append(SweepPoint(float(a), r.N, r.S, r.P, r.hits, r.status.value))
        if log is not None:
            log(f"  alpha={a:<5g} N={r.N} S={r.S:.0f} P={r.P:.1f} hits={r.hits}")
    return out


def sweep_markdown(sweeps: Mapping[str, Sequence[SweepPoint]]) -> str:
    """One row per alpha, N/S/P columns per map."""
    names = list(sweeps)
    alphas = [p.alpha for p in sweeps[names[0]]]
    head = [ALPHA] + [f"{n}: {m}" for n in names for m in ("N", "S", "P")]
    lines = markdown_head(head, left=0)
    for i, a in enumerate(alphas):
        cells = [f"{a:g}"]
        for n in names:
            p = sweeps[n][i]
            ok = p.status == "success"
            cells += [str(p.N), _num(p.S), _num(p.P) if ok else p.status]
        lines.append(markdown_row(cells))
    return "\n".join(lines) + "\n"


def plot_alpha_sweep(
    sweeps: Mapping[str, Sequence[SweepPoint]],
    out_path: str | os.PathLike[str],
    *,
    marks: Mapping[str, float] | None = None,
    shortest: Mapping[str, float] | None = None,
) -> Path:
    """N, S and P against alpha (log axes), one line per map, the paper's alphas marked.

    Args:
      sweeps: Map name -> its sweep.
      marks: Map name -> the paper's alpha for it (a dotted vertical line).
      shortest: Map name -> the shortest path length, P(A*) (a dashed line in the
        P panel).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 3.8), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    titles = {"N": "visited nodes N", "S": "moving distance S", "P": "path length P"}
    for ax, (metric, what) in zip(axes, titles.items(), strict=True):
        for i, (name, pts) in enumerate(sweeps.items()):
            c = colours[i % len(colours)]
            a = [p.alpha for p in pts]
            y = [getattr(p, metric) for p in pts]
            ax.plot(a, y, "o-", color=c, label=name, ms=4)
            if marks and name in marks:
                ax.axvline(marks[name], color=c, ls=":", lw=1)
            if metric == "P" and shortest and name in shortest:
                ax.axhline(shortest[name], color=c, ls="--", lw=1, label=f"P(A*), {name}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(ALPHA)
        ax.set_title(what)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="small")
    if shortest:
        axes[2].legend(fontsize="small")
    fig.suptitle(
        f"HD-I: q = {ALPHA}·m + h (dotted: the paper's {ALPHA}; dashed: the shortest path, A*)"
    )
    fig.tight_layout()
    out = Path(out_path)
    with atomic_output(out) as tmp:
        fig.savefig(tmp, format="png")
    return out
