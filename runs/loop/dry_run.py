"""A dry run: every input the closed loop reads for a scenario, built without stepping it.

:func:`loop_inputs` makes the simulator, prepares the run (``runs.loop.closed_loop.prepare``) and
builds the first chunk's inputs (``PreparedRun.inputs``) exactly as a run does, and names each
array: the desired path, the current, the region, the controller's parameters (its gains), the
sensing stage's parameters, state and pre-drawn noise, the thrusters' fault table and the
allocation's constants. :func:`path_over_run` samples the path at times spread over the whole
run. :func:`non_finite` says which of them hold a NaN or an infinity.

The one infinity allowed is the fault table's "never" (``hydro.thruster_faults``: a healthy
thruster's onset and detection times, and ``detected_after_s = "never"``), which is +inf by
design; every other input is finite for a scenario the loader accepts (tests/test_fuzz_*).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from odin_sim.hydro.thruster_faults import COL_AT, COL_KNOWN
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import CHUNK_TICKS, make_simulator, prepare

__all__ = ["ALLOWED_INFINITY", "loop_inputs", "non_finite", "path_over_run"]

ALLOWED_INFINITY = ("thrusters.faults.at_s", "thrusters.faults.known_at_s")
"""Inputs in which +inf means "never" (a fault that does not happen or is never detected)."""

PATH_SAMPLES = 2001
"""Times at which :func:`path_over_run` samples the path [-]."""


def loop_inputs(
    scenario: Scenario, controller: str, max_ticks: int | None = None
) -> dict[str, np.ndarray]:
    """The loop's inputs for ``controller`` on ``scenario``, by name: the prepared run and the
    first chunk's schedule and sensing noise (``max_ticks`` ticks at most; default: a run's
    chunk, ``runs.loop.closed_loop.CHUNK_TICKS``).

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    controller : str
        The controller's name (or ``path/file.py:NAME``).
    max_ticks : int or None
        Ticks of the first chunk at most; None: ``CHUNK_TICKS``.

    Returns
    -------
    dict[str, np.ndarray]
        Each input by name (SI: times [s], the path [m, m/s, m/s²], the current [m/s,
        m/s²], the parameter vectors in their own units).
    """
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, controller, simulator)
    n = min(max_ticks or CHUNK_TICKS, prepared.grid.n_samples)
    schedule, sensing = prepared.inputs(0, n)
    _, region_parameters, region_kp = scenario.region.arrays()
    faults = prepared.thrusters.parameters
    times = [COL_AT, COL_KNOWN]
    inputs = {
        "time_s": schedule.time_s,
        "path.p_d": schedule.p_d,
        "path.v_d": schedule.v_d,
        "path.a_d": schedule.a_d,
        "current.velocity": schedule.current_velocity,
        "current.acceleration": schedule.current_acceleration,
        "region.parameters": region_parameters,
        "region.kp": np.asarray(region_kp, dtype=float),
        "gains.parameters": prepared.slot.parameters,
        "controller.state": prepared.slot.state,
        "initial_eta": np.asarray(scenario.initial_eta, dtype=float),
        "sensing.parameters": prepared.sensing_parameters,
        "sensing.state": prepared.sensing_state,
        "thrusters.faults": np.delete(faults, times, axis=1),
        "thrusters.faults.at_s": faults[:, COL_AT],
        "thrusters.faults.known_at_s": faults[:, COL_KNOWN],
    }
    for name, array in sensing.noise._asdict().items():
        inputs[f"sensing.noise.{name}"] = np.asarray(array, dtype=float)
    for name, array in prepared.allocation._asdict().items():
        if name != "faults":  # the fault table again, checked above as thrusters.faults
            inputs[f"allocation.{name}"] = np.asarray(array, dtype=float)
    return inputs


def path_over_run(scenario: Scenario, samples: int = PATH_SAMPLES) -> dict[str, np.ndarray]:
    """The desired path's p [m], v [m/s], a [m/s²] at ``samples`` times from 0 to the end.

    Parameters
    ----------
    scenario : Scenario
        Its path and duration [s].
    samples : int
        Sample times, evenly spaced over the run.

    Returns
    -------
    dict[str, np.ndarray]
        ``path.p_d(run)``, ``path.v_d(run)``, ``path.a_d(run)``: (samples, 3) each.
    """
    times = np.linspace(0.0, scenario.duration_s, samples)
    p, v, a = scenario.path.sample(times)
    return {"path.p_d(run)": p, "path.v_d(run)": v, "path.a_d(run)": a}


def non_finite(inputs: Mapping[str, np.ndarray]) -> list[str]:
    """Names of the inputs that hold a NaN or an infinity (+inf is allowed in the inputs of
    :data:`ALLOWED_INFINITY`, NaN nowhere).

    Parameters
    ----------
    inputs : Mapping[str, np.ndarray]
        Inputs by name (:func:`loop_inputs`).

    Returns
    -------
    list[str]
        The names of the bad ones, in the mapping's order.
    """
    bad = []
    for name, array in inputs.items():
        values = np.asarray(array, dtype=float)
        if name in ALLOWED_INFINITY:
            if np.isnan(values).any() or (values == -np.inf).any():
                bad.append(name)
        elif not np.isfinite(values).all():
            bad.append(name)
    return bad
