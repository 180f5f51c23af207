"""List, sample and score mutmut's mutants of the planning core (see README.md here).

  python tests/mutation/mutants.py sample --seed 9 --n 450   # names, one per line
  python tests/mutation/mutants.py fresh --seed 9 --n 450    # the "no tests" ones, anew
  python tests/mutation/mutants.py recheck --seed 9 --n 450  # the survivors against the kill tests
  python tests/mutation/mutants.py report --seed 9 --n 450   # markdown table per module

Reads mutmut's own result files (mutants/**/*.py.meta) after ``mutmut run`` has
generated the mutants; run from the repository root.

``fresh``: mutmut runs a mutant only against the tests that called its function
after the package was imported, so a function that runs only at import (the
registry's ``register``, the options' ``option``), or only on the Python loops the
selection's tests leave to the compiled kernels, is "no tests". ``fresh`` runs each
such sampled mutant in a new process, ``MUTANT_UNDER_TEST`` set before the import,
against its module's tests (:data:`FRESH_TESTS`; ``tests/test_speed_identity.py``
drives the Python twins), with a CPU limit; the exit codes go to
``mutants/fresh.json`` and ``report`` counts them.

``recheck``: the sampled mutants that survived (or had no tests, also after
``fresh``) run the same way against the tests written to kill survivors
(:data:`KILL_TESTS`, ``tests/test_mutation_kills*.py``), which mutmut's own mapping of
tests to functions has not seen yet; the exit codes go to ``mutants/recheck.json``,
and ``report`` counts a mutant they kill as killed.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import resource
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from mutmut.stats import status_by_exit_code

MUTANTS = Path("mutants")
FRESH = MUTANTS / "fresh.json"
RECHECK = MUTANTS / "recheck.json"
#: The tests written against surviving mutants (fast; ``recheck`` runs them all).
KILL_TESTS = sorted(str(p) for p in Path("tests").glob("test_mutation_kills*.py"))
#: CPU seconds a fresh run may take before it counts as a timeout (as mutmut's own limit).
FRESH_CPU_S = 240
#: The tests a fresh run of a module's mutant runs (pytest -x), fastest first;
#: tests/test_planners.py before tests/test_speed_identity.py, which compares
#: ``startup_time`` too and so needs the kernels loaded in its process already.
FRESH_TESTS = {
    "grid.py": ["tests/test_grid.py", "tests/test_grid_properties.py",
                "tests/test_metrics_reference.py", "tests/test_planners.py",
                "tests/test_speed_identity.py"],
    "tree.py": ["tests/test_tree.py", "tests/test_planners.py", "tests/test_speed_identity.py"],
    "sensing.py": ["tests/test_sensing.py", "tests/test_planners.py",
                   "tests/test_speed_identity.py"],
    "world.py": ["tests/test_world.py", "tests/test_mutation_kills.py"],
    "mujoco/bound.py": ["tests/test_certified.py"],
}  # fmt: skip
#: Everything else (the planners): these.
FRESH_PLANNER_TESTS = ["tests/test_planner_registry.py", "tests/test_core_edges.py",
                       "tests/test_mutation_kills.py", "tests/test_planners.py",
                       "tests/test_speed_identity.py"]  # fmt: skip


def all_results() -> dict[str, int | None]:
    """Every mutant's name and exit code (None: not run yet)."""
    out: dict[str, int | None] = {}
    for meta in sorted(MUTANTS.glob("src/**/*.py.meta")):
        out.update(json.loads(meta.read_text())["exit_code_by_key"])
    if not out:
        raise SystemExit("no mutants found under mutants/: run `mutmut run` once first")
    return out


def sample(seed: int, n: int) -> list[str]:
    """A seeded random sample of n mutant names (all of them if n >= their number)."""
    names = sorted(all_results())
    if n >= len(names):
        return names
    return sorted(random.Random(seed).sample(names, n))


def module_of(name: str) -> str:
    """'hdplan.planners.hdi.x_plan_hdi__mutmut_3' -> 'planners/hdi.py' (a package's
    own functions: 'planners/__init__.py')."""
    dotted = name.split(".x")[0]
    path = "/".join(dotted.split(".")[1:])
    return f"{path}/__init__.py" if Path("src/hdplan", path).is_dir() else f"{path}.py"


def _run_mutant(name: str, tests: list[str]) -> int:
    """mutmut's exit code for one mutant run in a new process against ``tests``."""
    env = {**os.environ, "MUTANT_UNDER_TEST": name, "PYTHONPATH": str(MUTANTS / "src")}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_CPU, (FRESH_CPU_S, FRESH_CPU_S))

    run = subprocess.run(cmd, env=env, preexec_fn=limit, capture_output=True, check=False)
    # pytest: 0 passed (survived), 1 failed (killed); killed by the CPU limit: timeout
    # (2: a collection error, 4: conftest.py failed to import; either way the mutant
    # broke an import: killed)
    return {-24: -24, 152: -24, 2: 1, 4: 1}.get(run.returncode, run.returncode)


def _run_all(todo: list[str], path: Path, tests_of: Callable[[str], list[str]]) -> None:
    """Run each of ``todo`` not yet in ``path`` (a JSON of exit codes), saving as it goes."""
    done = json.loads(path.read_text()) if path.exists() else {}
    for name in todo:
        if name in done:
            continue
        done[name] = code = _run_mutant(name, tests_of(name))
        path.write_text(json.dumps(done, indent=1))
        print(f"{status_by_exit_code.get(code, code)} {name}", flush=True)


def fresh(seed: int, n: int) -> None:
    """Run the sample's "no tests" mutants anew, one process each (see the module doc)."""
    results = all_results()
    todo = [x for x in sample(seed, n) if status_by_exit_code[results[x]] == "no tests"]
    _run_all(todo, FRESH, lambda name: FRESH_TESTS.get(module_of(name), FRESH_PLANNER_TESTS))


def recheck(seed: int, n: int) -> None:
    """Run the sample's survivors against the kill tests, one process each."""
    results = _merged(all_results(), FRESH)
    todo = [x for x in sample(seed, n) if status_by_exit_code[results[x]] in _ALIVE]
    _run_all(todo, RECHECK, lambda _name: KILL_TESTS)


_ALIVE = ("survived", "no tests")


def _merged(results: dict[str, int | None], path: Path) -> dict[str, int | None]:
    """``results`` with the exit codes of ``path`` in place of the mutants still alive."""
    if path.exists():
        for name, code in json.loads(path.read_text()).items():
            if status_by_exit_code[results.get(name)] in _ALIVE:
                results[name] = code
    return results


def report(seed: int, n: int) -> str:
    results = _merged(_merged(all_results(), FRESH), RECHECK)
    names = sample(seed, n)
    counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for name in names:
        counts[module_of(name)][status_by_exit_code[results[name]]] += 1
    total: collections.Counter[str] = collections.Counter()
    lines = [
        f"Sample: {len(names)} of {len(results)} mutants (seed {seed}).",
        "",
        "| module | mutants | killed | timeout | crashed | survived | no tests | other "
        "| killed % |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for module in sorted(counts):
        c = counts[module]
        total.update(c)
        lines.append(_row(module, c))
    lines.append(_row("**all**", total))
    survivors = [x for x in names if status_by_exit_code[results[x]] in ("survived", "no tests")]
    lines += ["", "Surviving (or untested) mutants:", ""] + [f"- `{x}`" for x in survivors]
    return "\n".join(lines)


def _row(module: str, c: collections.Counter[str]) -> str:
    # a timeout or a crash of the tests' process (segfault) detects the mutant too
    n = sum(c.values())
    killed, timeout, crashed = c["killed"], c["timeout"], c["segfault"]
    other = n - killed - timeout - crashed - c["survived"] - c["no tests"]
    score = 100.0 * (killed + timeout + crashed) / n if n else 0.0
    return (
        f"| {module} | {n} | {killed} | {timeout} | {crashed} | {c['survived']} "
        f"| {c['no tests']} | {other} | {score:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["sample", "fresh", "recheck", "report"])
    parser.add_argument("--seed", type=int, default=9)
    parser.add_argument("--n", type=int, default=450)
    args = parser.parse_args()
    if args.what == "sample":
        print("\n".join(sample(args.seed, args.n)))
    elif args.what == "fresh":
        fresh(args.seed, args.n)
    elif args.what == "recheck":
        recheck(args.seed, args.n)
    else:
        print(report(args.seed, args.n))


if __name__ == "__main__":
    main()
