"""The tests' own rules: test modules share code only through ``tests/support`` and the
fixtures of ``tests/conftest.py``.

- no module under ``tests/`` imports a test module (``test_*.py``), neither by an import
  statement (absolute or relative) nor in code handed to a subprocess as a string;
- no test builds a fake scenario with ``SimpleNamespace`` (``scenario_factory`` /
  ``tests.support.scenarios.make_scenario`` builds real ones).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from tests.support.paths import REPO

TESTS = REPO / "tests"
MODULES = sorted(TESTS.rglob("*.py"))
_IMPORT_IN_TEXT = re.compile(r"\b(?:from|import)\s+(tests(?:\.\w+)+)")
_SCENARIO_FIELDS = {"duration_s", "timestep_s", "control_rate_hz", "velocity_feedback"}


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(REPO).with_suffix("").parts)


def _is_test_module(name: str) -> bool:
    return name.rsplit(".", 1)[-1].startswith("test_")


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every module ``path`` imports, relative imports made absolute, and of
    every ``from tests... import`` / ``import tests...`` written in a string (subprocess code)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = _module_name(path).rsplit(".", 1)[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            # ``from tests.x import test_y`` imports the module test_y
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            found += [(node.lineno, m) for m in _IMPORT_IN_TEXT.findall(node.value)]
    return found


def test_the_rules_see_every_test_module() -> None:
    names = [_module_name(p) for p in MODULES]
    assert "tests.test_layout" in names and "tests.conftest" in names
    assert sum(_is_test_module(n) for n in names) > 50


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(TESTS)))
def test_no_module_imports_a_test_module(path: Path) -> None:
    wrong = [
        f"line {line}: {module}"
        for line, module in imported_modules(path)
        if module.startswith("tests.") and _is_test_module(module)
    ]
    assert not wrong, (
        f"{path.relative_to(REPO)} imports test modules ({'; '.join(wrong)}): move what is "
        "shared into tests/support or a fixture of tests/conftest.py"
    )


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(TESTS)))
def test_no_scenario_is_faked_with_a_namespace(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    mentions_fields = any(f'"{name}"' in text for name in _SCENARIO_FIELDS)
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "SimpleNamespace":
            keys = {k.arg for k in node.keywords}
            spread = None in keys and mentions_fields  # SimpleNamespace(**values)
            assert not (keys & _SCENARIO_FIELDS or spread), (
                f"{path.relative_to(REPO)}:{node.lineno}: a SimpleNamespace scenario; use the "
                "scenario_factory fixture or tests.support.scenarios.make_scenario"
            )
