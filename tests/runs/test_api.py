"""The Python API, ``odin_sim.runs``: lazy names that stay functions, and the commands'
library functions called directly."""

from __future__ import annotations

import importlib
import json
import pkgutil
import subprocess
import sys

import pytest

import odin_sim.runs as api
from odin_sim.common.optional_imports import HEAVY_IMPORTS


def test_importing_the_api_loads_no_simulation_and_no_heavy_dependency() -> None:
    code = (
        "import sys, odin_sim.runs as r; "
        "print(sorted(m for m in sys.modules if m in sys.argv[1:] "
        "or m.startswith(tuple(a + '.' for a in sys.argv[1:]))))"
    )
    names = [*HEAVY_IMPORTS, "mujoco", "odin_sim.runs.loop", "odin_sim.runs.comparison"]
    done = subprocess.run(
        [sys.executable, "-c", code, *names], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == "[]"


def test_every_exported_name_resolves_and_no_submodule_shadows_one() -> None:
    submodules = {m.name for m in pkgutil.iter_modules(api.__path__)}
    assert not submodules & set(api.EXPORTS), "a subpackage would replace the function"
    for name in submodules:
        importlib.import_module(f"odin_sim.runs.{name}")
    for name in api.__all__:
        assert getattr(api, name) is not None
    assert callable(api.compare) and api.compare.__module__ == "odin_sim.runs.comparison"
    assert api.sweep_campaign.__module__ == "odin_sim.runs.sweep.api"
    assert api.tune_gains.__module__ == "odin_sim.runs.tune.api"
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        api.nothing  # noqa: B018


def test_record_run_writes_the_recording_and_the_metrics(tmp_path) -> None:
    short = ["duration_s=3", "current.window.start_s=1", "current.window.end_s=2.5",
             "current.window.ramp_s=0.2"]  # fmt: skip
    done = api.record_run("paper-constant", "smc", tmp_path / "out", overrides=short)
    assert [p.name for p in done.written] == ["smc.rrd", "metrics.json"]
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["runs"]["smc"] == json.loads(json.dumps(done.outcomes["smc"].metrics))
    assert done.scenario.duration_s == 3.0


def test_the_library_refuses_like_the_cli(tmp_path) -> None:
    with pytest.raises(api.UserError, match="--jobs: expected an integer >= 1, got 0"):
        api.compare("station-keeping", ["smc"], tmp_path, jobs=0)
    with pytest.raises(ValueError, match="overrides"):
        api.compare(api.load_scenario("station-keeping"), ["smc"], tmp_path, overrides=["x=1"])
    with pytest.raises(api.UserError, match="--record"):
        api.sweep_campaign("paper-monte-carlo", tmp_path, record="worst=many")
    assert list(tmp_path.iterdir()) == []
