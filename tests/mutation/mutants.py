"""List, sample and score mutmut's mutants of the planning core (see README.md here).

  python tests/mutation/mutants.py sample --seed 9 --n 450   # names, one per line
  python tests/mutation/mutants.py report --seed 9 --n 450   # markdown table per module

Reads mutmut's own result files (mutants/**/*.py.meta) after ``mutmut run`` has
generated the mutants; run from the repository root.
"""

from __future__ import annotations

import argparse
import collections
import json
import random
from pathlib import Path

from mutmut.stats import status_by_exit_code

MUTANTS = Path("mutants")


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
    """'hdplan.planners.hdi.x_plan_hdi__mutmut_3' -> 'planners/hdi.py'."""
    dotted = name.split(".x")[0]
    return "/".join(dotted.split(".")[1:]) + ".py"


def report(seed: int, n: int) -> str:
    results = all_results()
    names = sample(seed, n)
    counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for name in names:
        counts[module_of(name)][status_by_exit_code[results[name]]] += 1
    total: collections.Counter[str] = collections.Counter()
    lines = [
        f"Sample: {len(names)} of {len(results)} mutants (seed {seed}).",
        "",
        "| module | mutants | killed | timeout | survived | no tests | other | killed % |",
        "|---|---|---|---|---|---|---|---|",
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
    n = sum(c.values())
    killed, timeout = c["killed"], c["timeout"]
    other = n - killed - timeout - c["survived"] - c["no tests"]
    score = 100.0 * (killed + timeout) / n if n else 0.0
    return (
        f"| {module} | {n} | {killed} | {timeout} | {c['survived']} | {c['no tests']} "
        f"| {other} | {score:.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=["sample", "report"])
    parser.add_argument("--seed", type=int, default=9)
    parser.add_argument("--n", type=int, default=450)
    args = parser.parse_args()
    if args.what == "sample":
        print("\n".join(sample(args.seed, args.n)))
    else:
        print(report(args.seed, args.n))


if __name__ == "__main__":
    main()
