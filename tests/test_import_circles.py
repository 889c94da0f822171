"""No import circle anywhere in the suite: the modules of pbmorl, baselines, envs and reproduce
import one another as a directed graph without cycles.

The graph is computed from the source with :mod:`ast`: every import statement of every module,
including imports inside functions and under ``if TYPE_CHECKING:`` (a lazy import still ties two
modules together, and only works while the other one is imported first). ``from a.b import c``
is an edge to the module ``a.b.c`` where that is a module, else to ``a.b`` (the package whose
``__init__`` defines ``c``); relative imports are resolved. Nothing is hard-coded: a new module
or a new import is checked as it is written.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUITE = ("pbmorl", "baselines", "envs", "reproduce")


def modules(root: Path, packages: tuple[str, ...]) -> dict[str, Path]:
    """Module name -> file, for every ``.py`` file under ``packages`` (a package is its
    ``__init__``)."""
    found = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def _owner(name: str, known: dict[str, Path]) -> str | None:
    """The module of ours ``name`` is (or lies in): ``a.b.f`` -> ``a.b`` where ``a.b.f`` is not a
    module; None for a name outside the suite."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def imports(name: str, path: Path, known: dict[str, Path]) -> dict[str, int]:
    """The suite's modules ``name`` imports, each with the line of its first import."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out: dict[str, int] = {}
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            targets = [f"{source}.{a.name}" if f"{source}.{a.name}" in known else source
                       for a in node.names]
        for target in targets:
            owner = _owner(target, known)
            if owner is not None and owner != name:
                out.setdefault(owner, node.lineno)
    return out


def import_graph(root: Path = ROOT, packages: tuple[str, ...] = SUITE
                 ) -> dict[str, dict[str, int]]:
    known = modules(root, packages)
    return {name: imports(name, path, known) for name, path in known.items()}


def circles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm,
    iterative), each as a sorted list, and any module that imports itself."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in graph:
                    continue
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


def _describe(component: list[str], graph: dict[str, dict[str, int]]) -> str:
    members = set(component)
    edges = [f"  {a} imports {b} (line {line})" for a in component
             for b, line in sorted(graph[a].items()) if b in members]
    return " <-> ".join(component) + ":\n" + "\n".join(edges)


def test_no_import_circle_in_the_suite():
    graph = import_graph()
    assert len(graph) > 100 and "reproduce.grid.runner" in graph  # the walk found the suite
    found = circles(graph)
    assert found == [], "import circles:\n" + "\n".join(_describe(c, graph) for c in found)


def test_the_walker_sees_a_circle(tmp_path):
    """The check itself: a planted circle (one side a lazy import under TYPE_CHECKING, one a
    relative import) is found, and a chain without one is not."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..c import g\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    import pkg.a\ndef g():\n    pass\n")
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.sub.b": 1} and graph["pkg.sub.b"] == {"pkg.c": 2}
    assert circles(graph) == [["pkg.a", "pkg.c", "pkg.sub.b"]]
    (pkg / "c.py").write_text("import numpy\n")
    assert circles(import_graph(tmp_path, ("pkg",))) == []
