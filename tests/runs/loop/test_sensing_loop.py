"""Sensing in the closed loop: ideal mode is today's loop, realistic runs are reproducible.

- ideal mode reproduces the committed results bit for bit (docs/results metrics);
- the same seed gives the same realistic run bit for bit, another seed another run;
- the interpreted reference loop (``run(..., compiled=False)``, the stage through
  ``interpreted(measure)``) equals the compiled one;
- the stage's kernels load from numba's on-disk cache in a new process;
- the sensed paper scenarios differ from the paper's only by ``[sensing]``;
- metrics keep the truth: the error figures come from ``eta``, and the estimation errors
  compare the estimate with the truth.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from odin_sim.runs.config.scenario import SCENARIO_DIR, load_scenario
from odin_sim.runs.loop.closed_loop import run
from odin_sim.runs.metrics.run_metrics import compute_metrics
from tests.support.paths import REPO

ROOT = REPO
RESULTS = ROOT / "docs" / "results"
SHORT = ["duration_s=3", "current.window.start_s=1", "current.window.end_s=2"]


def test_ideal_mode_reproduces_the_committed_results_bit_for_bit() -> None:
    committed = json.loads((RESULTS / "paper-constant-water" / "metrics.json").read_text())
    scenario = load_scenario("paper-constant", ["sensing.mode=ideal"])
    metrics = json.loads(json.dumps(compute_metrics(run(scenario, "smc").signals,
                                                    scenario.metrics)))  # fmt: skip
    expected = committed["runs"]["smc"]
    assert {k: metrics[k] for k in expected} == expected
    assert metrics["estimation_error_rms_m"] == 0.0


def _sensed(controller: str, *overrides: str, compiled: bool = True):
    scenario = load_scenario("station-keeping", [*SHORT, "sensing.mode=realistic", *overrides])
    return run(scenario, controller, compiled=compiled).signals


def test_the_same_seed_gives_the_same_run_bit_for_bit() -> None:
    a, b = _sensed("stsmc"), _sensed("stsmc")
    for name in ("eta", "nu", "eta_measured", "nu_measured", "thrust"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = _sensed("stsmc", "seed=2")
    assert not np.array_equal(a.eta_measured, c.eta_measured)
    assert not np.array_equal(a.eta_measured, a.eta)  # the controller saw an estimate


def test_the_interpreted_reference_loop_equals_the_compiled_one() -> None:
    overrides = (
        "duration_s=1",
        "current.window.start_s=0.2",
        "current.window.end_s=0.8",
        "current.window.ramp_s=0.1",
    )
    scenario = load_scenario("station-keeping", [*overrides, "sensing.mode=realistic"])
    compiled = run(scenario, "region_stsmc").signals
    reference = run(scenario, "region_stsmc", compiled=False).signals
    for name in ("eta", "nu", "eta_measured", "nu_measured", "thrust", "wrench_command"):
        np.testing.assert_allclose(getattr(reference, name), getattr(compiled, name),
                                   rtol=0, atol=1e-9, err_msg=name)  # fmt: skip


def test_the_stage_loads_from_the_on_disk_cache_in_a_new_process() -> None:
    code = (
        "from odin_sim.runs.loop.closed_loop import run, closed_loop_chunk as c\n"
        "from odin_sim.runs.config.scenario import load_scenario\n"
        "from odin_sim.hydro.sensing.stage import sensed_measure as m\n"
        f"s = load_scenario('station-keeping', {[*SHORT, 'sensing.mode=realistic']!r})\n"
        "run(s, 'smc')\n"
        "print(sum(c.stats.cache_hits.values()), sum(c.stats.cache_misses.values()),\n"
        "      sum(m.stats.cache_misses.values()))\n"
    )
    _sensed("smc")  # compiles into the cache here if it is fresh; the new process must not
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=600).stdout  # fmt: skip
    hits, misses, stage_misses = (int(v) for v in out.split()[-3:])
    assert hits >= 1 and misses == 0 and stage_misses == 0, out


@pytest.mark.parametrize("name", ["paper-constant", "paper-sine-noise"])
def test_sensed_paper_scenarios_are_the_paper_ones_plus_sensing(name: str) -> None:
    paper = tomllib.loads((SCENARIO_DIR / f"{name}.toml").read_text())
    sensed = tomllib.loads((SCENARIO_DIR / f"{name}-sensed.toml").read_text())
    assert sensed.pop("sensing") == {"mode": "realistic"}
    sensed.pop("description"), paper.pop("description")
    assert sensed == paper
    assert load_scenario(f"{name}-sensed").sensing.realistic


def test_metrics_keep_the_truth_and_measure_the_estimate() -> None:
    signals = _sensed("smc")
    metrics = compute_metrics(signals)
    error = np.linalg.norm(signals.eta[:, :3] - signals.position_desired, axis=1)
    window = (signals.time_s >= 1.0) & (signals.time_s <= 2.0)
    assert metrics["max_error_m"] == pytest.approx(error[window].max(), rel=1e-12)
    dp = np.linalg.norm(signals.eta_measured[:, :3] - signals.eta[:, :3], axis=1)[window]
    assert metrics["estimation_error_rms_m"] == pytest.approx(np.sqrt(np.mean(dp**2)))
    assert 1e-4 < metrics["estimation_error_rms_m"] < 0.2
    assert 1e-5 < metrics["estimation_error_rms_mps"] < 0.05
    assert 1e-4 < metrics["estimation_error_rms_deg"] < 2.0
