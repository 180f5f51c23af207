"""How fast the CLI answers: a warm ``hdplan plan`` against ``import mujoco, numpy``.

    python scripts/bench_startup.py                 # 7 pairs, the default scene
    python scripts/bench_startup.py -n 11 -- plan --planner astar
    python scripts/bench_startup.py --cold          # also a first run (empty numba cache)

Each figure is a whole process, timed from outside: wall time, and CPU time (user +
system, from ``os.wait4``), which a loaded machine disturbs far less than the wall
time. The commands run in turn (CLI, baseline, CLI, baseline, ...) after one warm-up
each, so the kernels are in numba's disk cache and the ratio is taken pair by pair;
the medians are printed, with the load average before and after. ``cli, warm worker``
is the same command served by a worker this script starts (``hdplan worker start``,
:mod:`hdplan.worker`) and stops; its CPU time is the client's alone (the forked
command's CPU is the worker's). The children may
write Python's bytecode (``PYTHONDONTWRITEBYTECODE`` is dropped), as an install has
it. A third reference,
``numba floor``, is the least a process that loads one cached numba kernel costs
(``import mujoco, numpy, numba`` and one call of a trivial ``cache=True`` function),
for reading the CLI's ratio against what numba itself takes; ``numba floor, hdplan's
set-up`` is the same after :func:`hdplan.kernels.cache.install` (which spares numba's
first load the import of ``scipy.linalg``), the least hdplan's own use of numba costs.

``--cold`` then runs the command once with an empty ``NUMBA_CACHE_DIR`` (every kernel
it uses compiled): its wall and CPU time, and the seconds numba spent compiling.
Issue 28's target: the warm CLI within 2.5x the baseline; the first run within 10 s of
compilation (docs/design.md section 12, "The compiled twins").
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

BASELINE = "import mujoco, numpy"
FLOOR = """
import mujoco, numpy, numba
@numba.njit(cache=True)
def one(x):
    return x + 1
one(1)
"""
# The same, with numba set up as hdplan sets it up (hdplan.kernels.cache.install: its
# cache locators, and SciPy's BLAS table loaded without scipy.linalg, 0.15-0.4 s).
SET_UP = "from hdplan.kernels import cache\ncache.install()\n"
HDPLAN_FLOOR = FLOOR.replace("numba\n", "numba\n" + SET_UP, 1)


def timed(argv: Sequence[str], env: dict[str, str], cwd: str) -> tuple[float, float, int]:
    """(wall s, CPU s of the process and its children, exit status) of one run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        list(argv), env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_utime + usage.ru_stime, proc.returncode


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("-n", "--pairs", type=int, default=7, help="counted runs of each (default 7)")
    p.add_argument("--cold", action="store_true", help="also a first run, empty numba cache")
    p.add_argument("command", nargs="*", default=["plan"], help="hdplan's arguments (plan)")
    args = p.parse_args()
    cwd = tempfile.mkdtemp(prefix="hdplan-bench-startup-")  # outputs, if any, land here
    env = {**os.environ, "HDPLAN_CACHE": os.environ.get("HDPLAN_CACHE", cwd + "/cache")}
    # As an installed package runs: Python's bytecode cached (pip compiles it at
    # install; without it each run compiles hdplan's sources again, ~0.2 s here).
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    cli = [sys.executable, "-m", "hdplan", *args.command]
    # The CLI in its own process (a user's worker, if any, is not used), and served by
    # a warm worker started here (hdplan worker start; docs/guide.md, "A warm worker").
    worker_env = {**env, "HDPLAN_WORKER_DIR": cwd + "/worker"}
    env["HDPLAN_WORKER"] = "0"
    started = subprocess.run(
        [sys.executable, "-m", "hdplan", "worker", "start", "--idle-timeout", "10"],
        env=worker_env, cwd=cwd, capture_output=True, text=True, check=False,
    )  # fmt: skip
    if started.returncode != 0:
        print(f"the worker did not start: {started.stderr.strip()}", file=sys.stderr)
        return 1
    try:
        return _measure(args, cli, env, worker_env, cwd)
    finally:
        subprocess.run([sys.executable, "-m", "hdplan", "worker", "stop"], env=worker_env,
                       cwd=cwd, capture_output=True, check=False)  # fmt: skip


def _measure(
    args: argparse.Namespace,
    cli: list[str],
    env: dict[str, str],
    worker_env: dict[str, str],
    cwd: str,
) -> int:
    runs = {
        "cli": cli,
        "cli, warm worker": cli,
        "baseline": [sys.executable, "-c", BASELINE],
        "numba floor": [sys.executable, str(Path(cwd) / "numba_floor.py")],
        "numba floor, hdplan's set-up": [sys.executable, str(Path(cwd) / "hdplan_floor.py")],
    }
    (Path(cwd) / "numba_floor.py").write_text(FLOOR)  # a file: numba caches its kernel
    (Path(cwd) / "hdplan_floor.py").write_text(HDPLAN_FLOOR)
    print(f"hdplan {' '.join(args.command)} vs python -c {BASELINE!r}; load {load()}")
    envs = {name: worker_env if "worker" in name else env for name in runs}
    for name, argv in runs.items():  # warm-up: kernels compiled or loaded once, files cached
        timed(argv, envs[name], cwd)
    got: dict[str, list[tuple[float, float]]] = {k: [] for k in runs}
    for _ in range(args.pairs):
        for name, argv in runs.items():
            wall, cpu, rc = timed(argv, envs[name], cwd)
            if rc not in (0, 1):  # 1: no path, still a full run
                print(f"{name} failed (exit {rc}): {' '.join(argv)}", file=sys.stderr)
                return 1
            got[name].append((wall, cpu))
    print(f"{args.pairs} runs each, in turn; medians; load after {load()}")
    base = got["baseline"]
    for name, rows in got.items():
        wall = statistics.median(r[0] for r in rows)
        cpu = statistics.median(r[1] for r in rows)
        rw = statistics.median(a[0] / b[0] for a, b in zip(rows, base, strict=True))
        rc = statistics.median(a[1] / b[1] for a, b in zip(rows, base, strict=True))
        print(f"  {name:28s} wall {wall:6.3f} s  cpu {cpu:6.3f} s   "
              f"ratio to baseline: wall {rw:5.2f}x  cpu {rc:5.2f}x")  # fmt: skip
    if args.cold:
        with tempfile.TemporaryDirectory(prefix="hdplan-numba-") as numba_dir:
            cold_env = {**env, "NUMBA_CACHE_DIR": numba_dir}
            child = (
                "import sys, time\nfrom hdplan.cli import main\nfrom hdplan.kernels.cache "
                "import startup_clock\nwith startup_clock() as c:\n    rc = main(sys.argv[1:])\n"
                "print(f'numba {c.seconds:.1f} s', file=sys.stderr)\nsys.exit(rc)\n"
            )
            t0 = time.perf_counter()
            proc = subprocess.Popen(
                [sys.executable, "-c", child, *args.command], env=cold_env, cwd=cwd,
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            )  # fmt: skip
            _, status, usage = os.wait4(proc.pid, 0)
            wall = time.perf_counter() - t0
            assert proc.stderr is not None
            said = [line for line in proc.stderr.read().splitlines() if line.strip()]
            print(f"first run (empty numba cache, {Path(numba_dir).name}): wall {wall:.1f} s, "
                  f"cpu {usage.ru_utime + usage.ru_stime:.1f} s, exit "
                  f"{os.waitstatus_to_exitcode(status)}; load {load()}")  # fmt: skip
            for line in said:
                print(f"  {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
