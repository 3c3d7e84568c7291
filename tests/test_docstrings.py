"""The documented API's docstrings are complete numpydoc: every public function, method and
class that the API reference renders (``docs/api/*.md``) has a ``Parameters`` section naming
each parameter and a ``Returns`` (or ``Yields``) section when it returns something
(``tools/docstring_coverage.py --api``), with no exception.
"""

from __future__ import annotations

import ast

import pytest

from tests.support.paths import REPO
from tools import docstring_coverage as coverage


def test_documented_api_has_parameters_and_returns() -> None:
    """Every rendered public definition has the sections it needs.

    If this fails, write the sections the message names (numpydoc, with units in SI on every
    physical quantity); ``python tools/docstring_coverage.py --api --missing`` lists them.
    """
    found = coverage.api_definitions(REPO)
    lacking = [f"{d.file}:{d.line} {d.name}: no {', '.join(d.missing)}" for d in found if d.missing]
    assert not lacking, "documented API without its numpydoc sections:\n  " + "\n  ".join(lacking)


def test_every_api_block_is_counted() -> None:
    """Each ``::: module`` block of ``docs/api`` resolves to a file with definitions to check,
    and each listed member is one of them (``api_definitions`` raises otherwise)."""
    blocks = coverage.api_blocks(REPO / "docs" / "api")
    assert blocks, "no ::: block found under docs/api"
    files = {
        coverage.module_file(module, REPO).relative_to(REPO).as_posix() for module, _ in blocks
    }
    counted = {d.file for d in coverage.api_definitions(REPO)}
    assert files == counted


DOC = """Summary.

Parameters
----------
position_m, speed_mps : float
    Position [m] and speed [m/s].

Returns
-------
float
    Time [s].
"""
NO_RETURNS = DOC.split("Returns")[0]
BOTH = ["position_m", "speed_mps"]


@pytest.mark.parametrize(
    ("doc", "params", "returns", "missing"),
    [
        (DOC, BOTH, True, ()),
        (DOC, [*BOTH, "mass_kg"], True, ("Parameters (mass_kg)",)),
        (NO_RETURNS, BOTH, True, ("Returns",)),
        (NO_RETURNS, BOTH, False, ()),
        ("Summary.", BOTH, False, ("Parameters",)),
        ("Summary.", [], False, ()),
        (None, [], False, ("docstring",)),
    ],
    ids=[
        "complete",
        "unnamed-parameter",
        "no-returns",
        "returns-none",
        "no-parameters",
        "nothing-needed",
        "no-docstring",
    ],
)
def test_check_finds_what_a_docstring_lacks(doc, params, returns, missing) -> None:
    """The check itself: a parameter the section does not name, a missing section, a function
    of no parameters that returns ``None`` (nothing needed)."""
    assert coverage._check(doc, params, returns) == missing


@pytest.mark.parametrize(
    ("source", "returns"),
    [
        ("def f() -> None: pass", False),
        ("def f() -> NoReturn: raise SystemExit", False),
        ("def f() -> typing.Never: raise SystemExit", False),
        ("def f() -> int: return 1", True),
        ("def f() -> Iterator[int]: yield 1", True),
        ("def f():\n    return 1", True),
        ("def f():\n    yield 1", True),
        ("def f():\n    return", False),
        ("def f():\n    def g():\n        return 1\n    g()", False),
    ],
)
def test_what_returns_something(source: str, returns: bool) -> None:
    """A Returns section is asked of a function that gives a value back: by its annotation,
    or, without one, by a ``return`` of a value or a ``yield`` of its own body."""
    node = ast.parse(source).body[0]
    assert coverage._returns(node) is returns
