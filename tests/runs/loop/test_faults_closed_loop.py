"""Thruster faults in the closed loop: the thruster stage, the allocator's response, the files.

* compiled and interpreted loops agree to 1e-9 with faults of every kind, both allocators;
* a dead thruster's force decays to 0 and, once known, it is never commanded;
* a stuck thruster's force is its value, and the others compensate as the closed form says;
* without faults the results are bit-identical to the committed docs/results;
* bad ``[[faults]]`` entries and allocator names exit 2 with one line, writing nothing.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from odin_sim.control.reference import PointPath
from odin_sim.hydro.currents import ConstantCurrent, WindowedCurrent
from odin_sim.hydro.thruster_faults import ThrusterFault
from odin_sim.runs.config.faults import FaultSetup
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from odin_sim.runs.metrics.run_metrics import compute_metrics
from tests.support.paths import REPO

ROOT = REPO
EVERY_KIND = (
    ThrusterFault(1, "dead", 0.3, 0.2),
    ThrusterFault(3, "reversed", 0.4, 0.1),
    ThrusterFault(6, "degraded", 0.5, float("inf"), 0.4),  # never known
    ThrusterFault(7, "stuck", 0.6, 0.0, 8.0),
)


@pytest.mark.parametrize("allocator", ["pseudo_inverse", "box_qp"])
def test_compiled_equals_interpreted_with_faults(allocator: str, scenario_factory) -> None:
    scenario = scenario_factory(
        duration_s=1.2,
        velocity_feedback="water",
        path=PointPath(np.array([0.3, -0.2, -0.8])),
        initial_eta=[0.0, 0.0, -1.0, 0.0, 0.0, 0.0],
        current=WindowedCurrent(ConstantCurrent((0.05, 0.05, 0.05)), 0.2, 1.0, ramp_s=0.2),
        perturbation_window_s=(0.2, 1.0),
        faults=FaultSetup(allocator, EVERY_KIND),
    )
    compiled = run(scenario, "stsmc").signals
    reference = run(scenario, "stsmc", compiled=False).signals
    for field in dataclasses.fields(compiled):
        a, b = getattr(compiled, field.name), getattr(reference, field.name)
        if isinstance(a, np.ndarray):
            assert np.max(np.abs(a - b)) <= 1e-9, field.name
    t, thrust, command = compiled.time_s, compiled.thrust, compiled.thrust_command
    # dead thruster 1 from 0.3 s: its force decays with the 0.05 s lag
    assert abs(thrust[t >= 0.6, 0]).max() < 1e-2 * abs(thrust[t < 0.3, 0]).max() + 1e-9
    # stuck thruster 7 from 0.6 s at 8 N
    assert np.allclose(thrust[t >= 1.1, 6], 8.0, atol=8.0 * np.exp(-0.5 / 0.05) + 1e-9)
    if allocator == "box_qp":
        assert np.all(command[t >= 0.5, 0] == 0.0)  # known from 0.5 s: never commanded
        assert np.all(command[t >= 0.6, 6] == 0.0)
        assert np.any(command[t < 0.3, 0] != 0.0)
    else:
        assert np.any(command[t >= 0.5, 0] != 0.0)  # blind: it keeps asking


def test_a_stuck_thruster_is_its_value_and_the_others_compensate() -> None:
    """Station keeping in still water, vertical thruster 5 stuck at +10 N, known.

    Closed form: with τ → 0 the other seven solve B_rest u = −10 N · b_5 at least norm. Only
    the vertical thrusters 6, 7, 8 produce F_z, M_x, M_y: three equations, three unknowns,
    u_6 = −10 N, u_7 = +10 N, u_8 = −10 N (the diagonal partner pushes with it, the
    neighbours against), and the horizontal thrusters stay at 0.
    """
    stuck = 'faults=[{thruster=5, kind="stuck", value_N=10.0, at_s=1.0, detected_after_s=0.5}]'
    scenario = load_scenario(
        "station-keeping-stuck",
        ["duration_s=10", 'current={kind="none"}', stuck, "thrusters.allocator=box_qp"],
    )
    s = run(scenario, "stsmc").signals
    late = s.time_s >= 3.0
    assert np.abs(s.thrust[late, 4] - 10.0).max() < 1e-9  # the lag has settled (40 T)
    B = s_configuration()
    rest = [0, 1, 2, 3, 5, 6, 7]
    P_rest = np.linalg.pinv(B[:, rest])
    compensation = s.thrust_command[late][:, rest] - s.wrench_command[late] @ P_rest.T
    expected = np.array([0.0, 0.0, 0.0, 0.0, -10.0, 10.0, -10.0])
    assert np.abs(compensation - expected).max() < 1e-9  # every tick (none saturates)
    assert np.all(s.thrust_command[late, 4] == 0.0)
    # and the vehicle holds its point (STSMC still oscillates slowly at 10 s, README's
    # "no oscillation" row, so the lagged thrusts are not yet steady)
    final = s.time_s >= 8.0
    assert np.linalg.norm(s.position_error[final], axis=1).max() < 0.05  # 2.7 cm measured


def s_configuration() -> np.ndarray:
    """ODIN's B (6, 8) as the simulator builds it."""
    from odin_sim.hydro.simulator import Simulator

    return Simulator().vehicle.configuration_matrix


def test_without_faults_the_committed_results_are_bit_identical() -> None:
    committed = json.loads((ROOT / "docs/results/paper-constant-water/metrics.json").read_text())
    scenario = load_scenario("paper-constant")
    metrics = compute_metrics(run(scenario, "stsmc").signals, scenario.metrics)
    old = committed["runs"]["stsmc"]
    for key, value in old.items():
        assert metrics[key] == value, key
    assert metrics["unattainable_fraction"] == 0.0 and metrics["fault_recovery_time_s"] is None


BAD_FAULTS = [
    ("thrusters.allocator=lp", "thrusters.allocator: expected one of"),
    ("faults=3", "faults: expected an array of tables"),
    ('faults=[{thruster=9, kind="dead", at_s=1.0, detected_after_s=0.5}]',
     "faults[0].thruster: expected an integer 1–8"),
    ('faults=[{thruster=1, kind="melted", at_s=1.0, detected_after_s=0.5}]',
     "faults[0].kind: expected one of"),
    ('faults=[{thruster=1, kind="dead", at_s=-1.0, detected_after_s=0.5}]',
     "faults[0].at_s: expected a time >= 0 s and < duration_s"),
    ('faults=[{thruster=1, kind="dead", at_s=500.0, detected_after_s=0.5}]',
     "faults[0].at_s: expected a time >= 0 s and < duration_s"),
    ('faults=[{thruster=1, kind="dead", at_s=1.0, detected_after_s="soon"}]',
     'faults[0].detected_after_s: expected a delay >= 0 s or "never"'),
    ('faults=[{thruster=1, kind="dead", at_s=1.0}]', "faults[0].detected_after_s: missing"),
    ('faults=[{thruster=1, kind="stuck", at_s=1.0, detected_after_s=0.5}]',
     "faults[0].value_N: missing"),
    ('faults=[{thruster=1, kind="stuck", value_N=60.0, at_s=1.0, detected_after_s=0.5}]',
     "faults[0].value_N: expected |value_N| <= thrusters.max_thrust_N = 50 N"),
    ('faults=[{thruster=1, kind="degraded", efficiency=1.5, at_s=1.0, detected_after_s=0}]',
     "faults[0].efficiency: expected a number in [0, 1]"),
    ('faults=[{thruster=1, kind="dead", value_N=3.0, at_s=1.0, detected_after_s=0}]',
     'faults[0].value_N: unknown key for kind "dead"'),
    ('faults=[{thruster=2, kind="dead", at_s=1.0, detected_after_s=0}, '
     '{thruster=2, kind="reversed", at_s=2.0, detected_after_s=0}]',
     "faults[1].thruster: expected at most one fault per thruster"),
]  # fmt: skip


@pytest.mark.parametrize(("override", "expected"), BAD_FAULTS, ids=[b[1] for b in BAD_FAULTS])
def test_bad_fault_entries_exit_2_with_one_line(
    override: str, expected: str, tmp_path: Path, user_error
) -> None:
    out = tmp_path / "out"
    argv = ["run", "station-keeping-stuck", "-c", "smc", "--set", override, "--out", str(out)]
    line = user_error(argv, out)
    assert "station-keeping-stuck.toml: " + expected in line, line
