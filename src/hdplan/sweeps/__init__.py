"""Sweeps: every combination of targets, problems, planners and options, on Dask.

Not to be confused with :mod:`hdplan.reproduce.sweep`, HD-I's alpha swept on one
problem. A sweep here is a benchmark set: Moving AI scenario files, seeded random
start/goal pairs or keyframes on many maps and scenes, each planned by every chosen
planner with every combination of its options.

The pieces, in the order a sweep uses them:

- :func:`expand_targets`: files, shipped scene names and globs to files;
- :func:`scenario_problems`, :func:`random_pairs`, :func:`keyframe_problems`: the
  start/goal problems of one target (each a :class:`SweepProblem`);
- :func:`option_grid`: a planner's option combinations from a grid such as
  ``{"alpha": [0.03, 0.1]}`` (an option goes to the planners whose registry entry
  has it, so planners added to :data:`hdplan.PLANNERS` later take part unchanged);
- :func:`build_tasks`: all of it as :class:`Task` s, each with a key (sha256 of the
  target's content, the problem, the planner and its options);
- :func:`run_tasks`: the tasks on a Dask cluster (or in this process), each result
  appended to a JSON Lines file and flushed as it arrives; tasks whose key is
  already in the file are skipped, so a rerun of an interrupted sweep runs only
  what is missing;
- :func:`read_rows`: the results file back, with a clear error for a damaged one.

A task runs on a worker in :func:`run_task`: each worker process loads a map or
scene once (a cache keyed by the target's content hash) and builds a fresh world
for each run; eager scene grids go through the disk cache of
:class:`hdplan.MujocoWorld`.

The modules, each importing only those above it:

- :mod:`~hdplan.sweeps.rows`: the results file (its rows' format, :func:`read_rows`);
- :mod:`~hdplan.sweeps.problems`: targets and their problems;
- :mod:`~hdplan.sweeps.tasks`: option grids, row labels and :class:`Task` s;
- :mod:`~hdplan.sweeps.worker`: one run on a worker (:func:`run_task`);
- :mod:`~hdplan.sweeps.runner`: :func:`run_tasks` and the one call :func:`sweep`;
- :mod:`~hdplan.sweeps.summary`, :mod:`~hdplan.sweeps.compare`,
  :mod:`~hdplan.sweeps.relations`, :mod:`~hdplan.sweeps.cluster`: the summary
  tables and plots, the comparison tables, the paper's relations, the Dask cluster.

This package imports none of :mod:`hdplan.reproduce` (which imports it). Its public
names are importable from ``hdplan.sweeps`` itself.
"""

from __future__ import annotations

from hdplan.sweeps.problems import (
    PAIR_BATCH,
    SceneSettings,
    SweepProblem,
    expand_targets,
    family_of,
    file_hash,
    keyframe_problems,
    parse_scenarios,
    random_pairs,
    scenario_file,
    scenario_problems,
    segment_hits,
)
from hdplan.sweeps.rows import ROW_FORMAT, RUN_FIELDS, RowsRead, SweepFileError, read_rows
from hdplan.sweeps.runner import (
    BATCH_SECONDS,
    MAX_BATCH,
    MIN_RUN_SECONDS,
    WORKERS_PER_CORE,
    SweepReport,
    batch_size,
    check_output,
    check_workers,
    run_batch,
    run_tasks,
    sweep,
)
from hdplan.sweeps.tasks import (
    ProblemSource,
    Task,
    build_tasks,
    is_peer,
    label_of,
    option_grid,
)
from hdplan.sweeps.worker import run_task, task_row, versions

__all__ = [
    "BATCH_SECONDS",
    "MAX_BATCH",
    "MIN_RUN_SECONDS",
    "PAIR_BATCH",
    "ROW_FORMAT",
    "RUN_FIELDS",
    "WORKERS_PER_CORE",
    "ProblemSource",
    "RowsRead",
    "SceneSettings",
    "SweepFileError",
    "SweepProblem",
    "SweepReport",
    "Task",
    "batch_size",
    "build_tasks",
    "check_output",
    "check_workers",
    "expand_targets",
    "family_of",
    "file_hash",
    "is_peer",
    "keyframe_problems",
    "label_of",
    "option_grid",
    "parse_scenarios",
    "random_pairs",
    "read_rows",
    "run_batch",
    "run_task",
    "run_tasks",
    "scenario_file",
    "scenario_problems",
    "segment_hits",
    "sweep",
    "task_row",
    "versions",
]
