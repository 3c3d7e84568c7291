"""Fixtures shared by every test folder.

- ``scenario_factory``: real ``Scenario`` objects built in code (``tests.support.scenarios``),
  never ``SimpleNamespace`` fakes;
- ``local_client``: ``local_client(workers)``, a context manager giving the client of a Dask
  LocalCluster on 127.0.0.1 (``tests.support.dask_cluster``);
- ``user_error``: the CLI's contract for a user's mistake, checked in one place: exit status
  2, one ``odin-sim: error: ...`` line on stderr, no traceback, nothing on stdout, no output.

Test modules share code only through ``tests/support`` and these fixtures, never by
importing another test module (``tests/test_layout.py`` checks it).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

# The modules behind the fixtures are imported when a fixture is first used, not when pytest
# starts: a test that checks what a fresh import loads must not see them loaded already.


@pytest.fixture(scope="session")
def scenario_factory() -> Callable[..., object]:
    """``scenario_factory(**fields)``: a Scenario with the test defaults, ``fields`` replaced."""
    from tests.support.scenarios import make_scenario

    return make_scenario


@pytest.fixture(scope="session")
def local_client():
    """``with local_client(workers) as client:`` a Dask cluster on 127.0.0.1, closed after."""
    from tests.support.dask_cluster import local_client

    return local_client


@pytest.fixture
def user_error(capsys) -> Callable[..., str]:
    """``user_error(argv, out)``: run ``odin-sim argv`` and assert the user-error contract
    (status 2, one ``odin-sim: error:`` line without a traceback on stderr, nothing on
    stdout, no ``out`` made); return that line. ``out`` may be None (no output path)."""
    from odin_sim.runs import cli

    def check(argv: list[str], out: Path | None = None) -> str:
        status = cli.main(argv)
        captured = capsys.readouterr()
        assert status == 2, (status, captured.err)
        lines = captured.err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("odin-sim: error: "), captured.err
        assert "Traceback" not in captured.err
        assert captured.out == ""
        assert out is None or not out.exists(), f"{out} was written"
        return lines[0]

    return check
