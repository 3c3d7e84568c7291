"""One closed-loop run: the vehicle in MuJoCo, the hydrodynamics, a controller, the allocation.

Each control tick (``control_rate_hz``) is a pipeline of stages, each a small compiled function
with one job and a named record between it and the next:

1. **true state** (:func:`true_state`): η and ν over ground from MuJoCo's state;
2. **measurement**: what the controller is given. Ideal sensing (:func:`measure_exact`): the
   exact pose and either the velocity over ground or the velocity relative to the water
   (``velocity_feedback``, docs/formulation.md §7); realistic (:func:`measure_sensed`): the
   sensor models and the estimator of ``hydro.sensing``;
3. **reference** (:func:`reference`): time, period and the desired p_d, v_d, a_d, completing the
   tick record (``control.interface.TICK_*``);
4. **controller** (:func:`control_stage`): the plug-in's compiled kernel
   (``control.interface``), passed to the loop as a C function pointer: τ and s (for a tick
   in plain Python, the pointer is a C callback into it: ``control.python_tick``);
5. **allocation** (``hydro.fault_allocation``: ``blind_allocation`` or
   ``fault_tolerant_allocation``): τ to eight thrust commands, blind (the scaled pseudo-inverse,
   default) or fault-tolerant (box-constrained, ``box_qp``), with the wrench it expects to
   realize and whether τ was attainable;
6. **thrusters** (:func:`thruster_stage`): commands to MuJoCo's actuators, through the
   scenario's thruster faults (``hydro.thruster_faults``);

then the physics steps until the next tick, each with the hydrodynamic force
(``hydro.forces``) and MuJoCo's C ``mj_step`` (``common.mujoco_c``). ``run(..., compiled=False)``
runs the same stages as plain Python over ``hydro.simulator.Simulator``'s callback path; with
``NUMBA_DISABLE_JIT=1`` every kernel below them is interpreted too, which is the independent
reference the tests compare the compiled loop against.

The stages of every tick are lean kernels (``common.lean_kernel``: compiled without numba's
reference counting, which cost 15–18 % of a run when the records were handed from stage to
stage); they do not allocate, so the records between them (:class:`LoopScratch`) are made once
per run. The realistic measurement and the fault-tolerant allocation allocate: they are
ordinary kernels, which the loop calls only in those modes.

Which implementation a stage runs is chosen by the type of its slot: :class:`IdealSensing` or
:class:`RealisticSensing` for the measurement (:func:`measure`), ``BlindAllocationSlot`` or
``FaultTolerantAllocationSlot`` for the allocation (``hydro.fault_allocation.allocation_stage``).
The loop is written once; numba compiles one machine-code loop per combination of slot types
a run uses, holding only the implementations it calls (an ideal, blind run compiles neither the
sensors and estimator nor the box QP, about 25 s of compiling), and caches each on disk. The
plain-Python reference loop calls the same two functions, which choose at the call.

Chunks: memory that does not grow with the run's duration
-----------------------------------------------------------
A run goes in chunks of :data:`CHUNK_TICKS` control ticks (30 s at 1 kHz). For each chunk the
inputs are made for its ticks only — the reference path sampled at its times, the current
realized by the current's sampler (``hydro.currents``: its state carried from the previous
chunk), the sensor noise drawn by ``hydro.sensing.stage.NoiseStream`` — and the compiled loop
writes its rows into one :class:`LoopOutputs` buffer of ``CHUNK_TICKS`` rows, reused for every
chunk (row indices are chunk-relative; the loop does the same work per step as a whole-run
loop). Each chunk is then handed to the run's sinks as a ``RunSignals`` of its rows
(``runs.signals``: ``first_row`` says where it lies in the run). The inputs and the signals
are bit-identical to those of one whole-run chunk, whatever the chunk size (tested).

Two entry points: :func:`run_streaming` (what ``odin-sim run``/``compare``, ``sweep`` and
``tune`` use) computes the metrics as the run goes (``runs.metrics.stream``) and feeds any
other sinks (the recording's spool,
``runs.outputs.record_spool``); its memory is bounded whatever the
duration. :func:`run` collects every row and returns the whole run's signals (the Python
API), which costs memory in proportion to the duration (81 float64 columns, ≈ 0.65 kB per tick).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numpy as np
from numba import njit, typeof, types
from numba.extending import overload

from odin_sim.common.frames import euler_from_quat_wxyz, quat_to_rotation, rotation_matrices
from odin_sim.common.interpreted import interpreted
from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.common.mujoco_c import addresses, mj_step
from odin_sim.common.mujoco_timers import timers_off
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_SIGNATURE,
    OUT_SIZE,
    TICK_A_D,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_SIZE,
    TICK_TIME,
    TICK_V_D,
    Controller,
    ControllerContext,
    ControllerError,
)
from odin_sim.control.model_terms import nominal_model
from odin_sim.control.python_tick import (
    PythonKernel,
    failure_error,
    guarded,
    loop_kernel,
    settled,
)
from odin_sim.control.registry import load_controller
from odin_sim.hydro.fault_allocation import (
    REPORT_SIZE,
    AllocationSlot,
    allocation_slot,
    allocation_stage,
)
from odin_sim.hydro.forces import hydro_generalized_force
from odin_sim.hydro.model import VehicleModel
from odin_sim.hydro.sensing.stage import (
    NoiseStream,
    SensorNoise,
    empty_noise,
    parameter_vector,
    sensed_measure,
    state_vector,
)
from odin_sim.hydro.simulator import Simulator
from odin_sim.hydro.thruster_faults import apply_faults, fault_table
from odin_sim.runs.errors import SimulationUnstableError
from odin_sim.runs.metrics.stream import merged_results, metric_accumulators
from odin_sim.runs.signals import ChunkSink, RunSignals, SignalCollector, TimeGrid

if TYPE_CHECKING:
    from odin_sim.hydro.currents import CurrentSampler
    from odin_sim.runs.config.scenario import Scenario

PROGRESS_CHUNKS = 50
"""The compiled loop is called in about this many pieces per run (progress, stability checks)."""
CHUNK_TICKS = 30_000
"""Control ticks per chunk (30 s at 1 kHz): the rows of the reused signal buffer (≈ 25 MB with
its inputs at one physics step per tick). Our choice: large enough that the per-chunk work
(inputs, sinks) is a small part of the run, small enough to bound memory."""

VELOCITY_GROUND = 0.0
"""Measurement mode: the controller is given ν over ground (an INS, a bottom-tracking DVL)."""
VELOCITY_WATER = 1.0
"""Measurement mode: ν relative to the water (a water-tracking DVL)."""


@dataclass(frozen=True)
class RunResult:
    """A finished run: its signals, the gains used, the vehicle model, and its cost [s]."""

    signals: RunSignals
    gains: object
    vehicle: VehicleModel
    wall_time_s: float


@dataclass(frozen=True)
class StreamedRun:
    """A finished :func:`run_streaming`: its metrics (``runs.metrics.stream``), the gains, the
    vehicle model, the controller's name, the time grid, and its cost [s]."""

    metrics: dict
    gains: object
    vehicle: VehicleModel
    controller: str
    grid: TimeGrid
    wall_time_s: float


class MuJoCoState(NamedTuple):
    """MuJoCo's model and data (C addresses) and the views of its arrays the loop uses."""

    model_address: int
    data_address: int
    qpos: np.ndarray
    qvel: np.ndarray
    qfrc_applied: np.ndarray
    ctrl: np.ndarray
    act: np.ndarray


class Plant(NamedTuple):
    """The vehicle's constant arrays the physics and the records read: B (6, 8) and the hydro
    coefficients (``hydro.forces``); the allocation's own are in its slot."""

    configuration: np.ndarray
    hydro_coefficients: np.ndarray


class Schedule(NamedTuple):
    """A chunk's timing and its precomputed inputs (one row per tick, resp. per physics step,
    of the chunk: row 0 is the chunk's first tick, resp. its first step)."""

    steps_per_tick: int
    dt_control: float
    time_s: np.ndarray  # (n_ticks,) [s], the run's times of the chunk's ticks
    p_d: np.ndarray  # (n_ticks, 3) [m]
    v_d: np.ndarray  # (n_ticks, 3) [m/s]
    a_d: np.ndarray  # (n_ticks, 3) [m/s²]
    current_velocity: np.ndarray  # (n_ticks · steps_per_tick, 3) [m/s] in W
    current_acceleration: np.ndarray  # (n_ticks · steps_per_tick, 3) [m/s²] in W


class ControllerSlot(NamedTuple):
    """The controller's run-constant parameter vector and its state (``control.interface``)."""

    parameters: np.ndarray
    state: np.ndarray


class SensingSlot(NamedTuple):
    """The measurement stage's parameters, state and pre-drawn noise of the chunk
    (``sensing.layout``; ``noise.offsets`` say which samples it holds); a slot is one of the
    two subclasses, which say the measurement (:func:`measure`).

    ``parameters[0]`` is the velocity mode, ``parameters[1]`` 0 (ideal: the exact state) or 1
    (realistic: sensor models and the estimator of ``sensing.stage``).
    """

    parameters: np.ndarray
    state: np.ndarray
    noise: SensorNoise


class IdealSensing(SensingSlot):
    """Ideal sensing: the exact state (:func:`measure_exact`); the noise is empty."""

    __slots__ = ()


class RealisticSensing(SensingSlot):
    """Realistic sensing: the sensor models and the estimator (:func:`measure_sensed`)."""

    __slots__ = ()


class ThrusterSlot(NamedTuple):
    """The thruster stage's parameters, the (8, 4) fault table (``thruster_faults``), and state.

    The state is empty: a fault's effect depends only on the time and the command.
    """

    parameters: np.ndarray
    state: np.ndarray


class LoopScratch(NamedTuple):
    """The records between the stages of one tick, made once per run (the lean kernels of the
    loop do not allocate, ``common.lean_kernel``) and overwritten at every tick."""

    rotation: np.ndarray  # (3, 3) R, body → W, of the true attitude
    truth: np.ndarray  # (12,) true η [m, rad] and ν over ground [m/s, rad/s]
    tick: np.ndarray  # (TICK_SIZE,) the controller's input record (control.interface)
    control_out: np.ndarray  # (OUT_SIZE,) τ [N, N m] and s; zero before the first tick
    estimate: np.ndarray  # (12,) the sensing stage's estimate of η and ν (realistic mode)
    thrust_command: np.ndarray  # (8,) [N]
    report: np.ndarray  # (REPORT_SIZE,) the allocation's expected wrench and attainability
    force: np.ndarray  # (6,) the hydrodynamic generalized force of a physics step


def allocate_scratch() -> LoopScratch:
    """Fresh inter-stage records for one run (``control_out`` zero, the rest overwritten)."""
    return LoopScratch(
        np.empty((3, 3)), np.empty(12), np.empty(TICK_SIZE), np.zeros(OUT_SIZE), np.empty(12),
        np.empty(8), np.empty(REPORT_SIZE), np.empty(6),
    )  # fmt: skip


class LoopOutputs(NamedTuple):
    """Signals written by the loop, one row per tick of the chunk (row 0: its first tick)."""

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


# --------------------------------------------------------------------------- stages


@lean_kernel
def true_state(qpos: np.ndarray, qvel: np.ndarray, R: np.ndarray, truth: np.ndarray) -> None:
    """Truth record (12,): η [m, rad] and ν over ground [m/s, rad/s]; R (3, 3) body → W."""
    quat_to_rotation(qpos[3:7], R)
    phi, theta, psi = euler_from_quat_wxyz(qpos[3:7])
    for i in range(3):
        truth[i] = qpos[i]
        truth[6 + i] = R[0, i] * qvel[0] + R[1, i] * qvel[1] + R[2, i] * qvel[2]
        truth[9 + i] = qvel[3 + i]
    truth[3], truth[4], truth[5] = phi, theta, psi


@njit(cache=True)
def measure_sensed(
    truth: np.ndarray,
    R: np.ndarray,
    current_velocity: np.ndarray,
    sensing: SensingSlot,
    estimate: np.ndarray,
    tick: np.ndarray,
) -> None:
    """Realistic sensing: the estimate of ``sensing.stage.sensed_measure`` (sensors and the
    estimator), written in ``estimate`` (12,), into the tick record."""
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
    types the call (the overload below), so a compiled loop holds only the stage it calls."""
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
    into the tick record."""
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
    """The controller's kernel on the tick record: τ and s into ``control_out``; its status."""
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
    """
    apply_faults(time_s, thrust_command, thrusters.parameters, ctrl)


@lean_kernel
def record_allocation(row: int, report: np.ndarray, out: LoopOutputs) -> None:
    """Row ``row`` of the allocation signals: expected wrench and the attainability flag."""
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
    """Row ``row`` of the signals: truth, measurement, τ, s, commands, thrusts, B·thrust."""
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


@lean_kernel
def physics_steps(
    mj: MuJoCoState, plant: Plant, schedule: Schedule, first_step: int, force: np.ndarray
) -> None:
    """``steps_per_tick`` MuJoCo steps, each with the hydrodynamic force of its step."""
    for j in range(schedule.steps_per_tick):
        hydro_generalized_force(
            mj.qpos, mj.qvel, schedule.current_velocity[first_step + j],
            schedule.current_acceleration[first_step + j], plant.hydro_coefficients, force,
        )  # fmt: skip
        for i in range(6):
            mj.qfrc_applied[i] = force[i]
        mj_step(mj.model_address, mj.data_address)


@njit(cache=True)
def closed_loop_chunk(
    kernel,  # the controller's cfunc (control.interface.KERNEL_SIGNATURE)
    controller: ControllerSlot,
    sensing: SensingSlot,
    thrusters: ThrusterSlot,
    allocation: AllocationSlot,
    mj: MuJoCoState,
    plant: Plant,
    schedule: Schedule,
    first_row: int,
    n_rows: int,
    scratch: LoopScratch,
    out: LoopOutputs,
) -> tuple[int, int]:
    """Ticks of rows ``first_row`` … ``first_row + n_rows − 1`` of the chunk's ``schedule`` and
    ``out``, each followed by its physics steps; ``scratch`` holds the records between stages.

    Returns (0, -1), or the controller's non-zero status and the row it was returned at.
    """
    # Every array the ticks use is taken out of its record here, once: inside the loop the
    # stages (lean kernels, common.lean_kernel) receive them without reference counting.
    R, truth, tick, control_out = scratch.rotation, scratch.truth, scratch.tick, scratch.control_out
    thrust_command, report, force = scratch.thrust_command, scratch.report, scratch.force
    estimate, current_velocity = scratch.estimate, schedule.current_velocity
    qpos, qvel, ctrl, act = mj.qpos, mj.qvel, mj.ctrl, mj.act
    configuration = plant.configuration
    for k in range(first_row, first_row + n_rows):
        step = k * schedule.steps_per_tick
        true_state(qpos, qvel, R, truth)
        measure(truth, R, current_velocity, step, sensing, estimate, tick)  # by the slot's type
        reference(schedule, k, tick)
        status = control_stage(kernel, controller, tick, control_out)
        if status != 0:
            return status, k
        allocation_stage(tick[TICK_TIME], control_out, allocation, thrust_command, report)
        thruster_stage(tick[TICK_TIME], thrust_command, thrusters, ctrl)
        record(k, truth, tick, control_out, thrust_command, act, configuration, out)
        record_allocation(k, report, out)
        physics_steps(mj, plant, schedule, step, force)
    return 0, -1


# --------------------------------------------------------------------------- set-up


@dataclass(frozen=True)
class PreparedRun:
    """What one run's loop reads: built once by :func:`prepare`; the inputs of each chunk come
    from :meth:`inputs`, in order (the current's sampler and the noise stream carry state)."""

    controller: Controller
    gains: object
    slot: ControllerSlot
    sensing_parameters: np.ndarray
    sensing_state: np.ndarray
    thrusters: ThrusterSlot
    allocation: AllocationSlot
    grid: TimeGrid
    steps_per_tick: int
    path: object  # the scenario's desired path (``control.reference``: ``sample(t)``)
    current: CurrentSampler
    noise: NoiseStream | None
    kernel: object = None  # what the loop calls: the controller's kernel, or a PythonKernel

    def inputs(self, first_tick: int, n_ticks: int) -> tuple[Schedule, SensingSlot]:
        """The schedule and the sensing slot of ticks ``first_tick`` … ``+ n_ticks − 1`` (each
        call must follow the previous one's ticks)."""
        time_s = self.grid.times(first_tick, n_ticks)
        p_d, v_d, a_d = self.path.sample(time_s)  # type: ignore[attr-defined]
        velocity, acceleration = self.current.next(n_ticks * self.steps_per_tick)
        schedule = Schedule(
            steps_per_tick=self.steps_per_tick,
            dt_control=self.grid.dt_s,
            time_s=time_s,
            p_d=np.ascontiguousarray(p_d),
            v_d=np.ascontiguousarray(v_d),
            a_d=np.ascontiguousarray(a_d),
            current_velocity=np.ascontiguousarray(velocity),
            current_acceleration=np.ascontiguousarray(acceleration),
        )
        parameters, state = self.sensing_parameters, self.sensing_state
        if self.noise is None:
            return schedule, IdealSensing(parameters, state, empty_noise())
        return schedule, RealisticSensing(parameters, state, self.noise.chunk(first_tick, n_ticks))


def time_grid(scenario: Scenario) -> TimeGrid:
    """The run's control ticks (known before it runs: what sinks are built with)."""
    return _timing(scenario, float(scenario.timestep_s))[1]


def _timing(scenario: Scenario, dt_physics: float) -> tuple[int, TimeGrid]:
    """Physics steps per tick, and the ticks: n = round(duration / Δt_c), Δt_c = steps × dt."""
    steps_per_tick = round(1.0 / (scenario.control_rate_hz * dt_physics))
    dt_control = steps_per_tick * dt_physics
    return steps_per_tick, TimeGrid(round(scenario.duration_s / dt_control), dt_control)


def prepare(scenario: Scenario, controller: Controller | str, simulator: Simulator) -> PreparedRun:
    """The loop's inputs for ``controller`` (a Controller or its name) on ``scenario``."""
    plugin = load_controller(controller) if isinstance(controller, str) else controller
    gains = plugin.make_gains(scenario.controller_gains.get(plugin.name, {}))
    steps_per_tick, grid = _timing(scenario, simulator.timestep)
    dt_control = grid.dt_s
    context = ControllerContext(
        nominal=nominal_model(simulator.vehicle, scenario.model_error),
        region=scenario.region.arrays(),
        dt_control=dt_control,
    )
    slot = ControllerSlot(plugin.parameter_vector(gains, context), np.zeros(plugin.state_size))
    mode = VELOCITY_WATER if scenario.velocity_feedback == "water" else VELOCITY_GROUND
    config = scenario.sensing
    rate = scenario.control_rate_hz
    noise = NoiseStream(config, scenario.seed, grid.n_samples, rate) if config.realistic else None
    setup = scenario.faults
    faults = fault_table(setup.faults)
    thrusters = ThrusterSlot(faults, np.zeros(0))
    vehicle = simulator.vehicle
    allocation = allocation_slot(
        setup.allocator, vehicle.configuration_matrix, simulator.allocation,
        vehicle.max_thrust, faults,
    )  # fmt: skip
    return PreparedRun(
        plugin, gains, slot,
        parameter_vector(config, mode, rate, vehicle.gravity, scenario.timestep_s),
        state_vector(config), thrusters, allocation, grid, steps_per_tick, scenario.path,
        simulator.current_sampler(), noise, loop_kernel(plugin),
    )  # fmt: skip


def loop_form(scenario: Scenario) -> tuple[bool, str]:
    """What chooses the compiled loop a run of ``scenario`` calls: (realistic sensing, the
    allocator's name); the slot types of :func:`prepare` follow from it."""
    return scenario.sensing.realistic, scenario.faults.allocator


def loop_argument_types(realistic: bool, allocator: str) -> tuple:
    """numba's types of :func:`closed_loop_chunk`'s arguments in a run of this loop form
    (:func:`loop_form`): the key of its compiled code, in memory and in numba's on-disk cache.

    Made from stand-in values of the same kinds as :func:`loop_arguments`' (the types depend
    on the records' kinds, dtypes and dimensions, not on their sizes or values).
    """
    vector, matrix = np.empty(2), np.empty((2, 2))
    configuration = np.empty((2, 2), order="F")  # B as VehicleModel holds it
    sensing = (RealisticSensing if realistic else IdealSensing)(vector, vector, empty_noise())
    allocation = allocation_slot(allocator, matrix, matrix, vector, matrix)
    schedule = Schedule(1, 1.0, vector, matrix, matrix, matrix, matrix, matrix)
    values = (
        ControllerSlot(vector, vector), sensing, ThrusterSlot(matrix, vector), allocation,
        MuJoCoState(0, 0, vector, vector, vector, vector, vector), Plant(configuration, vector),
        schedule, 0, 0, allocate_scratch(), allocate_outputs(1),
    )  # fmt: skip
    return (types.FunctionType(KERNEL_SIGNATURE), *(typeof(value) for value in values))


def make_simulator(scenario: Scenario, compiled: bool = True) -> Simulator:
    """A simulator for ``scenario`` at its initial pose (the current is applied by the loop)."""
    return Simulator(
        params=scenario.hydro,
        thrusters=scenario.thrusters,
        timestep=scenario.timestep_s,
        initial_eta=np.asarray(scenario.initial_eta, dtype=float),
        compiled=compiled,
        current=scenario.current,
    )


def allocate_outputs(n_ticks: int) -> LoopOutputs:
    """Zeroed signal arrays for ``n_ticks`` rows."""
    six = ("eta", "nu", "eta_measured", "nu_measured", "wrench_command", "wrench_realized")
    sizes = {name: 6 for name in six} | {"thrust_command": 8, "thrust": 8, "sliding": 6}
    sizes |= {"wrench_allocated": 6}
    arrays = {name: np.zeros((n_ticks, sizes[name])) for name in sizes}
    return LoopOutputs(**arrays, allocation_attainable=np.zeros(n_ticks))


def run(
    scenario: Scenario,
    controller: Controller | str,
    progress: Callable[[float], None] | None = None,
    compiled: bool = True,
    chunk_ticks: int | None = None,
) -> RunResult:
    """Run ``controller`` on ``scenario`` and return its full-rate signals.

    Every row is kept, so memory grows with the duration: by default the run is one chunk
    whose buffer becomes the signals (no copy); :func:`run_streaming` computes the metrics in
    bounded memory instead.

    Parameters
    ----------
    scenario : a loaded scenario (``runs.config.scenario.load_scenario``)
    controller : a ``control.interface.Controller``, or a name for
        ``control.registry.load_controller`` (installed name or ``path/file.py:NAME``)
    progress : called with the fraction done, about every 2 % of the run
    compiled : the compiled loop (True) or the plain-Python reference loop (False)
    chunk_ticks : control ticks per chunk (the signals do not depend on it); None: the
        whole run in one chunk

    Raises
    ------
    ControllerError : the controller cannot be loaded, or its kernel rejected its parameter
        or state vector
    SimulationUnstableError : MuJoCo found NaN, Inf or huge values
    """
    start = time.perf_counter()
    simulator = make_simulator(scenario, compiled=compiled)
    prepared = prepare(scenario, controller, simulator)
    collector = SignalCollector(prepared.grid)
    n = prepared.grid.n_samples
    drive(scenario, simulator, prepared, [collector], progress, compiled, chunk_ticks or n)
    return RunResult(
        collector.signals(), prepared.gains, simulator.vehicle, time.perf_counter() - start
    )


def run_streaming(
    scenario: Scenario,
    controller: Controller | str,
    sinks: Sequence[ChunkSink] = (),
    progress: Callable[[float], None] | None = None,
    compiled: bool = True,
    chunk_ticks: int = CHUNK_TICKS,
) -> StreamedRun:
    """Run ``controller`` on ``scenario`` in bounded memory: the metrics as the run goes.

    The metrics are those of ``runs.metrics.run_metrics.compute_metrics`` on the whole run's
    signals,
    computed chunk by chunk by ``runs.metrics.stream.metric_accumulators`` (equal to them to
    1e-12 relative, bit for bit where a figure is a max, a count or a crossing time). Every
    chunk also goes to ``sinks`` (e.g. ``runs.outputs.record_spool.RecordSpool`` for the recording),
    after the metric accumulators. Parameters and errors as :func:`run`.
    """
    start = time.perf_counter()
    simulator = make_simulator(scenario, compiled=compiled)
    prepared = prepare(scenario, controller, simulator)
    accumulators = metric_accumulators(scenario, prepared.grid)
    drive(scenario, simulator, prepared, [*accumulators, *sinks], progress, compiled, chunk_ticks)
    return StreamedRun(
        merged_results(accumulators), prepared.gains, simulator.vehicle,
        prepared.controller.name, prepared.grid, time.perf_counter() - start,
    )  # fmt: skip


def drive(
    scenario: Scenario,
    simulator: Simulator,
    prepared: PreparedRun,
    sinks: Sequence[ChunkSink],
    progress: Callable[[float], None] | None,
    compiled: bool,
    chunk_ticks: int,
) -> None:
    """The run, chunk by chunk: inputs, the loop over the chunk's ticks, the chunk to ``sinks``."""
    n = prepared.grid.n_samples
    chunk_ticks = max(1, min(int(chunk_ticks), n))
    out = allocate_outputs(chunk_ticks)
    scratch = allocate_scratch()
    loop = _compiled_chunk if compiled else _reference_chunk
    piece = max(1, -(-n // PROGRESS_CHUNKS))  # ticks per call of the loop
    name = prepared.controller.name
    for first in range(0, n, chunk_ticks):
        count = min(chunk_ticks, n - first)
        schedule, sensing = prepared.inputs(first, count)
        with timers_off():  # MuJoCo's profiling timers: ≈ 1 µs per step, never read
            for row in range(0, count, piece):
                rows = min(piece, count - row)
                status, at = loop(simulator, prepared, schedule, sensing, row, rows, scratch, out)
                if status != 0:
                    raise _kernel_error(prepared, status, first + at)
                _check_stable(simulator, name, first + row + rows, schedule.dt_control)
                if progress is not None:
                    progress(min(1.0, (first + row + rows) / n))
        chunk = chunk_signals(scenario, prepared, schedule, out, first, count)
        for sink in sinks:
            sink.update(chunk)


def chunk_signals(
    scenario: Scenario,
    prepared: PreparedRun,
    schedule: Schedule,
    out: LoopOutputs,
    first: int,
    count: int,
) -> RunSignals:
    """The chunk's rows as RunSignals (views of ``out``'s first ``count`` rows)."""
    region = scenario.region if prepared.controller.tracks_region else None
    region_radius = np.nan if region is None else float(region.bounding_radius_m)
    rows = slice(0, count)
    eta, nu_measured = out.eta[rows], out.nu_measured[rows]
    current = schedule.current_velocity[:: schedule.steps_per_tick][:count]
    return RunSignals(
        time_s=schedule.time_s,
        eta=eta,
        nu=out.nu[rows],
        position_desired=schedule.p_d,
        position_error=eta[:, :3] - schedule.p_d,
        wrench_command=out.wrench_command[rows],
        wrench_realized=out.wrench_realized[rows],
        thrust_command=out.thrust_command[rows],
        thrust=out.thrust[rows],
        current=current,
        sliding=out.sliding[rows],
        region_radius_m=region_radius,
        perturbation_window_s=tuple(scenario.perturbation_window_s),
        eta_measured=out.eta_measured[rows],
        nu_measured=nu_measured,
        region=region,
        wrench_allocated=out.wrench_allocated[rows],
        allocation_attainable=out.allocation_attainable[rows],
        fault_onset_s=scenario.faults.first_fault_s,
        nu_measured_truth=(
            nu_measured  # ideal sensing: the measurement is its own truth
            if prepared.sensing_parameters[1] == 0.0
            else measured_truth(eta, out.nu[rows], current, scenario.velocity_feedback == "water")
        ),
        first_row=first,
    )


def measured_truth(eta: np.ndarray, nu: np.ndarray, current: np.ndarray, water: bool) -> np.ndarray:
    """The true value of what the controller measures: ν, or ν − [Rᵀ V_c; 0] for "water"."""
    truth = nu.copy()
    if water:
        R = rotation_matrices(eta[:, 3], eta[:, 4], eta[:, 5])
        truth[:, :3] -= np.einsum("nji,nj->ni", R, current)
    return truth


def _kernel_error(prepared: PreparedRun, status: int, tick: int) -> BaseException:
    failed = failure_error(prepared.kernel, tick, prepared.grid.dt_s)  # a plain-Python tick's
    if failed is not None:
        return failed
    what = {
        KERNEL_BAD_PARAMETERS: f"parameter vector (length {prepared.slot.parameters.shape[0]})",
        KERNEL_BAD_STATE: f"state vector (length {prepared.slot.state.shape[0]})",
    }.get(status, f"inputs (status {status})")
    code = "tick" if prepared.controller.is_python else "kernel"
    return ControllerError(
        f"controller {prepared.controller.name!r}: its {code} rejected its {what} at tick "
        f"{tick}: the declaration (gains, parameters, state_size) does not match the {code}"
    )


_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def _check_stable(simulator: Simulator, controller: str, ticks_done: int, dt: float) -> None:
    """Raise if MuJoCo flagged a NaN/Inf/huge state or control since the run started.

    MuJoCo resets the state and carries on after such a warning; the signals would then look
    like a (wrong) result.
    """
    data = simulator.data
    flagged = [w for w in _INSTABILITY_WARNINGS if data.warning[w].number > 0]
    if flagged or not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        names = ", ".join(mujoco.mjtWarning(w).name for w in flagged) or "non-finite state"
        raise SimulationUnstableError(
            f"{controller}: the simulation became unstable before t = {ticks_done * dt:.3f} s "
            f"({names}: MuJoCo found NaN, Inf or huge values); check the gains, thrust limit "
            "and time step"
        )


def _compiled_chunk(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    sensing: SensingSlot,
    first: int,
    count: int,
    scratch: LoopScratch,
    out: LoopOutputs,
) -> tuple[int, int]:
    with guarded(prepared.kernel):  # a plain-Python tick: no exception lost in ctypes
        status, row = closed_loop_chunk(
            *loop_arguments(simulator, prepared, schedule, sensing, first, count, scratch, out)
        )
    return settled(prepared.kernel, status, row, first + count - 1)


def loop_arguments(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    sensing: SensingSlot,
    first: int,
    count: int,
    scratch: LoopScratch,
    out: LoopOutputs,
) -> tuple:
    """The arguments of :func:`closed_loop_chunk` for rows ``first`` … ``first + count − 1``."""
    model_address, data_address = addresses(simulator.model, simulator.data)
    data = simulator.data
    mj = MuJoCoState(
        model_address, data_address, data.qpos, data.qvel, data.qfrc_applied, data.ctrl, data.act
    )
    vehicle = simulator.vehicle
    plant = Plant(vehicle.configuration_matrix, simulator.coefficients)
    return (
        prepared.kernel, prepared.slot, sensing, prepared.thrusters,
        prepared.allocation, mj, plant, schedule, first, count, scratch, out,
    )  # fmt: skip


def _reference_chunk(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    sensing: SensingSlot,
    first: int,
    count: int,
    scratch: LoopScratch,
    out: LoopOutputs,
) -> tuple[int, int]:
    """The same stages as plain Python over the simulator's callback path.

    Its records between stages are fresh arrays at every tick, not ``scratch`` (unused here):
    a compiled stage that read a record left over from the previous tick would differ.
    """
    del scratch
    data = simulator.data
    first_step = simulator.steps_taken - first * schedule.steps_per_tick  # the chunk's step 0
    configuration = simulator.vehicle.configuration_matrix
    kernel = prepared.kernel  # a plain-Python tick: through the same guard as the callback
    tick_function = (
        kernel.call if isinstance(kernel, PythonKernel) else interpreted(prepared.controller.tick)
    )
    parameters, state = prepared.slot
    for k in range(first, first + count):
        step = k * schedule.steps_per_tick
        assert simulator.steps_taken == first_step + step
        R = np.empty((3, 3))
        truth = np.empty(12)
        tick = np.empty(TICK_SIZE)
        control_out = np.zeros(OUT_SIZE)
        thrust_command = np.empty(8)
        report = np.empty(REPORT_SIZE)
        estimate = np.empty(12)
        interpreted(true_state)(data.qpos, data.qvel, R, truth)
        measure(truth, R, schedule.current_velocity, step, sensing, estimate, tick)
        interpreted(reference)(schedule, k, tick)
        status = tick_function(parameters, state, tick, control_out)
        if status != 0:
            return status, k
        allocation_stage(
            tick[TICK_TIME], control_out[0:6], prepared.allocation, thrust_command, report
        )
        interpreted(thruster_stage)(tick[TICK_TIME], thrust_command, prepared.thrusters, data.ctrl)
        interpreted(record)(
            k, truth, tick, control_out, thrust_command, data.act, configuration, out
        )
        interpreted(record_allocation)(k, report, out)
        simulator.step(schedule.steps_per_tick)
    return 0, -1
