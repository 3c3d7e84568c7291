"""The closed loop's records: the run's inputs handed to the loop, the slots of its stages, and
the signal rows it writes.

Every record is a NamedTuple of arrays (numba types it by its class, so a slot's class can
choose a stage's implementation: :class:`IdealSensing` or :class:`RealisticSensing`). The
records *between* the stages of a tick (the truth, the tick record, τ, the thrust commands, ...)
are declared by the stages that write them (``runs.loop.pipeline``) and made by the driver.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from odin_sim.hydro.sensing.stage import SensorNoise
from odin_sim.hydro.stepping import MuJoCoState

__all__ = [
    "VELOCITY_GROUND",
    "VELOCITY_WATER",
    "ControllerSlot",
    "IdealSensing",
    "LoopOutputs",
    "MuJoCoState",
    "Plant",
    "RealisticSensing",
    "Schedule",
    "SensingSlot",
    "ThrusterSlot",
    "allocate_outputs",
]

VELOCITY_GROUND = 0.0
"""Measurement mode: the controller is given ν over ground (an INS, a bottom-tracking DVL)."""
VELOCITY_WATER = 1.0
"""Measurement mode: ν relative to the water (a water-tracking DVL)."""


class Plant(NamedTuple):
    """The vehicle's constant arrays the physics and the records read: B (6, 8) and the hydro
    coefficients (``hydro.forces``); the allocation's own are in its slot.

    Attributes
    ----------
    configuration : np.ndarray
        B (6, 8): thrusts [N] to the body wrench [N, N m].
    hydro_coefficients : np.ndarray
        The packed hydrodynamic coefficients (``hydro.forces.pack_coefficients``, SI).
    """

    configuration: np.ndarray
    hydro_coefficients: np.ndarray


class Schedule(NamedTuple):
    """A chunk's timing and its precomputed inputs (one row per tick, resp. per physics step,
    of the chunk: row 0 is the chunk's first tick, resp. its first step).

    Attributes
    ----------
    steps_per_tick : int
        Physics steps per control tick.
    dt_control : float
        Control period [s].
    time_s : np.ndarray
        (n_ticks,) the run's times of the chunk's ticks [s].
    p_d, v_d, a_d : np.ndarray
        (n_ticks, 3) desired position [m], velocity [m/s], acceleration [m/s²] in W.
    current_velocity, current_acceleration : np.ndarray
        (n_ticks · steps_per_tick, 3) the water's velocity [m/s] and its time derivative
        [m/s²] in W, per physics step.
    """

    steps_per_tick: int
    dt_control: float
    time_s: np.ndarray  # (n_ticks,) [s], the run's times of the chunk's ticks
    p_d: np.ndarray  # (n_ticks, 3) [m]
    v_d: np.ndarray  # (n_ticks, 3) [m/s]
    a_d: np.ndarray  # (n_ticks, 3) [m/s²]
    current_velocity: np.ndarray  # (n_ticks · steps_per_tick, 3) [m/s] in W
    current_acceleration: np.ndarray  # (n_ticks · steps_per_tick, 3) [m/s²] in W


class ControllerSlot(NamedTuple):
    """The controller's run-constant parameter vector and its state (``control.interface``).

    Attributes
    ----------
    parameters : np.ndarray
        The plug-in's parameter vector (its gains on the nominal model; units its own).
    state : np.ndarray
        (state_size,) the controller's state, carried from tick to tick.
    """

    parameters: np.ndarray
    state: np.ndarray


class SensingSlot(NamedTuple):
    """The measurement stage's parameters, state and pre-drawn noise of the chunk
    (``sensing.layout``; ``noise.offsets`` say which samples it holds); a slot is one of the
    two subclasses, which say the measurement (``runs.loop.stages.measure``).

    ``parameters[0]`` is the velocity mode, ``parameters[1]`` 0 (ideal: the exact state) or 1
    (realistic: sensor models and the estimator of ``sensing.stage``).

    Attributes
    ----------
    parameters : np.ndarray
        The sensing parameter vector (``hydro.sensing.layout``; SI).
    state : np.ndarray
        The sensors' and the estimator's state, carried across chunks.
    noise : SensorNoise
        The chunk's pre-drawn sensor noise (empty for ideal sensing).
    """

    parameters: np.ndarray
    state: np.ndarray
    noise: SensorNoise


class IdealSensing(SensingSlot):
    """Ideal sensing: the exact state (``runs.loop.stages.measure_exact``); the noise is empty."""

    __slots__ = ()


class RealisticSensing(SensingSlot):
    """Realistic sensing: the sensor models and the estimator (``stages.measure_sensed``)."""

    __slots__ = ()


class ThrusterSlot(NamedTuple):
    """The thruster stage's parameters, the (8, 4) fault table (``thruster_faults``), and state.

    The state is empty: a fault's effect depends only on the time and the command.

    Attributes
    ----------
    parameters : np.ndarray
        (8, 4) the fault table (``hydro.thruster_faults.fault_table``): per thruster
        [kind code, onset [s], value, known at [s]].
    state : np.ndarray
        (0,) no state.
    """

    parameters: np.ndarray
    state: np.ndarray


class LoopOutputs(NamedTuple):
    """Signals written by the loop, one row per tick of the chunk (row 0: its first tick).

    Attributes
    ----------
    eta, nu : np.ndarray
        (n, 6) true pose [m, rad] and body velocity over ground [m/s, rad/s].
    eta_measured, nu_measured : np.ndarray
        (n, 6) what the controller was given (same units).
    wrench_command, wrench_realized : np.ndarray
        (n, 6) the controller's τ and B·thrust [N, N m].
    thrust_command, thrust : np.ndarray
        (n, 8) commanded and realized thrusts [N].
    sliding : np.ndarray
        (n, 6) the controller's sliding variable [m/s, rad/s].
    wrench_allocated : np.ndarray
        (n, 6) what the allocator expects to realize [N, N m].
    allocation_attainable : np.ndarray
        (n,) 1 where the demanded wrench was attainable, else 0.
    """

    eta: np.ndarray  # (n, 6) true pose [m, rad]
    nu: np.ndarray  # (n, 6) true body velocity over ground [m/s, rad/s]
    eta_measured: np.ndarray  # (n, 6) what the controller was given
    nu_measured: np.ndarray  # (n, 6)
    wrench_command: np.ndarray  # (n, 6) [N, N m]
    wrench_realized: np.ndarray  # (n, 6) [N, N m]
    thrust_command: np.ndarray  # (n, 8) [N]
    thrust: np.ndarray  # (n, 8) [N]
    sliding: np.ndarray  # (n, 6) [m/s, rad/s]
    wrench_allocated: np.ndarray  # (n, 6) what the allocator expects to realize [N, N m]
    allocation_attainable: np.ndarray  # (n,) 1: the demanded wrench was attainable, else 0


def allocate_outputs(n_ticks: int) -> LoopOutputs:
    """Zeroed signal arrays for ``n_ticks`` rows.

    Parameters
    ----------
    n_ticks : int
        Rows [ticks].

    Returns
    -------
    LoopOutputs
        Zeroed float64 arrays, ``n_ticks`` rows each.
    """
    six = ("eta", "nu", "eta_measured", "nu_measured", "wrench_command", "wrench_realized")
    sizes = {name: 6 for name in six} | {"thrust_command": 8, "thrust": 8, "sliding": 6}
    sizes |= {"wrench_allocated": 6}
    arrays = {name: np.zeros((n_ticks, sizes[name])) for name in sizes}
    return LoopOutputs(**arrays, allocation_attainable=np.zeros(n_ticks))
