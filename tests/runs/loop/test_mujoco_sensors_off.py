"""A run steps MuJoCo with its sensors off (``mjDSBL_SENSOR``): nothing a run writes changes.

No run reads MuJoCo's sensors (realistic sensing models its own instruments), so
``runs.loop.run.make_simulator`` turns their computation off, about 7 % of a step. The law
checked here: the run's signals are the same to the bit as those of the same run stepped with
the sensors computed, for an ideal run and one with realistic sensing.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop import run
from odin_sim.runs.loop.closed_loop import drive, make_simulator, prepare
from odin_sim.runs.signals import SignalCollector

SENSOR_BIT = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def _signals(scenario, controller: str, simulator):
    prepared = prepare(scenario, controller, simulator)
    collector = SignalCollector(prepared.grid)
    drive(scenario, simulator, prepared, [collector], None, True, 5_000)
    return collector.signals()


@pytest.mark.parametrize(
    ("name", "controller"),
    [("paper-sine-noise", "region_stsmc"), ("paper-sine-noise-sensed", "smc")],
)
def test_a_runs_signals_are_the_same_with_mujocos_sensors_computed(
    name: str, controller: str, monkeypatch
) -> None:
    scenario = load_scenario(
        name, ["duration_s=20.0", "current.window.start_s=5.0", "current.window.end_s=15.0"]
    )
    off = make_simulator(scenario)
    assert off.model.opt.disableflags & SENSOR_BIT
    without = _signals(scenario, controller, off)
    real_simulator = run.Simulator
    monkeypatch.setattr(
        run, "Simulator", lambda **kw: real_simulator(**{**kw, "mujoco_sensors": True})
    )
    on = make_simulator(scenario)
    assert not on.model.opt.disableflags & SENSOR_BIT
    with_sensors = _signals(scenario, controller, on)
    assert on.data.sensordata.any() and not off.data.sensordata.any()
    for field in ("eta", "nu", "thrust", "position_error"):
        np.testing.assert_array_equal(getattr(with_sensors, field), getattr(without, field))
