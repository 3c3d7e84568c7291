"""Imports inside functions are only the heavy optional dependencies (common.optional_imports).

Every module of the package is read as a syntax tree (not imported): an ``import`` inside a
function must name a module of ``HEAVY_IMPORTS``, or an odin_sim module that imports one at its
top (directly or through other odin_sim modules' top-level imports). Anything else belongs at
the top of the module: a function-local import that dodges an import cycle is a defect.
"""

from __future__ import annotations

import ast

from odin_sim.common.optional_imports import HEAVY_IMPORTS, is_heavy
from tests.support.paths import REPO

PACKAGE_DIRS = ("common", "assets", "hydro", "control", "runs", "envs")
"""The top-level folders installed as ``odin_sim.<folder>`` (pyproject.toml's package-dir)."""


def _modules() -> dict[str, ast.Module]:
    found = {}
    for folder in PACKAGE_DIRS:
        for path in sorted((REPO / folder).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(("odin_sim", *parts))] = ast.parse(path.read_text(), str(path))
    return found


MODULES = _modules()


def _targets(node: ast.Import | ast.ImportFrom) -> list[str]:
    """The modules an import statement loads (``from a import b``: ``a.b`` if it is a module)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
    return subs or [base]


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _top_level_imports(tree: ast.Module) -> list[str]:
    """Imports run when the module is imported: not in functions, not under TYPE_CHECKING."""
    found: list[str] = []

    def visit(statements: list[ast.stmt]) -> None:
        for node in statements:
            if isinstance(node, ast.Import | ast.ImportFrom):
                found.extend(_targets(node))
            elif isinstance(node, ast.If) and not _is_type_checking(node):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                for block in (node.body, node.orelse, node.finalbody):
                    visit(block)
                for handler in node.handlers:
                    visit(handler.body)
            elif isinstance(node, ast.ClassDef | ast.With):
                visit(node.body)

    visit(tree.body)
    return found


def _function_local_imports(tree: ast.Module) -> list[tuple[int, str]]:
    found = []
    for function in ast.walk(tree):
        if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
            for node in ast.walk(function):
                if isinstance(node, ast.Import | ast.ImportFrom):
                    found.extend((node.lineno, target) for target in _targets(node))
    return found


def heavy_modules(names: tuple[str, ...] = HEAVY_IMPORTS) -> set[str]:
    """The odin_sim modules whose import loads one of ``names`` (a fixed point)."""

    def listed(target: str) -> bool:
        return is_heavy(target) and any(target == n or target.startswith(f"{n}.") for n in names)

    imports = {name: _top_level_imports(tree) for name, tree in MODULES.items()}
    heavy = {name for name, targets in imports.items() if any(map(listed, targets))}
    while True:
        more = {n for n, targets in imports.items() if n not in heavy and heavy & set(targets)}
        if not more:
            return heavy
        heavy |= more


def test_function_local_imports_are_only_heavy_optional_dependencies() -> None:
    heavy = heavy_modules()
    offending = [
        f"{name}:{line}: import of {target}"
        for name, tree in MODULES.items()
        for line, target in _function_local_imports(tree)
        if not is_heavy(target) and target not in heavy
    ]
    assert not offending, "function-local imports of light modules:\n" + "\n".join(offending)


def test_every_listed_heavy_dependency_is_deferred_somewhere() -> None:
    """The list holds what the code defers, no more: each entry is imported inside a function,
    itself or through an odin_sim module that imports it at its top."""
    local = {target for tree in MODULES.values() for _, target in _function_local_imports(tree)}
    unused = [
        name
        for name in HEAVY_IMPORTS
        if not any(t == name or t.startswith(f"{name}.") for t in local)
        and not local & heavy_modules((name,))
    ]
    assert not unused, f"HEAVY_IMPORTS names modules nothing defers: {unused}"


def test_the_scan_sees_the_package() -> None:
    assert {"odin_sim.runs.cli", "odin_sim.common.frames", "odin_sim.hydro.simulator"} <= set(
        MODULES
    )
    assert "odin_sim.runs.outputs.recording" in heavy_modules()  # imports rerun at its top
    assert "odin_sim.runs.comparison" not in heavy_modules()  # a worker's import: no rerun
