"""Imports run one way (server -> console -> hardware -> solver) and form no circle.

The graph is read from the source with ``ast``, so the test needs no import of the packages:
an edge A -> B for every ``import B`` / ``from B import x`` in A (x itself when it is a
submodule), plus B's parent packages outside A's own package, since importing B runs them.
Module-level imports must form no cycle; and adding the function-level imports must not
create one either, so no function-level import exists only to hide a circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("solver", "hardware", "console", "server", "migrations")
# Which of our packages each package may import (itself included).
MAY_IMPORT = {
    "solver": {"solver"},
    "hardware": {"hardware", "solver"},
    "console": {"console", "hardware", "solver"},
    "server": {"server", "console", "hardware", "solver", "migrations"},
    "migrations": {"migrations"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            found[_module_name(path)] = path
    return found


SOURCES = _sources()


def _targets(node: ast.Import | ast.ImportFrom, importer: str, is_package: bool) -> list[str]:
    """Our modules that executing ``node`` in module ``importer`` imports."""
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    else:
        if node.level:  # relative: resolve against the importer's package
            base = importer.split(".")
            base = base if is_package else base[:-1]
            base = base[: len(base) - (node.level - 1)]
            module = ".".join([*base, node.module] if node.module else base)
        else:
            module = node.module or ""
        submodules = [f"{module}.{alias.name}" for alias in node.names]
        # `from pkg import submodule` inside pkg needs only the submodule: pkg is already
        # being initialised; a name defined by pkg's __init__ is a real edge to it
        own = importer if is_package else importer.rpartition(".")[0]
        inside = own == module or own.startswith(module + ".")
        only_submodules = all(name in SOURCES for name in submodules)
        names = submodules if inside and only_submodules else [module, *submodules]
    own_package = importer if is_package else importer.rpartition(".")[0]
    targets = []
    for name in names:
        if name not in SOURCES:
            continue
        parts = name.split(".")
        for depth in range(1, len(parts) + 1):
            prefix = ".".join(parts[:depth])
            inside_own = own_package == prefix or own_package.startswith(prefix + ".")
            if prefix in SOURCES and (depth == len(parts) or not inside_own):
                targets.append(prefix)
    return [t for t in targets if t != importer]


def _graph(include_function_level: bool) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {name: set() for name in SOURCES}
    for name, path in SOURCES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        is_package = path.name == "__init__.py"
        nested = {
            id(sub)
            for node in ast.walk(tree)
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
            for sub in ast.walk(node)
            if isinstance(sub, ast.Import | ast.ImportFrom)
        }
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                if id(node) in nested and not include_function_level:
                    continue
                graph[name].update(_targets(node, name, is_package))
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in graph[node]:
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


@pytest.mark.parametrize("package", PACKAGES)
def test_each_package_imports_only_the_layers_below_it(package: str) -> None:
    graph = _graph(include_function_level=True)
    wrong = sorted(
        f"{importer} imports {target}"
        for importer, targets in graph.items()
        if importer.split(".")[0] == package
        for target in targets
        if target.split(".")[0] not in MAY_IMPORT[package]
    )
    assert wrong == []


def test_module_level_imports_form_no_circle() -> None:
    assert _cycles(_graph(include_function_level=False)) == []


def test_no_function_level_import_hides_a_circle() -> None:
    assert _cycles(_graph(include_function_level=True)) == []


def _unresolved() -> list[str]:
    """Imports of our packages' modules that exist nowhere (moved or misspelt)."""
    missing = []
    for name, path in SOURCES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and not node.level:
                modules = [node.module or ""]
            elif isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            else:
                continue
            for module in modules:
                if module.split(".")[0] in PACKAGES and module not in SOURCES:
                    missing.append(f"{name} imports {module}")
    return sorted(missing)


def test_every_import_of_our_packages_names_a_module_that_exists() -> None:
    """Also function-level ones, which no other test may reach."""
    assert _unresolved() == []


def test_the_checker_sees_a_circle_and_a_wrong_direction() -> None:
    """The checks above can fail: a made-up graph with a circle and an upward import."""
    graph = {"solver.a": {"solver.b"}, "solver.b": {"solver.a"}, "solver.c": set()}
    assert _cycles(graph) == [["solver.a", "solver.b"]]
    node = ast.parse("from server.api import app").body[0]
    assert "server.api" in _targets(node, "solver.jobs", is_package=False)
    from_init = ast.parse("from solver.ocp import solve, BACKENDS").body[0]
    assert "solver.ocp" in _targets(from_init, "solver.ocp.casadi_stage", is_package=False)
