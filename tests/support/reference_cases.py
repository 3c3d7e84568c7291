"""The cases of the compiled loop against the Python reference loop
(tests/runs/loop/test_closed_loop_reference.py): one scenario per controller, 2 s each.

:func:`write_reference_signals` runs them with ``compiled=False`` in a subprocess where
``NUMBA_DISABLE_JIT=1`` (every kernel interpreted), and saves the signals to compare.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from odin_sim.control.reference import PaperPath
from odin_sim.hydro.currents import ConstantCurrent, SineNoiseCurrent, WindowedCurrent
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.scenarios import make_scenario

DURATION_S = 2.0
"""Length of every case [s]."""


def _scenario(
    velocity_feedback: str,
    current: object,
    control_rate_hz: float = 1000.0,
    model_error: float = 0.0,
    initial_eta: tuple[float, ...] = (0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
) -> Scenario:
    return make_scenario(
        duration_s=DURATION_S,
        control_rate_hz=control_rate_hz,
        velocity_feedback=velocity_feedback,
        model_error=model_error,
        path=PaperPath.from_paper("smooth", 1.0, 240.0),
        initial_eta=initial_eta,
        current=current,
        perturbation_window_s=(0.5, 1.5),
    )


SINE_NOISE = SineNoiseCurrent(
    amplitude_mps=(0.05, 0.04, 0.02),
    frequency_hz=0.5,
    mean_mps=(0.02, 0.0, 0.0),
    noise_std_mps=(0.01, 0.01, 0.005),
    noise_filter_time_s=0.05,
    seed=3,
)
WINDOWED = WindowedCurrent(ConstantCurrent((0.05, 0.05, 0.05)), 0.5, 1.5, ramp_s=0.3)

CASES = {
    # controller: scenario (feedback, current, and a few non-default settings between them)
    "smc": _scenario("water", SINE_NOISE),
    "fuzzy_smc": _scenario("ground", WINDOWED, initial_eta=(0.0, 1.0, 0.0, 0.1, -0.05, 0.3)),
    "stsmc": _scenario("water", WINDOWED, control_rate_hz=250.0),
    "region_stsmc": _scenario("ground", SINE_NOISE, model_error=0.1),
}


def write_reference_signals(folder: str) -> None:
    """Run every case with ``compiled=False`` and save its signals (called in the subprocess)."""
    import numba

    assert numba.config.DISABLE_JIT, "expected NUMBA_DISABLE_JIT=1"
    for controller, scenario in CASES.items():
        signals = run(scenario, controller, compiled=False).signals
        arrays = {
            f.name: getattr(signals, f.name)
            for f in dataclasses.fields(signals)
            if isinstance(getattr(signals, f.name), np.ndarray)
        }
        np.savez(Path(folder) / f"{controller}.npz", **arrays)
