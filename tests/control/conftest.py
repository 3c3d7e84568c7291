"""The plug-in tests load controllers from files into this process's controller table
(``control.registry``); each test module leaves the table as it found it, so that a later
module (``odin-sim list`` in ``tests/runs/cli``) sees only the installed controllers."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from odin_sim.control import registry


@pytest.fixture(autouse=True, scope="module")
def _restore_the_controller_table() -> Iterator[None]:
    loaded = dict(registry._LOADED)
    yield
    registry._LOADED.clear()
    registry._LOADED.update(loaded)
