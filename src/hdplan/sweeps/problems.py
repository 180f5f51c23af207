"""A sweep's targets and their start/goal problems: files, shipped scene names and
globs to files; Moving AI scenarios, seeded random pairs and keyframes
(docs/sweeps.md).
"""

from __future__ import annotations

import dataclasses
import glob
import hashlib
import os
import re
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hdplan import maps
from hdplan.errors import InvalidOption, InvalidProblem
from hdplan.grid import Cell, distance, segment_step
from hdplan.mujoco import units
from hdplan.numtext import parse_int
from hdplan.targets import _scenario_file, resolve, scene_name

if TYPE_CHECKING:
    from hdplan.mujoco.scene import Scene


# ---------------------------------------------------------------------------------
# Targets
# ---------------------------------------------------------------------------------


def expand_targets(specs: Sequence[str]) -> list[Path]:
    """Map and scene files from paths, shipped scene names and globs, in order, once each.

    Raises:
      InvalidProblem: No target given, or a glob that matches nothing.
      SceneError: A name that is neither a file nor a shipped scene.
    """
    if not specs:
        raise InvalidProblem("no target given: name maps, scenes or globs (e.g. maps/*.png)")
    out: list[Path] = []
    for spec in specs:
        if glob.has_magic(spec) and not Path(spec).exists():
            found = sorted(Path(p) for p in glob.glob(os.path.expanduser(spec), recursive=True))
            files = [p for p in found if p.is_file()]
            if not files:
                raise InvalidProblem(f"the glob {spec!r} matches no file")
            out += files
        else:
            out.append(resolve(spec))
    seen: set[Path] = set()
    unique = []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            unique.append(r)
    return unique


def family_of(path: Path) -> str:
    """A target's family: its file stem less trailing digits and separators.

    ``random-0042.png`` and ``random-0043.png`` are family ``random``; a stem that is
    only digits keeps its folder's name. A scene's family is its short name
    (:func:`hdplan.targets.scene_name`: ``models/arm6/scene.xml`` is ``arm6``, not
    the default scene's ``scene``).
    """
    if path.suffix.lower() == ".xml":
        return scene_name(path)
    stem = re.sub(r"([-_.]*\d+)+$", "", path.stem)
    return stem or path.parent.name or path.stem


def file_hash(path: Path) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@dataclasses.dataclass(frozen=True)
class SceneSettings:
    """What rebuilds a scene on a worker: its planning joints, hold keyframe, margin."""

    joints: tuple[str, ...] | None = None
    hold: str | None = None
    margin: float = 0.0


# ---------------------------------------------------------------------------------
# Problems
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepProblem:
    """One start/goal problem of a target.

    Attributes:
      id: Names it within its target: ``scen:17``, ``pair:s3:12``, ``key:start:goal``.
      start, goal: Cells.
      info: What made it (the scenario's bucket and optimal length, the seed...).
    """

    id: str
    start: Cell
    goal: Cell
    info: Mapping[str, Any] = dataclasses.field(default_factory=dict)


def scenario_file(map_path: Path) -> Path:
    """The Moving AI scenario file beside a map (``<map>.scen`` or ``<map>.3dscen``)."""
    return _scenario_file(map_path)


def parse_scenarios(spec: str) -> tuple[str, Any]:
    """``all``, ``A:B`` (buckets A to B, both included) or ``N`` (a seeded sample of N).

    Returns:
      ("all", None), ("buckets", (A, B)) or ("sample", N).
    """
    s = spec.strip()
    if s == "all":
        return ("all", None)
    try:
        if ":" in s:
            a, b = (parse_int(v) for v in s.split(":"))
            if a < 0 or b < a:
                raise ValueError
            return ("buckets", (a, b))
        n = parse_int(s)
        if n < 1:
            raise ValueError
        return ("sample", n)
    except ValueError:
        raise InvalidOption(
            f"--scenarios {spec!r}: give 'all', a bucket range 'A:B' (0 <= A <= B), "
            "or a sample size N >= 1"
        ) from None


def scenario_problems(map_path: Path, spec: str, *, seed: int = 0) -> list[SweepProblem]:
    """The problems of the scenario file beside a map: all, a bucket range, or a sample.

    Args:
      map_path: The map; its ``.scen``/``.3dscen`` lies beside it.
      spec: See :func:`parse_scenarios`. A sample is drawn without replacement with
        ``numpy.random.default_rng(seed)`` and kept in file order.
    """
    how, arg = parse_scenarios(spec)
    scen = scenario_file(map_path)
    problems = maps.load_scenarios(scen)
    index = list(range(len(problems)))
    if how == "buckets":
        a, b = arg
        index = [i for i in index if a <= problems[i].bucket <= b]
        if not index:
            buckets = sorted({p.bucket for p in problems})
            raise InvalidOption(
                f"--scenarios {spec}: {scen.name} has no problem in buckets {a} to {b} "
                f"(its buckets: {buckets[0]} to {buckets[-1]})"
            )
    elif how == "sample":
        rng = np.random.default_rng(seed)
        k = min(int(arg), len(index))
        index = sorted(int(i) for i in rng.choice(len(index), size=k, replace=False))
    return [
        SweepProblem(
            f"scen:{i}",
            problems[i].start,
            problems[i].goal,
            {"scenario": i, "bucket": problems[i].bucket, "optimal": problems[i].optimal},
        )
        for i in index
    ]


def segment_hits(
    is_obs: Callable[[npt.NDArray[np.intp]], npt.NDArray[np.bool_]], start: Cell, goal: Cell
) -> int:
    """How often the digital segment from start to goal enters Obs.

    The segment is the one HD-I and Class1 move along toward the goal
    (:func:`hdplan.grid.segment_step`); a problem with at least one entry makes a
    sensor-based planner hit an obstacle at least once.
    """
    cells = [start]
    c = start
    while c != goal:
        c = segment_step(c, goal)
        cells.append(c)
    obs = is_obs(np.asarray(cells, dtype=np.intp))
    return int(np.count_nonzero(obs[1:] & ~obs[:-1]))


# random_pairs draws and checks this many candidate pairs at a time (one batched
# collision check each); the seed fixes the order, so results do not depend on it.
PAIR_BATCH = 256


def random_pairs(
    shape: tuple[int, ...],
    is_obs: Callable[[npt.NDArray[np.intp]], npt.NDArray[np.bool_]],
    n: int,
    *,
    seed: int,
    min_distance: float = 0.0,
    min_hits: int = 0,
    component: npt.NDArray[np.int32] | None = None,
    max_tries: int = 200_000,
) -> list[SweepProblem]:
    """Seeded random collision-free start/goal pairs.

    Candidates are drawn uniformly over the grid from ``numpy.random.default_rng(seed)``
    (so a seed gives the same pairs on the same target); a pair is kept when both
    cells are Free, their distance is at least ``min_distance`` [cells], the
    straight segment between them enters Obs at least ``min_hits`` times
    (:func:`segment_hits`), and, where ``component`` labels the Free cells, both lie
    in the same connected region.

    Raises:
      InvalidProblem: Fewer than n pairs found in ``max_tries`` candidates.
    """
    if n < 1:
        raise InvalidOption(f"--pairs must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    hi = np.asarray(shape, dtype=np.int64)
    out: list[SweepProblem] = []
    tries = 0
    while len(out) < n and tries < max_tries:
        batch = PAIR_BATCH
        tries += batch
        cand = rng.integers(0, hi, size=(batch, 2, len(shape)))
        obs = is_obs(cand.reshape(-1, len(shape)).astype(np.intp)).reshape(batch, 2)
        for (s_arr, g_arr), (so, go) in zip(cand, obs, strict=True):
            if so or go or len(out) >= n:
                continue
            s = tuple(int(v) for v in s_arr)
            g = tuple(int(v) for v in g_arr)
            if s == g or distance(s, g) < min_distance:
                continue
            if component is not None and component[s] != component[g]:
                continue
            hits = segment_hits(is_obs, s, g) if min_hits > 0 else 0
            if hits < min_hits:
                continue
            out.append(SweepProblem(f"pair:s{seed}:{len(out)}", s, g, {"seed": seed}))
    if len(out) < n:
        raise InvalidProblem(
            f"found only {len(out)} of {n} random pairs in {tries} candidates "
            f"(min distance {min_distance:g}, min hits {min_hits}); lower them"
        )
    return out


def keyframe_problems(scene: Scene, resolution: int, pairs: Sequence[str]) -> list[SweepProblem]:
    """Problems from keyframe pairs ``"start:goal"`` of a scene."""
    out = []
    for spec in pairs:
        a, sep, b = spec.partition(":")
        if not sep or not a or not b:
            raise InvalidOption(f"--keyframes {spec!r}: give START:GOAL keyframe names")
        grid = scene.grid(resolution)
        q_start = units.parse_config(scene, a, what="start")
        q_goal = units.parse_config(scene, b, what="goal")
        s = scene.free_cell(q_start, grid, what="start")
        g = scene.free_cell(q_goal, grid, what="goal")
        scene.check_one_cell(q_start, q_goal, grid)  # raises if their motion collides
        out.append(SweepProblem(f"key:{a}:{b}", s, g, {"keyframes": [a, b]}))
    return out
