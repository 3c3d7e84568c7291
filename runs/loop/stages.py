"""The stages of a control tick: small compiled functions, each with one job, and what their
slots are made from.

1. **true state** (:func:`true_state`): η and ν over ground from MuJoCo's state;
2. **measurement** (:func:`measure`): what the controller is given. Ideal sensing
   (:func:`measure_exact`): the exact pose and either the velocity over ground or the
   velocity relative to the water (``velocity_feedback``, docs/formulation.md §7); realistic
   (:func:`measure_sensed`): the sensor models and the estimator of ``hydro.sensing``;
3. **reference** (:func:`reference`): time, period and the desired p_d, v_d, a_d, completing the
   tick record (``control.interface.TICK_*``);
4. **controller** (:func:`control_stage`): the plug-in's compiled kernel
   (``control.interface``), passed to the loop as a C function pointer: τ and s;
5. **allocation** (``hydro.fault_allocation.allocation_stage``): τ to eight thrust commands,
   blind (the scaled pseudo-inverse, default) or fault-tolerant (box-constrained,
   ``box_qp``), with the wrench it expects to realize and whether τ was attainable;
6. **thrusters** (:func:`thruster_stage`): commands to MuJoCo's actuators, through the
   scenario's thruster faults (``hydro.thruster_faults``);
7. **records** (:func:`record`, :func:`record_allocation`): the tick's row of the signals;

then the physics steps until the next tick (``hydro.stepping.physics_steps``). Their order and
what each is called with is ``runs.loop.pipeline.STAGES``.

The stages are lean kernels (``common.lean_kernel``: compiled without numba's reference
counting, which cost 15–18 % of a run when the records were handed from stage to stage); they
do not allocate, so the records between them are made once per run. The realistic measurement
and the fault-tolerant allocation allocate: they are ordinary kernels, which the loop calls
only in those modes.

Which implementation a stage runs is chosen by the type of its slot: :class:`IdealSensing` or
:class:`RealisticSensing` for the measurement (:func:`measure`), ``BlindAllocationSlot`` or
``FaultTolerantAllocationSlot`` for the allocation. numba compiles one machine-code loop per
combination of slot types a run uses, holding only the implementations it calls (an ideal,
blind run compiles neither the sensors and estimator nor the box QP, about 25 s of
compiling), and caches each on disk. The plain-Python reference loop calls the same two
functions, which choose at the call.

A stage's slot (its run-constant parameters and state) is made once per run by a function of
the run's :class:`RunSetup` (:func:`controller_slot`, :func:`sensing_source`,
:func:`thruster_slot`, :func:`allocation_slot_of`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numba.extending import overload

from odin_sim.common.frames import euler_from_quat_wxyz, quat_to_rotation
from odin_sim.common.interpreted import interpreted
from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.control.interface import (
    TICK_A_D,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_TIME,
    TICK_V_D,
    Controller,
    ControllerContext,
)
from odin_sim.control.model_terms import nominal_model
from odin_sim.control.python_tick import PythonKernel
from odin_sim.hydro.fault_allocation import AllocationSlot, allocation_slot
from odin_sim.hydro.sensing.stage import (
    NoiseStream,
    empty_noise,
    parameter_vector,
    sensed_measure,
    state_vector,
)
from odin_sim.hydro.thruster_faults import apply_faults, fault_table
from odin_sim.runs.loop.records import (
    VELOCITY_GROUND,
    VELOCITY_WATER,
    ControllerSlot,
    IdealSensing,
    LoopOutputs,
    RealisticSensing,
    Schedule,
    SensingSlot,
    ThrusterSlot,
)
from odin_sim.runs.signals import TimeGrid

if TYPE_CHECKING:
    from odin_sim.hydro.simulator import Simulator
    from odin_sim.runs.config.scenario import Scenario


# --------------------------------------------------------------------------- stages


@lean_kernel
def true_state(qpos: np.ndarray, qvel: np.ndarray, R: np.ndarray, truth: np.ndarray) -> None:
    """Truth record (12,): η [m, rad] and ν over ground [m/s, rad/s]; R (3, 3) body → W.

    Parameters
    ----------
    qpos, qvel : np.ndarray
        MuJoCo's (7,) position [m] and w-x-y-z quaternion, (6,) velocity (world-frame linear
        [m/s], body-frame angular [rad/s]).
    R : np.ndarray
        (3, 3) written: the rotation body → W.
    truth : np.ndarray
        (12,) written: η [m, rad], ν [m/s, rad/s].

    Returns
    -------
    None
    """
    quat_to_rotation(qpos[3:7], R)
    phi, theta, psi = euler_from_quat_wxyz(qpos[3:7])
    for i in range(3):
        truth[i] = qpos[i]
        truth[6 + i] = R[0, i] * qvel[0] + R[1, i] * qvel[1] + R[2, i] * qvel[2]
        truth[9 + i] = qvel[3 + i]
    truth[3], truth[4], truth[5] = phi, theta, psi


@njit(cache=True, _nrt=True)
def measure_sensed(
    truth: np.ndarray,
    R: np.ndarray,
    current_velocity: np.ndarray,
    sensing: SensingSlot,
    estimate: np.ndarray,
    tick: np.ndarray,
) -> None:
    """Realistic sensing: the estimate of ``sensing.stage.sensed_measure`` (sensors and the
    estimator), written in ``estimate`` (12,), into the tick record.

    Parameters
    ----------
    truth : np.ndarray
        (12,) true η [m, rad] and ν [m/s, rad/s].
    R : np.ndarray
        (3, 3) true rotation body → W.
    current_velocity : np.ndarray
        (3,) the water's velocity at this step [m/s] in W.
    sensing : SensingSlot
        The sensors' parameters, state (updated) and the chunk's noise.
    estimate : np.ndarray
        (12,) written: estimated η [m, rad] and ν [m/s, rad/s].
    tick : np.ndarray
        The tick record: its η and ν written.

    Returns
    -------
    None
    """
    sensed_measure(
        truth, R, current_velocity, sensing.parameters, sensing.state, sensing.noise, estimate
    )
    for i in range(6):
        tick[TICK_ETA + i] = estimate[i]
        tick[TICK_NU + i] = estimate[6 + i]


@lean_kernel
def measure_exact(
    truth: np.ndarray,
    R: np.ndarray,
    current_velocity: np.ndarray,
    step: int,
    sensing: SensingSlot,
    tick: np.ndarray,
) -> None:
    """Ideal sensing: the true η and ν into the tick record, ν relative to the water if asked.

    ``sensing.parameters[0]`` is the velocity mode (:data:`VELOCITY_GROUND` or
    :data:`VELOCITY_WATER`); ``current_velocity[step]`` (3,) [m/s] is the water's velocity in
    W (the chunk's (n_steps, 3) array and the tick's physics step).

    Parameters
    ----------
    truth : np.ndarray
        (12,) true η [m, rad] and ν [m/s, rad/s].
    R : np.ndarray
        (3, 3) true rotation body → W.
    current_velocity : np.ndarray
        (n_steps, 3) the chunk's water velocity [m/s] in W.
    step : int
        The tick's physics step (row of ``current_velocity``).
    sensing : SensingSlot
        Its ``parameters[0]``: the velocity mode.
    tick : np.ndarray
        The tick record: its η and ν written.

    Returns
    -------
    None
    """
    for i in range(6):
        tick[TICK_ETA + i] = truth[i]
        tick[TICK_NU + i] = truth[6 + i]
    if sensing.parameters[0] == VELOCITY_WATER:
        for i in range(3):
            tick[TICK_NU + i] -= (
                R[0, i] * current_velocity[step, 0]
                + R[1, i] * current_velocity[step, 1]
                + R[2, i] * current_velocity[step, 2]
            )


def measure(
    truth: np.ndarray,
    R: np.ndarray,
    current_velocity: np.ndarray,
    step: int,
    sensing: SensingSlot,
    estimate: np.ndarray,
    tick: np.ndarray,
) -> None:
    """The measurement stage, chosen by the slot's type: :func:`measure_exact` for
    :class:`IdealSensing`, :func:`measure_sensed` (at the water velocity of physics step
    ``step``) for :class:`RealisticSensing`. In compiled code numba makes the choice when it
    types the call (the overload below), so a compiled loop holds only the stage it calls.

    Parameters
    ----------
    truth, R, current_velocity, step : as :func:`measure_exact`
    sensing : IdealSensing or RealisticSensing
        The slot, whose type chooses the measurement.
    estimate : np.ndarray
        (12,) the estimate (realistic sensing), written.
    tick : np.ndarray
        The tick record: its η and ν written.

    Returns
    -------
    None

    Raises
    ------
    TypeError
        ``sensing`` is neither (Python only).
    """
    if isinstance(sensing, RealisticSensing):
        measure_sensed(truth, R, current_velocity[step], sensing, estimate, tick)
    elif isinstance(sensing, IdealSensing):
        measure_exact(truth, R, current_velocity, step, sensing, tick)
    else:
        raise TypeError("sensing slot: expected an IdealSensing or a RealisticSensing")


@overload(measure, jit_options={"_nrt": False})
def _ideal_measure(truth, R, current_velocity, step, sensing, estimate, tick):
    """numba's :func:`measure` of an :class:`IdealSensing` slot: :func:`measure_exact`, from
    a lean function (``common.lean_kernel``: no reference counting; inlined into the loop by
    numba's IR inliner instead, the slot's arrays were counted at every tick: +2 % of a run)."""
    if getattr(sensing, "instance_class", None) is not IdealSensing:
        return None

    def exact(truth, R, current_velocity, step, sensing, estimate, tick):
        measure_exact(truth, R, current_velocity, step, sensing, tick)

    return exact


@overload(measure, inline="always")
def _realistic_measure(truth, R, current_velocity, step, sensing, estimate, tick):
    """numba's :func:`measure` of a :class:`RealisticSensing` slot: :func:`measure_sensed`
    (which allocates, so it is called from the loop itself: inlined)."""
    if getattr(sensing, "instance_class", None) is not RealisticSensing:
        return None

    def sensed(truth, R, current_velocity, step, sensing, estimate, tick):
        measure_sensed(truth, R, current_velocity[step], sensing, estimate, tick)

    return sensed


@lean_kernel
def reference(schedule: Schedule, row: int, tick: np.ndarray) -> None:
    """Time [s], control period [s] and the desired p_d, v_d, a_d of the schedule's row ``row``
    into the tick record.

    Parameters
    ----------
    schedule : Schedule
        The chunk's timing and reference samples ([s], [m], [m/s], [m/s²]).
    row : int
        The tick's row of the chunk.
    tick : np.ndarray
        The tick record, written.

    Returns
    -------
    None
    """
    tick[TICK_TIME] = schedule.time_s[row]
    tick[TICK_DT] = schedule.dt_control
    for i in range(3):
        tick[TICK_P_D + i] = schedule.p_d[row, i]
        tick[TICK_V_D + i] = schedule.v_d[row, i]
        tick[TICK_A_D + i] = schedule.a_d[row, i]


@lean_kernel
def control_stage(
    kernel, controller: ControllerSlot, tick: np.ndarray, control_out: np.ndarray
) -> int:
    """The controller's kernel on the tick record: τ and s into ``control_out``; its status.

    Parameters
    ----------
    kernel : a kernel of ``control.interface.KERNEL_SIGNATURE`` (a C function pointer)
    controller : ControllerSlot
        The parameter vector and the state (updated by the kernel).
    tick : np.ndarray
        The tick record (``control.interface.TICK_*``).
    control_out : np.ndarray
        (OUT_SIZE,) written: τ [N, N m] and s [m/s, rad/s].

    Returns
    -------
    int
        The kernel's status (0: τ written).
    """
    parameters, state = controller.parameters, controller.state
    return kernel(
        parameters.ctypes, parameters.size, state.ctypes, state.size, tick.ctypes,
        control_out.ctypes,
    )  # fmt: skip


@lean_kernel
def thruster_stage(
    time_s: float, thrust_command: np.ndarray, thrusters: ThrusterSlot, ctrl: np.ndarray
) -> None:
    """Thrust commands [N] at ``time_s`` [s] to the actuators: ctrl_k = g_k c_k + o_k.

    (g, o) = (1, 0) for a healthy thruster or before its fault (``hydro.thruster_faults``).

    Parameters
    ----------
    time_s : float
        The tick's time [s].
    thrust_command : np.ndarray
        (8,) commanded thrusts c [N].
    thrusters : ThrusterSlot
        The fault table.
    ctrl : np.ndarray
        (8,) MuJoCo's actuator commands [N], written.

    Returns
    -------
    None
    """
    apply_faults(time_s, thrust_command, thrusters.parameters, ctrl)


@lean_kernel
def record_allocation(row: int, report: np.ndarray, out: LoopOutputs) -> None:
    """Row ``row`` of the allocation signals: expected wrench and the attainability flag.

    Parameters
    ----------
    row : int
        The tick's row of the chunk.
    report : np.ndarray
        (REPORT_SIZE,) the allocation's expected wrench [N, N m] and attainability (1 or 0).
    out : LoopOutputs
        The chunk's signal rows, written at ``row``.

    Returns
    -------
    None
    """
    for i in range(6):
        out.wrench_allocated[row, i] = report[i]
    out.allocation_attainable[row] = report[6]


@lean_kernel
def record(
    row: int,
    truth: np.ndarray,
    tick: np.ndarray,
    control_out: np.ndarray,
    thrust_command: np.ndarray,
    act: np.ndarray,
    configuration: np.ndarray,
    out: LoopOutputs,
) -> None:
    """Row ``row`` of the signals: truth, measurement, τ, s, commands, thrusts, B·thrust.

    Parameters
    ----------
    row : int
        The tick's row of the chunk.
    truth : np.ndarray
        (12,) true η [m, rad] and ν [m/s, rad/s].
    tick : np.ndarray
        The tick record (the measurement).
    control_out : np.ndarray
        τ [N, N m] and s [m/s, rad/s].
    thrust_command, act : np.ndarray
        (8,) commanded and realized thrusts [N].
    configuration : np.ndarray
        B (6, 8).
    out : LoopOutputs
        The chunk's signal rows, written at ``row``.

    Returns
    -------
    None
    """
    for k in range(8):
        out.thrust_command[row, k] = thrust_command[k]
        out.thrust[row, k] = act[k]
    for i in range(6):
        out.eta[row, i] = truth[i]
        out.nu[row, i] = truth[6 + i]
        out.eta_measured[row, i] = tick[TICK_ETA + i]
        out.nu_measured[row, i] = tick[TICK_NU + i]
        out.wrench_command[row, i] = control_out[i]
        out.sliding[row, i] = control_out[6 + i]
        realized = 0.0
        for k in range(8):
            realized += configuration[i, k] * act[k]
        out.wrench_realized[row, i] = realized


# --------------------------------------------------------------------------- slots


@dataclass(frozen=True)
class RunSetup:
    """What the slots of a run's stages are made from (once per run, by ``runs.loop.run``).

    Attributes
    ----------
    scenario : Scenario
        The run's scenario.
    simulator : Simulator
        The run's plant.
    controller : Controller
        The plug-in.
    gains : object
        Its gains (``Controller.make_gains``).
    grid : TimeGrid
        The run's control ticks (Δt_c [s]).
    steps_per_tick : int
        Physics steps per control tick.
    """

    scenario: Scenario
    simulator: Simulator
    controller: Controller
    gains: object
    grid: TimeGrid
    steps_per_tick: int


def controller_slot(setup: RunSetup) -> ControllerSlot:
    """The controller's parameter vector (its gains on the nominal model) and zero state.

    Parameters
    ----------
    setup : RunSetup
        The run's set-up.

    Returns
    -------
    ControllerSlot
        The plug-in's parameter vector and a zero state of its ``state_size``.
    """
    scenario, plugin = setup.scenario, setup.controller
    context = ControllerContext(
        nominal=nominal_model(setup.simulator.vehicle, scenario.model_error),
        region=scenario.region.arrays(),
        dt_control=setup.grid.dt_s,
    )
    return ControllerSlot(
        plugin.parameter_vector(setup.gains, context), np.zeros(plugin.state_size)
    )


@dataclass(frozen=True)
class SensingSource:
    """The measurement's run-constant parameters and state, and its noise stream (realistic
    sensing; None: ideal). :meth:`chunk` is the slot of a chunk.

    Attributes
    ----------
    parameters : np.ndarray
        The sensing parameter vector (``hydro.sensing.layout``; SI).
    state : np.ndarray
        The sensors' and the estimator's state (updated in place by the run).
    noise : NoiseStream or None
        The run's sensor-noise stream; None for ideal sensing.
    """

    parameters: np.ndarray
    state: np.ndarray
    noise: NoiseStream | None

    @property
    def realistic(self) -> bool:
        """Whether the sensor models and the estimator run (else the exact state)."""
        return self.noise is not None

    def chunk(self, first_tick: int, n_ticks: int) -> SensingSlot:
        """The slot of ticks ``first_tick`` … ``+ n_ticks − 1`` (in order: the noise stream
        carries state).

        Parameters
        ----------
        first_tick : int
            The chunk's first tick of the run.
        n_ticks : int
            Ticks of the chunk.

        Returns
        -------
        SensingSlot
            An :class:`IdealSensing` (empty noise) or a :class:`RealisticSensing` with the
            chunk's noise.
        """
        if self.noise is None:
            return IdealSensing(self.parameters, self.state, empty_noise())
        return RealisticSensing(self.parameters, self.state, self.noise.chunk(first_tick, n_ticks))


def sensing_source(setup: RunSetup) -> SensingSource:
    """The measurement's parameters (velocity mode, sensor models), state and noise stream.

    Parameters
    ----------
    setup : RunSetup
        The run's set-up (its scenario's ``[sensing]``, rates and seed).

    Returns
    -------
    SensingSource
        What each chunk's sensing slot is made from.
    """
    scenario = setup.scenario
    mode = VELOCITY_WATER if scenario.velocity_feedback == "water" else VELOCITY_GROUND
    config = scenario.sensing
    rate = scenario.control_rate_hz
    n = setup.grid.n_samples
    noise = NoiseStream(config, scenario.seed, n, rate) if config.realistic else None
    gravity = setup.simulator.vehicle.gravity
    return SensingSource(
        parameter_vector(config, mode, rate, gravity, scenario.timestep_s),
        state_vector(config),
        noise,
    )


def thruster_slot(setup: RunSetup) -> ThrusterSlot:
    """The scenario's thruster faults as the (8, 4) table of ``hydro.thruster_faults``.

    Parameters
    ----------
    setup : RunSetup
        The run's set-up.

    Returns
    -------
    ThrusterSlot
        The fault table and an empty state.
    """
    return ThrusterSlot(fault_table(setup.scenario.faults.faults), np.zeros(0))


def allocation_slot_of(setup: RunSetup) -> AllocationSlot:
    """The scenario's allocator (``thrusters.allocator``) for the vehicle and its faults.

    Parameters
    ----------
    setup : RunSetup
        The run's set-up.

    Returns
    -------
    AllocationSlot
        A ``BlindAllocationSlot`` or a ``FaultTolerantAllocationSlot``.
    """
    faults = setup.scenario.faults
    vehicle = setup.simulator.vehicle
    return allocation_slot(
        faults.allocator, vehicle.configuration_matrix, setup.simulator.allocation,
        vehicle.max_thrust, fault_table(faults.faults),
    )  # fmt: skip


def stand_in_slots(realistic: bool, allocator: str) -> dict[str, object]:
    """Values of the types the four slots above have in a run of this loop form (realistic
    sensing, the allocator's name), by slot name: what ``runs.loop.driver.loop_argument_types``
    predicts the compiled loop from (the types depend on the records' kinds, dtypes and
    dimensions, not on their sizes or values).

    Parameters
    ----------
    realistic : bool
        Realistic sensing (else ideal).
    allocator : str
        The allocator's name (``thrusters.allocator``).

    Returns
    -------
    dict[str, object]
        ``sensing``, ``controller``, ``allocation``, ``thrusters``: values of their types.
    """
    vector, matrix = np.empty(2), np.empty((2, 2))
    sensing = (RealisticSensing if realistic else IdealSensing)(vector, vector, empty_noise())
    return {
        "sensing": sensing,
        "controller": ControllerSlot(vector, vector),
        "allocation": allocation_slot(allocator, matrix, matrix, vector, matrix),
        "thrusters": ThrusterSlot(matrix, vector),
    }


# --------------------------------------------------------------------------- Python forms


@dataclass(frozen=True)
class ReferenceTick:
    """What the Python forms of the stages (the reference loop, ``compiled=False``) are made
    from: the simulator on its callback path, the controller, and the simulator's physics step
    at the chunk's row 0.

    Attributes
    ----------
    simulator : Simulator
        The run's plant, on its callback path.
    controller : Controller
        The plug-in.
    chunk_first_step : int
        The simulator's physics step at the chunk's row 0.
    kernel : object
        What the compiled loop calls: a ``PythonKernel`` for a plain-Python tick, else None
        or the compiled kernel.
    """

    simulator: Simulator
    controller: Controller
    chunk_first_step: int
    kernel: object = None  # what the compiled loop calls (a PythonKernel for a plain-Python tick)


def controller_reference(context: ReferenceTick) -> Callable:
    """:func:`control_stage` as Python: the plug-in's Python ``tick`` on the same slot.

    Parameters
    ----------
    context : ReferenceTick
        The run's reference context.

    Returns
    -------
    Callable
        A function of :func:`control_stage`'s arguments and result.
    """
    kernel = context.kernel  # a plain-Python tick: through the same guard as the callback
    tick_function = (
        kernel.call if isinstance(kernel, PythonKernel) else interpreted(context.controller.tick)
    )

    def control(kernel, controller: ControllerSlot, tick, control_out) -> int:
        return tick_function(controller.parameters, controller.state, tick, control_out)

    return control


def physics_reference(context: ReferenceTick) -> Callable:
    """The physics steps as the simulator's reference path (``Simulator.step``: the same step
    loop over MuJoCo's Python ``mj_step``, the forces in its passive callback).

    Parameters
    ----------
    context : ReferenceTick
        The run's reference context.

    Returns
    -------
    Callable
        A function of ``hydro.stepping.physics_steps``' arguments.
    """
    simulator = context.simulator

    def steps(mj, coefficients, current_velocity, current_acceleration, first_step, n_steps, force):
        assert simulator.steps_taken == context.chunk_first_step + first_step
        simulator.step(n_steps)

    return steps
