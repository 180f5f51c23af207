"""No import cycle among the modules of src/hdplan: the dependency graph is a tree of layers.

The graph is read from the source with ``ast``, not by importing: every ``import``
and ``from ... import`` of a module, at the top or inside a function, relative
imports resolved against the module's package. ``from pkg import name`` depends on
``pkg.name`` when that is a module, else on ``pkg`` itself. Two kinds of import do
not count, because neither runs a module's code in the order a cycle would need:

- imports under ``if TYPE_CHECKING:``, which never run (annotations only);
- the implicit import of a package's ``__init__`` before its submodule, from inside
  that package (Python has already started importing the package when a sibling
  imports a sibling).

From outside, importing ``a.b.c`` runs ``a.b``'s ``__init__`` first, and that counts:
``hdplan.kernels.grid`` importing ``hdplan.planners.base`` ran the planners' package,
which imported ``kernels.grid`` back (a fresh ``import hdplan.kernels.grid`` failed).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator, Mapping
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"


def module_files(root: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Every module of a package: dotted name -> (file, whether it is a package)."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts.pop()
        out[".".join(parts)] = (path, is_package)
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in (
            "TYPE_CHECKING",
            "typing.TYPE_CHECKING",
        ):
            for part in node.body:
                skip.update(id(n) for n in ast.walk(part))
    return skip


def _imported(
    module: str, is_package: bool, node: ast.Import | ast.ImportFrom, modules: Mapping[str, object]
) -> Iterator[str]:
    """The dotted names an import statement depends on (modules or packages)."""
    if isinstance(node, ast.Import):
        yield from (alias.name for alias in node.names)
        return
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        prefix = ".".join([*base, *([node.module] if node.module else [])])
    else:
        prefix = node.module or ""
    for alias in node.names:
        # ``from pkg import name``: the submodule if there is one, else pkg itself.
        sub = f"{prefix}.{alias.name}"
        yield sub if sub in modules else prefix


def _packages_entered(
    module: str, is_package: bool, name: str, modules: Mapping[str, tuple[Path, bool]]
) -> Iterator[str]:
    """The packages whose ``__init__`` importing name runs first, seen from module: name's
    enclosing packages that module is not inside (nor is)."""
    own = module if is_package else module.rpartition(".")[0]
    parent = name.rpartition(".")[0]
    while parent:
        inside = own == parent or own.startswith(parent + ".")
        if not inside and modules.get(parent, (None, False))[1]:
            yield parent
        parent = parent.rpartition(".")[0]


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """module -> the package's modules it imports (at run time)."""
    modules = module_files(root, package)
    graph: dict[str, set[str]] = {}
    for module, (path, is_package) in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        skip = _type_checking_nodes(tree)
        deps: set[str] = set()
        for node in ast.walk(tree):
            if not isinstance(node, ast.Import | ast.ImportFrom) or id(node) in skip:
                continue
            for name in _imported(module, is_package, node, modules):
                while name and name not in modules:  # ``import a.b.c`` of a non-module
                    name = name.rpartition(".")[0]
                if name and name != module:
                    deps.add(name)
                deps.update(_packages_entered(module, is_package, name, modules))
        graph[module] = deps
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """One cycle through each strongly connected component of more than one module
    (or a module importing itself), as [a, b, ..., a]."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm; the package is small
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph.get(v, ()):
                components.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_in(graph, comp) for comp in components]


def _cycle_in(graph: Mapping[str, set[str]], comp: set[str]) -> list[str]:
    """A shortest cycle through the component's first module (breadth first)."""
    start = min(comp)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v] & comp):
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [start, *reversed(path[:-1]), start] if v != start else [start, start]
                if w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle in component {comp}")  # unreachable


def test_no_import_cycle_in_hdplan() -> None:
    graph = import_graph(SRC, "hdplan")
    # The reader sees the package: known edges are there (else the test could not fail).
    assert "hdplan.jointgrid" in graph["hdplan.mujoco.scene"]
    assert "hdplan.mujoco.world" in graph["hdplan.mujoco.scene"]  # Scene.world
    assert "hdplan.batching" in graph["hdplan.mujoco.certify"]
    assert "hdplan.render.replay" in graph["hdplan.render.motion"]
    found = cycles(graph)
    assert not found, "import cycles: " + "; ".join(" -> ".join(c) for c in found)


def _write_package(root: Path, files: Mapping[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_reader_finds_cycles_through_relative_and_function_local_imports(
    tmp_path: Path,
) -> None:
    _write_package(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "from .sub import b\n",
            "pkg/sub/__init__.py": "",
            "pkg/sub/b.py": "def f():\n    from ..c import thing\n",
            "pkg/c.py": "import pkg.a\nfrom typing import TYPE_CHECKING\n",
            "pkg/d.py": (
                "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import e\n"
            ),
            "pkg/e.py": "from pkg.d import x\n",
        },
    )
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg.a"] == {"pkg.sub", "pkg.sub.b"}  # entering pkg.sub runs its __init__
    assert graph["pkg.sub.b"] == {"pkg.c"}  # (pkg's own __init__ is already running)
    assert graph["pkg.c"] == {"pkg.a"}
    assert graph["pkg.d"] == set()  # type-only
    assert cycles(graph) == [["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]]


def test_reader_finds_a_cycle_through_another_packages_init(tmp_path: Path) -> None:
    """The shape of the cycle hdplan had: a kernel module imports the planners' base
    module, whose package's __init__ imports a planner, which imports the kernel."""
    _write_package(
        tmp_path,
        {
            "q/__init__.py": "",
            "q/kernels/__init__.py": "",
            "q/kernels/grid.py": "from q.planners.base import Budget\n",
            "q/planners/__init__.py": "from q.planners import astar\n",
            "q/planners/base.py": "",
            "q/planners/astar.py": "from q.kernels import grid\nfrom q.planners.base import B\n",
        },
    )
    graph = import_graph(tmp_path, "q")
    assert graph["q.kernels.grid"] == {"q.planners", "q.planners.base"}
    assert graph["q.planners.astar"] == {"q.kernels", "q.kernels.grid", "q.planners.base"}
    assert cycles(graph) == [["q.kernels.grid", "q.planners", "q.planners.astar", "q.kernels.grid"]]


@pytest.mark.parametrize(
    ("graph", "want"),
    [
        ({"a": {"b"}, "b": {"c"}, "c": set()}, []),
        ({"a": {"a"}}, [["a", "a"]]),
        ({"a": {"b"}, "b": {"a", "c"}, "c": {"d"}, "d": {"c"}}, [["c", "d", "c"], ["a", "b", "a"]]),
    ],
)
def test_cycles_names_each_cycle(graph: dict[str, set[str]], want: list[list[str]]) -> None:
    assert sorted(cycles(graph)) == sorted(want)
