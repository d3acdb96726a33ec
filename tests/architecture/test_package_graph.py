"""The top-level packages of ecodrive form a DAG in the order that docs/architecture.md writes down.

Every ``import`` statement in ``src/ecodrive`` (module level and inside functions alike) is parsed; an import of a
package in a higher layer, or a cycle between packages, fails with the file and line that made it.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "src" / "ecodrive"
ARCHITECTURE_DOC = ROOT / "docs" / "architecture.md"

LAYERS: tuple[tuple[str, ...], ...] = (
    ("ecodrive", "units", "errors", "atomic", "provenance", "defaults"),
    ("vehicle",),
    ("scenario",),
    ("route",),
    ("optimize",),
    ("control",),
    ("cases",),
    ("report",),
    ("sim",),
    ("experiments",),
    ("cli", "__main__"),
)
"""Lowest first: a package may import from layers below its own, and inside its layer from the packages listed
before it."""


def _component(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "ecodrive":
        return None
    return parts[1] if len(parts) > 1 else "ecodrive"


def _source_component(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    if len(rel.parts) == 1:
        return "ecodrive" if rel.name == "__init__.py" else rel.stem
    return rel.parts[0]


def _imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module))
            if node.module == "ecodrive":  # from ecodrive import X: X may be a package
                found += [
                    (node.lineno, f"ecodrive.{alias.name}")
                    for alias in node.names
                    if (PACKAGE / alias.name).is_dir() or (PACKAGE / f"{alias.name}.py").is_file()
                ]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            raise AssertionError(f"{path}:{node.lineno}: relative import (ecodrive uses absolute imports)")
    return found


def _rank() -> dict[str, int]:
    return {name: i for i, layer in enumerate(LAYERS) for name in layer}


def package_graph() -> dict[tuple[str, str], list[str]]:
    """(importer, imported) -> the places (file:line) where the importer imports the other package."""
    edges: dict[tuple[str, str], list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        src = _source_component(path)
        for line, module in _imports(path):
            dst = _component(module)
            if dst is None or dst == src:
                continue
            if module == "ecodrive" and src != "ecodrive":
                dst = "ecodrive"
            edges.setdefault((src, dst), []).append(f"{path.relative_to(ROOT)}:{line}")
    return edges


def test_every_package_has_a_layer() -> None:
    rank = _rank()
    components = {_source_component(p) for p in PACKAGE.rglob("*.py")}
    unplaced = sorted(c for c in components if c not in rank)
    assert not unplaced, f"packages without a layer in LAYERS and docs/architecture.md: {unplaced}"


def test_imports_follow_the_layers() -> None:
    rank = _rank()
    wrong = []
    for (src, dst), where in sorted(package_graph().items()):
        if dst not in rank:
            wrong.append(f"{src} -> {dst}: unknown package ({where[0]})")
        elif rank[dst] > rank[src]:
            wrong.append(f"{src} -> {dst} goes up the layers ({', '.join(where)})")
        elif rank[dst] == rank[src]:
            layer = LAYERS[rank[src]]
            if layer.index(dst) > layer.index(src):
                wrong.append(f"{src} -> {dst} goes up its layer's order ({', '.join(where)})")
    assert not wrong, "imports against the documented order:\n" + "\n".join(wrong)


def find_cycle(edges: Iterable[tuple[str, str]]) -> list[str] | None:
    """A cycle of the directed graph given by its edges (as a closed path), or ``None``."""
    graph: dict[str, set[str]] = {}
    for src, dst in edges:
        graph.setdefault(src, set()).add(dst)
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if state.get(nxt) is None:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if state.get(node) is None:
            found = visit(node)
            if found:
                return found
    return None


def test_package_graph_has_no_cycle() -> None:
    cycle = find_cycle(package_graph())
    assert cycle is None, "package cycle: " + " -> ".join(cycle or [])


def test_architecture_doc_lists_the_same_layers() -> None:
    """docs/architecture.md's layer table names the same packages in the same order as ``LAYERS``."""
    text = ARCHITECTURE_DOC.read_text()
    rows = re.findall(r"^\|\s*(\d+)\s*\|\s*([^|]+)\|", text, flags=re.M)
    assert rows, "docs/architecture.md has no layer table"
    documented = [tuple(n.strip().strip("`") for n in names.split(",")) for _, names in rows]
    assert documented == [tuple(layer) for layer in LAYERS]


def test_the_checker_finds_cycles_and_relative_imports(tmp_path: Path) -> None:
    """The checker itself: a made-up cycle is found, a DAG passes, a relative import is refused."""
    assert find_cycle([("a", "b"), ("b", "c"), ("c", "a")]) == ["a", "b", "c", "a"]
    assert find_cycle([("a", "b"), ("b", "c"), ("a", "c")]) is None
    with pytest.raises(AssertionError, match="relative import"):
        tmp = tmp_path / "probe.py"
        tmp.write_text("from . import x\n")
        _imports(tmp)
