"""Running a sweep: tasks on a Dask cluster or in this process, rows appended as they
arrive, reruns skipping what is done; and :func:`sweep`, the one call
(docs/sweeps.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
import stat
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hdplan import maps
from hdplan.errors import HdplanError, InvalidOption
from hdplan.files import check_output_file
from hdplan.sweeps.cluster import dask_client
from hdplan.sweeps.problems import SceneSettings, expand_targets, scenario_file
from hdplan.sweeps.rows import SweepFileError, _done_keys, read_rows
from hdplan.sweeps.summary import summarize, summary_paths, write_summary
from hdplan.sweeps.tasks import ProblemSource, Task, build_tasks, option_grid
from hdplan.sweeps.worker import run_task, task_row, versions

if TYPE_CHECKING:
    from distributed import Client


logger = logging.getLogger("hdplan.sweeps")


def check_output(out: Path, tasks: Sequence[Task]) -> None:
    """Refuse a results file that is one of the sweep's inputs."""
    inputs = {Path(t.target).resolve() for t in tasks}
    for t in tasks:
        if t.kind == "map":
            with contextlib.suppress(HdplanError):
                inputs.add(scenario_file(Path(t.target)).resolve())
    if out.resolve() in inputs:
        raise InvalidOption(f"--out {out} is one of the sweep's inputs; give a new .jsonl file")
    if maps.is_map_file(out) or out.suffix.lower() in (".xml", ".scen", ".3dscen"):
        raise InvalidOption(
            f"--out {out} looks like a map, scene or scenario file; give a .jsonl file"
        )


# ---------------------------------------------------------------------------------
# Running a sweep
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepReport:
    """What :func:`run_tasks` did.

    Attributes:
      out: The results file.
      total: Tasks of the sweep.
      skipped: Tasks already in the file (not run again).
      ran: Tasks run now (rows appended).
      redone: A damaged last line that was dropped and redone ("" if none).
      wall_time: Seconds from the first submission to the last row [s].
      workers: Workers the cluster had at the start (0: in this process).
    """

    out: Path
    total: int
    skipped: int
    ran: int
    redone: str
    wall_time: float
    workers: int


def run_tasks(
    tasks: Sequence[Task],
    out: str | os.PathLike[str],
    *,
    client: Client | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepReport:
    """Run the tasks not yet in ``out`` and append one JSON line per result.

    Rows are appended and flushed on the client as each result arrives
    (``distributed.as_completed``), so an interrupted sweep loses at most the runs
    in flight; run it again to do only what is missing. A task whose worker dies is
    rescheduled by Dask on another worker; its row is written once.

    Args:
      tasks: From :func:`build_tasks`.
      out: The JSON Lines results file (created, or extended).
      client: An existing ``distributed.Client`` to use (not closed here).
      scheduler: Address of a running Dask scheduler (``tcp://host:8786``).
      workers: Without client or scheduler: worker processes of a ``LocalCluster``
        (default: this machine's usable cores); 0 runs every task in this process,
        without Dask.
      batch: Runs per Dask task (default: sized by :func:`batch_size`).
      progress: Progress bar on stderr (default: when stderr is a terminal).
      on_row: Called with each row after it is written (tests; progress hooks).
    """

    path = Path(out)
    check_output(path, tasks)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _locked(path) as (f, created):
        read = read_rows(path)
        if read.dropped:
            logger.warning("%s: %s dropped; that run is redone", path, read.dropped)
        done = _done_keys(read.rows)
        todo: dict[str, Task] = {}
        for t in tasks:
            if t.key not in done:
                todo.setdefault(t.key, t)
        unique_total = len({t.key for t in tasks})
        skipped = unique_total - len(todo)
        show = sys.stderr.isatty() if progress is None else progress
        if path.stat().st_size != read.good_bytes:
            os.truncate(path, read.good_bytes)  # only our own damaged last line goes
        t0 = time.perf_counter()
        try:
            n_workers = _run_todo(
                list(todo.values()),
                f,
                client=client,
                scheduler=scheduler,
                workers=workers,
                batch=batch,
                on_row=on_row,
                bar_args={"total": unique_total, "initial": skipped, "disable": not show},
            )
        except BaseException:
            # A results file this call made and never wrote a row to (the cluster could
            # not be reached, say) goes: a failed sweep leaves no empty --out behind.
            f.flush()
            if created and os.fstat(f.fileno()).st_size == 0:
                with contextlib.suppress(OSError):
                    path.unlink()
            raise
    return SweepReport(
        path, unique_total, skipped, len(todo), read.dropped, time.perf_counter() - t0, n_workers
    )


#: The most worker processes a local cluster may have, per usable core.
WORKERS_PER_CORE = 4


def check_workers(workers: int | None) -> None:
    """Refuse a local cluster of more worker processes than this machine can run."""
    if workers is None or workers <= 0:
        return
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    most = WORKERS_PER_CORE * max(1, cores or 1)
    if workers > most:
        raise InvalidOption(
            f"--workers {workers} is more worker processes than this machine's {cores} "
            f"usable cores can run (at most {most}, {WORKERS_PER_CORE} a core); give "
            f"--workers {cores} or leave it out (one a core), or --scheduler for a cluster"
        )


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[Any]:
    """The results file open for appending, locked against a second sweep writing it."""
    import fcntl

    check_output_file(path, "--out")
    try:
        fd, created = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), True
    except FileExistsError:
        # Non-blocking, so that a FIFO swapped in after the check never blocks here.
        try:
            fd, created = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK), False
        except OSError as e:  # e.g. a FIFO without a reader (ENXIO)
            raise SweepFileError(
                f"--out {path} cannot be opened as a results file ({e.strerror}); "
                "give a new .jsonl file"
            ) from None
    os.set_blocking(fd, True)
    with os.fdopen(fd, "a", encoding="utf-8") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise SweepFileError(f"--out {path} is not a regular file; give a new .jsonl file")
        try:
            fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SweepFileError(
                f"{path} is being written by another sweep (it holds the file's lock); "
                "wait for it, or give another --out"
            ) from None
        yield f, created


def _run_todo(
    todo: Sequence[Task],
    f: Any,
    *,
    client: Client | None,
    scheduler: str | None,
    workers: int | None,
    batch: int | None,
    on_row: Callable[[dict[str, Any]], None] | None,
    bar_args: dict[str, Any],
) -> int:
    """Run the tasks, appending each row to f; the number of Dask workers (0: here)."""
    from tqdm.auto import tqdm

    n_workers = 0
    with tqdm(unit="run", desc="sweep", file=sys.stderr, smoothing=0.1, **bar_args) as bar:

        def write(row: dict[str, Any]) -> None:
            f.write(json.dumps(row, separators=(",", ":"), allow_nan=True) + "\n")
            f.flush()
            bar.update(1)
            if on_row is not None:
                on_row(row)

        if not todo:
            pass
        elif client is None and scheduler is None and workers == 0:
            for t in todo:
                write(run_task(t))
        else:
            with dask_client(client=client, scheduler=scheduler, workers=workers) as c:
                n_workers = len(c.scheduler_info().get("workers", {}))
                for row in _submit(c, todo, batch):
                    write(row)
    return n_workers


#: Batches are sized to take about this long on a worker [s] (at most 16 runs).
BATCH_SECONDS = 0.5
MAX_BATCH = 16
# A run faster than this [s] is batched as if it took this long (no division by ~0).
MIN_RUN_SECONDS = 1e-4


def batch_size(recent: Sequence[float]) -> int:
    """Runs per Dask task, from the planning times [s] of a target's recent runs.

    One Dask task costs a few milliseconds of scheduler, network and client time;
    batching amortises that over quick runs. A target with no finished run yet
    gets batches of 1, so that a slow one (seconds a run) is never held up behind
    others in a batch.
    """
    ts = [t for t in recent if t is not None and math.isfinite(t)]
    if not ts:
        return 1
    med = float(np.median(ts))
    return max(1, min(MAX_BATCH, int(BATCH_SECONDS / max(med, MIN_RUN_SECONDS))))


def run_batch(tasks: Sequence[Task]) -> list[dict[str, Any]]:
    """Run tasks one after the other on a worker; their rows, in order."""
    return [run_task(t) for t in tasks]


def _submit(client: Client, tasks: Sequence[Task], batch: int | None) -> Iterator[dict[str, Any]]:
    """Rows as batches complete; a batch Dask gives up on becomes "error" rows.

    Batches are submitted as others complete, two per worker in flight, each of one
    target's runs and sized by :func:`batch_size` (or ``batch``). Dask reruns a task
    whose worker died, and recomputes a finished result lost with its worker (up to
    ``distributed.scheduler.allowed-failures`` times, then ``KilledWorker``).
    Results are gathered in the background (``with_results``).
    """
    from collections import deque

    from distributed import as_completed

    queue = deque(tasks)
    recent: dict[str, list[float]] = {}
    by_key: dict[str, list[Task]] = {}
    pending: set[Any] = set()
    done = as_completed(with_results=True, raise_errors=False)

    def submit_more() -> None:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        while queue and len(pending) < 2 * workers:
            first = queue[0]
            n = batch or batch_size(recent.get(first.target_hash, [])[-20:])
            part: list[Task] = []
            while queue and len(part) < n and queue[0].target_hash == first.target_hash:
                part.append(queue.popleft())
            key = f"hdplan-sweep-{part[0].key}-{len(part)}"
            fut = client.submit(run_batch, tuple(part), key=key, pure=False)
            by_key[key] = part
            pending.add(fut)
            done.add(fut)

    submit_more()
    try:
        for fut, result in done:
            pending.discard(fut)
            if isinstance(result, BaseException):  # KilledWorker, cancelled...
                for t in by_key.pop(str(fut.key)):
                    row = task_row(t)
                    row.update(
                        status="error",
                        error=f"{type(result).__name__}: {result}",
                        time=None,
                        worker="",
                        versions=versions(),
                    )
                    yield row
            else:
                by_key.pop(str(fut.key), None)
                for row in result:
                    recent.setdefault(row["target_hash"], []).append(row.get("time"))
                    yield row
            fut.release()
            submit_more()
    finally:
        client.cancel(list(pending))


# ---------------------------------------------------------------------------------
# One call
# ---------------------------------------------------------------------------------


def _check_settings(
    resolution: int,
    margin: float,
    max_expansions: int | None,
    time_limit: float | None,
    scheduler: str | None,
    batch: int | None,
) -> None:
    """Every setting of a sweep checked before the first run (as ``hdplan plan`` does)."""
    from hdplan.api import _check_max_expansions, _check_time_limit
    from hdplan.jointgrid import check_resolution
    from hdplan.sweeps.cluster import check_scheduler

    try:
        check_resolution(resolution)
    except InvalidOption as e:
        raise InvalidOption(f"--{e}") from None
    if (
        isinstance(margin, bool)
        or not isinstance(margin, int | float)
        or not (math.isfinite(margin) and margin >= 0)
    ):
        raise InvalidOption(f"--margin must be a number >= 0 [m], got {margin!r}")
    try:
        _check_max_expansions(max_expansions)
    except InvalidOption:
        raise InvalidOption(
            f"--max-expansions must be an integer >= 1 (at most 2^62), got {max_expansions!r}"
        ) from None
    try:
        _check_time_limit(time_limit)
    except InvalidOption:
        raise InvalidOption(
            f"--time-limit must be a number of seconds > 0, got {time_limit!r}"
        ) from None
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise InvalidOption(f"--batch must be an integer >= 1, got {batch!r}")
    if scheduler is not None:
        check_scheduler(scheduler)


def sweep(
    targets: Sequence[str | os.PathLike[str]],
    *,
    out: str | os.PathLike[str],
    planners: Sequence[str] = ("bf", "astar", "hdi"),
    options: Mapping[str, Sequence[Any]] | None = None,
    scenarios: str | None = None,
    pairs: int = 0,
    seed: int = 0,
    min_distance: float = 0.0,
    min_hits: int = 0,
    keyframes: Sequence[str] = (),
    corner_cutting: bool = True,
    resolution: int = 7,
    joints: Sequence[str] | None = None,
    hold: str | None = None,
    margin: float = 0.0,
    eager: bool = False,
    max_expansions: int | None = None,
    time_limit: float | None = None,
    cache_dir: str | os.PathLike[str] | None = None,
    client: Client | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    summary: bool = True,
    log: Callable[[str], None] | None = None,
) -> SweepReport:
    """Run every (target, problem, planner, options) combination; rows go to ``out``.

    Args:
      targets: Map files, scene files, shipped scene names, globs.
      out: The JSON Lines results file; a rerun skips the rows already there.
      planners: Keys of :data:`hdplan.PLANNERS`, or OMPL planners of
        :data:`hdplan.planners.peers.PEER_NAMES` (scenes only; their option ``seed``).
      options: Option grid, e.g. ``{"alpha": [0.03, 0.1, 0.5]}`` (see :func:`option_grid`).
      scenarios: Maps: the Moving AI problems beside each map, ``all``, ``A:B``
        (buckets) or ``N`` (a seeded sample).
      pairs, seed, min_distance, min_hits: Seeded random collision-free start/goal
        pairs per target (:func:`random_pairs`).
      keyframes: Scenes: keyframe pairs ``START:GOAL`` (default ``start:goal`` when
        no other problem is given).
      corner_cutting, resolution, joints, hold, margin, eager, max_expansions,
        time_limit, cache_dir: As for ``hdplan plan``.
      client, scheduler, workers, batch: Where and how to run (:func:`run_tasks`).
      summary: Also write ``<out stem>.summary.md``/``.json``/``.png``.
      log: Messages for people (planners left out for a dimension...).

    Returns:
      What ran (:class:`SweepReport`).
    """
    check_output_file(out, "--out")
    if summary:
        for p in summary_paths(Path(out)).values():
            check_output_file(p, "--out's summary")
    check_workers(workers)
    grid = option_grid(list(planners), dict(options or {}))
    _check_settings(resolution, margin, max_expansions, time_limit, scheduler, batch)
    files = expand_targets([str(t) for t in targets])
    source = ProblemSource(
        scenarios=scenarios,
        pairs=pairs,
        seed=seed,
        min_distance=min_distance,
        min_hits=min_hits,
        keyframes=tuple(keyframes),
    )
    settings = SceneSettings(tuple(joints) if joints else None, hold, margin)
    tasks = build_tasks(
        files,
        source,
        grid,
        corner_cutting=corner_cutting,
        resolution=resolution,
        scene=settings,
        eager=eager,
        max_expansions=max_expansions,
        time_limit=time_limit,
        cache_dir=cache_dir,
        log=log,
    )
    report = run_tasks(
        tasks,
        out,
        client=client,
        scheduler=scheduler,
        workers=workers,
        batch=batch,
        progress=progress,
    )
    if summary:
        write_summary(out, summarize(read_rows(out).rows))
    return report
