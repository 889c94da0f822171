"""The layers import only downward: reproduce → (pbmorl's method, baselines) → pbmorl.core → envs.

Every import statement of every module is read with :mod:`ast` (including imports inside
functions), so a lazy import cannot cross a boundary unnoticed.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _imports(path: Path) -> set[str]:
    """The absolute module names ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    package = parts[:-1]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.add(name)
            out.update(f"{name}.{a.name}" for a in node.names)
    return out


def _crossings(package: str, allowed: tuple[str, ...], ours: tuple[str, ...]) -> list[str]:
    bad = []
    for path in _modules(package):
        for name in sorted(_imports(path)):
            top = name.split(".")[0]
            if top in ours and not any(name == a or name.startswith(a + ".") for a in allowed):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    return bad


OURS = ("pbmorl", "baselines", "envs", "reproduce", "tests")


@pytest.mark.parametrize("package, allowed", [
    ("envs", ("envs",)),
    ("pbmorl/core", ("pbmorl.core", "envs")),
    ("baselines", ("baselines", "pbmorl.core", "envs")),
])
def test_layer_imports_only_downward(package: str, allowed: tuple[str, ...]) -> None:
    assert _crossings(package, allowed, OURS) == []


BELOW = ("pbmorl", "baselines", "envs")


@pytest.mark.parametrize("room, allowed", [
    ("reproduce/grid", ("reproduce.grid", *BELOW)),
    ("reproduce/report", ("reproduce.report", "reproduce.grid", *BELOW)),
    ("reproduce/runs", ("reproduce.runs", "reproduce.report", "reproduce.grid", *BELOW)),
    ("reproduce/go2", ("reproduce.go2", "reproduce.runs", "reproduce.report", "reproduce.grid",
                       *BELOW)),
    ("reproduce/bench", ("reproduce.bench", "reproduce.grid", *BELOW)),
])
def test_reproduce_rooms_import_only_what_their_init_says(room: str, allowed: tuple[str, ...]
                                                          ) -> None:
    """Inside reproduce/, each room imports only the rooms its ``__init__`` docstring names
    (the entry and command modules on top import any of them)."""
    assert _crossings(room, allowed, OURS) == []
    doc = ast.get_docstring(ast.parse((ROOT / room / "__init__.py").read_text()))
    assert doc is not None and len(doc.splitlines()) == 2  # what lives there; what it may import
    named = [a for a in allowed if a.startswith("reproduce.") and a != room.replace("/", ".")]
    assert all(a in doc.splitlines()[1] for a in named)


def test_the_walker_sees_a_crossing() -> None:
    """The check itself: a module of PBMORL's method does import the method (not only the core)."""
    found = _imports(ROOT / "pbmorl" / "algorithm.py")
    assert "pbmorl.translate" in found or any(n.startswith("pbmorl.translate") for n in found)
    assert _crossings("pbmorl", ("pbmorl.core", "envs"), OURS) != []
