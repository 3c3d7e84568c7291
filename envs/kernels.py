"""The compiled agent step: one control tick of the closed loop, cut where the agent acts.

``runs.loop.closed_loop.closed_loop_chunk`` runs, per tick k: true state, measurement and
reference (the tick record), then the controller, the allocation, the thrusters, the record of
row k and the physics steps to tick k + 1. An agent step is the same sequence cut after the
tick record, so that the agent sees tick k's measurement before it acts:

- :func:`observe` (at reset, and at a chunk's first tick): true state, measurement, reference
  of tick k, and the observation made from them;
- :func:`act`: the agent's controller (``envs.agent.AGENT``), the allocation, the thrusters,
  the record of row k and the physics steps, then :func:`observe` of tick k + 1 when it lies in
  the chunk (else :data:`NEEDS_INPUTS`: the caller fetches the next chunk's inputs and
  observes).

Every stage is the loop's own function (imported from ``runs.loop.closed_loop``), called on
the loop's own records, so an episode of constant actions is a ``run`` of the constant
controller bit for bit (tested). :func:`fleet_act` steps N vehicles in one call, in parallel
(numba ``prange``; each vehicle its own MuJoCo model and data, MuJoCo's C ``mj_step`` runs
without the GIL).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, njit, prange, types
from numba.extending import intrinsic, overload

from odin_sim.control.interface import TICK_ETA, TICK_NU, TICK_P_D, TICK_V_D
from odin_sim.control.kinematics import rotation_matrix_into
from odin_sim.envs.agent import DirectThrustSlot  # also registers its allocation stage
from odin_sim.hydro.fault_allocation import BlindAllocationSlot, allocation_stage
from odin_sim.hydro.sensing.stage import SensorNoise
from odin_sim.runs.loop.closed_loop import (
    ControllerSlot,
    IdealSensing,
    LoopOutputs,
    LoopScratch,
    MuJoCoState,
    Plant,
    Schedule,
    control_stage,
    measure,
    physics_steps,
    record,
    record_allocation,
    reference,
    thruster_stage,
    true_state,
)

OBSERVATION_SIZE = 18
"""Observation: measured η (6) [m, rad], measured ν (6) [m/s, rad/s], Rᵀ(p_d − p) (3) [m],
v_d (3) [m/s] in W (``envs.spaces``)."""
MEASURE_SIZE = 5
"""Per step, for the reward: true p − p_d (3) [m] at the observed tick, the wrench effort
Σ(τ_i/τ_max,i)²/6 [-] and the thrust effort Σ(u_k/u_max,k)²/8 [-] of the tick acted on."""
NEEDS_INPUTS = -1
"""Status of :func:`act`: acted, but the next tick is in the next chunk (observe after it)."""
UNSTABLE = -2
"""Status of :func:`act`: MuJoCo's state is not finite after the physics steps."""


class AgentIO(NamedTuple):
    """What the agent step exchanges with Python besides the loop's records."""

    limits: np.ndarray  # (14,) τ_max (6) [N, N m], u_max (8) [N]
    observation: np.ndarray  # (OBSERVATION_SIZE,)
    measures: np.ndarray  # (MEASURE_SIZE,)


@njit(cache=True, _nrt=False)
def observation_into(tick: np.ndarray, R: np.ndarray, observation: np.ndarray) -> None:
    """The observation (:data:`OBSERVATION_SIZE`) from the tick record; ``R`` (3, 3) work."""
    eta = tick[TICK_ETA : TICK_ETA + 6]
    rotation_matrix_into(eta[3], eta[4], eta[5], R)
    for i in range(6):
        observation[i] = eta[i]
        observation[6 + i] = tick[TICK_NU + i]
    for i in range(3):
        error = 0.0
        for j in range(3):
            error += R[j, i] * (tick[TICK_P_D + j] - eta[j])
        observation[12 + i] = error
        observation[15 + i] = tick[TICK_V_D + i]


@njit(cache=True)
def observe(
    sensing, mj: MuJoCoState, schedule: Schedule, row: int, scratch: LoopScratch, io: AgentIO
) -> None:
    """Tick ``row``'s record (true state, measurement, reference) and the agent's observation."""
    R, truth, tick = scratch.rotation, scratch.truth, scratch.tick
    true_state(mj.qpos, mj.qvel, R, truth)
    step = row * schedule.steps_per_tick
    measure(truth, R, schedule.current_velocity, step, sensing, scratch.estimate, tick)
    reference(schedule, row, tick)
    for i in range(3):
        io.measures[i] = truth[i] - schedule.p_d[row, i]
    observation_into(tick, R, io.observation)  # R is not read again before the next tick


@njit(cache=True)
def act(
    kernel,
    controller: ControllerSlot,
    sensing,
    thrusters,
    allocation,
    mj: MuJoCoState,
    plant: Plant,
    schedule: Schedule,
    row: int,
    scratch: LoopScratch,
    out: LoopOutputs,
    io: AgentIO,
) -> int:
    """The rest of tick ``row`` with the agent's action (in ``controller.parameters``), its
    physics steps, and :func:`observe` of tick ``row + 1`` if it is in the chunk.

    Returns 0, :data:`NEEDS_INPUTS`, :data:`UNSTABLE`, or the kernel's non-zero status.
    """
    truth, tick, control_out = scratch.truth, scratch.tick, scratch.control_out
    thrust_command, report = scratch.thrust_command, scratch.report
    status = control_stage(kernel, controller, tick, control_out)
    if status != 0:
        return status
    allocation_stage(tick[0], control_out, allocation, thrust_command, report)
    thruster_stage(tick[0], thrust_command, thrusters, mj.ctrl)
    record(row, truth, tick, control_out, thrust_command, mj.act, plant.configuration, out)
    record_allocation(row, report, out)
    physics_steps(mj, plant, schedule, row * schedule.steps_per_tick, scratch.force)
    wrench, power = 0.0, 0.0
    for i in range(6):
        wrench += (control_out[i] / io.limits[i]) ** 2
    for k in range(8):
        power += (mj.act[k] / io.limits[6 + k]) ** 2
    io.measures[3] = wrench / 6.0
    io.measures[4] = power / 8.0
    for value in mj.qpos:
        if not math.isfinite(value):
            return UNSTABLE
    for value in mj.qvel:
        if not math.isfinite(value):
            return UNSTABLE
    if row + 1 >= schedule.time_s.shape[0]:
        return NEEDS_INPUTS
    observe(sensing, mj, schedule, row + 1, scratch, io)
    return 0


# --------------------------------------------------------------------------- N vehicles


@intrinsic
def _as_pointer(typingctx, address):
    """An int64 address as a float64 pointer (for ``carray`` over MuJoCo's arrays)."""
    signature = types.CPointer(types.float64)(types.int64)

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.DoubleType()))

    return signature, codegen


@intrinsic
def _as_int32_pointer(typingctx, address):
    """An int64 address as an int32 pointer (MuJoCo's warning counters)."""
    signature = types.CPointer(types.int32)(types.int64)

    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.IntType(32)))

    return signature, codegen


MJ_ARRAYS = ("qpos", "qvel", "qfrc_applied", "ctrl", "act")
"""The MuJoCo arrays of a vehicle the fleet kernel reads (columns 2 … 6 of ``Fleet.mujoco``;
column 7 is the address of ``warning[0].number``)."""
UNSTABLE_WARNINGS = (5, 4, 3, 6)
"""MuJoCo's mjWARN_BADQACC, BADQVEL, BADQPOS, BADCTRL (``mjtWarning``): the warnings that mean
an unstable simulation (``runs.loop.closed_loop``'s check); ``mjWarningStat`` is two int32,
so warning k's count is int32 number 2k from ``warning[0].number``."""


class Fleet(NamedTuple):
    """N vehicles' records, stacked along the first axis (vehicle i is row i of each)."""

    mujoco: np.ndarray  # (N, 8) int64: model, data, the addresses of MJ_ARRAYS, warnings
    sizes: np.ndarray  # (5,) int64: lengths of MJ_ARRAYS
    parameters: np.ndarray  # (N, 14) the agents' parameter vectors
    controller_state: np.ndarray  # (N, 0)
    time_s: np.ndarray  # (N, C)
    p_d: np.ndarray  # (N, C, 3)
    v_d: np.ndarray  # (N, C, 3)
    a_d: np.ndarray  # (N, C, 3)
    current_velocity: np.ndarray  # (N, C · steps, 3)
    current_acceleration: np.ndarray  # (N, C · steps, 3)
    rows: np.ndarray  # (N,) int64: each vehicle's row in its chunk
    lengths: np.ndarray  # (N,) int64: each vehicle's chunk length (ticks)
    rotation: np.ndarray  # (N, 3, 3) … the LoopScratch fields, stacked
    truth: np.ndarray
    tick: np.ndarray
    control_out: np.ndarray
    estimate: np.ndarray
    thrust_command: np.ndarray
    report: np.ndarray
    force: np.ndarray
    out_eta: np.ndarray  # (N, C, 6) … the LoopOutputs fields, stacked
    out_nu: np.ndarray
    out_eta_measured: np.ndarray
    out_nu_measured: np.ndarray
    out_wrench_command: np.ndarray
    out_wrench_realized: np.ndarray
    out_thrust_command: np.ndarray
    out_thrust: np.ndarray
    out_sliding: np.ndarray
    out_wrench_allocated: np.ndarray
    out_allocation_attainable: np.ndarray  # (N, C)
    observation: np.ndarray  # (N, OBSERVATION_SIZE)
    measures: np.ndarray  # (N, MEASURE_SIZE)
    status: np.ndarray  # (N,) int64: act's status of the last call
    active: np.ndarray  # (N,) bool: the vehicles to step


@njit(cache=True)
def _vehicle(fleet: Fleet, i: int, steps_per_tick: int, dt_control: float):
    """Vehicle ``i``'s records, as the single-vehicle kernels take them (views of row i)."""
    address = fleet.mujoco[i]
    sizes = fleet.sizes
    mj = MuJoCoState(
        address[0], address[1],
        carray(_as_pointer(address[2]), (sizes[0],)),
        carray(_as_pointer(address[3]), (sizes[1],)),
        carray(_as_pointer(address[4]), (sizes[2],)),
        carray(_as_pointer(address[5]), (sizes[3],)),
        carray(_as_pointer(address[6]), (sizes[4],)),
    )  # fmt: skip
    n = fleet.lengths[i]
    schedule = Schedule(
        steps_per_tick, dt_control, fleet.time_s[i, :n], fleet.p_d[i], fleet.v_d[i],
        fleet.a_d[i], fleet.current_velocity[i], fleet.current_acceleration[i],
    )  # fmt: skip
    scratch = LoopScratch(
        fleet.rotation[i], fleet.truth[i], fleet.tick[i], fleet.control_out[i],
        fleet.estimate[i], fleet.thrust_command[i], fleet.report[i], fleet.force[i],
    )  # fmt: skip
    out = LoopOutputs(
        fleet.out_eta[i], fleet.out_nu[i], fleet.out_eta_measured[i], fleet.out_nu_measured[i],
        fleet.out_wrench_command[i], fleet.out_wrench_realized[i], fleet.out_thrust_command[i],
        fleet.out_thrust[i], fleet.out_sliding[i], fleet.out_wrench_allocated[i],
        fleet.out_allocation_attainable[i],
    )  # fmt: skip
    controller = ControllerSlot(fleet.parameters[i], fleet.controller_state[i])
    return mj, schedule, scratch, out, controller


def vehicle_allocation(allocation, parameters: np.ndarray):
    """A vehicle's allocation slot in the fleet: the shared blind slot, or a
    :class:`envs.agent.DirectThrustSlot` over the vehicle's own parameter vector."""
    if isinstance(allocation, DirectThrustSlot):
        return allocation._replace(controller_parameters=parameters)
    return allocation


@overload(vehicle_allocation)
def _vehicle_allocation(allocation, parameters):
    if getattr(allocation, "instance_class", None) is DirectThrustSlot:

        def direct(allocation, parameters):
            return DirectThrustSlot(allocation.configuration, allocation.max_thrust, parameters)

        return direct
    if getattr(allocation, "instance_class", None) is BlindAllocationSlot:
        return lambda allocation, parameters: allocation
    return None


@njit(cache=True, parallel=True)
def fleet_act(
    kernel,
    fleet: Fleet,
    sensing_parameters: np.ndarray,
    sensing_state: np.ndarray,
    noise: tuple,
    thrusters,
    allocation,
    plant: Plant,
    steps_per_tick: int,
    dt_control: float,
    limits: np.ndarray,
    status: np.ndarray,
) -> None:
    """:func:`act` for every active vehicle of ``fleet``, in parallel.

    Statuses go into ``status`` (``fleet.status``, passed on its own: numba 0.68's parallel
    loop loses writes to an array taken from a record inside the loop; the test of the vector
    environment against the single one fails then). Ideal sensing (its slot, made from its
    parameters and the empty ``noise`` arrays, holds no state) and the blind allocation or the
    agent's thrusts: the vehicles share those slots. numba's parallel loop takes records of
    arrays, not records of records, so the sensing slot is made inside the loop's body.
    """
    for i in prange(fleet.rows.shape[0]):
        if fleet.active[i]:
            status[i] = _fleet_vehicle_act(
                i, kernel, fleet, sensing_parameters, sensing_state, noise, thrusters,
                allocation, plant, steps_per_tick, dt_control, limits,
            )  # fmt: skip


@njit(cache=True)
def fleet_act_serial(
    kernel,
    fleet: Fleet,
    sensing_parameters: np.ndarray,
    sensing_state: np.ndarray,
    noise: tuple,
    thrusters,
    allocation,
    plant: Plant,
    steps_per_tick: int,
    dt_control: float,
    limits: np.ndarray,
    status: np.ndarray,
) -> None:
    """:func:`fleet_act` on the calling thread (one vehicle, or one numba thread: no
    thread-pool hand-off, which costs milliseconds on a loaded machine)."""
    for i in range(fleet.rows.shape[0]):
        if fleet.active[i]:
            status[i] = _fleet_vehicle_act(
                i, kernel, fleet, sensing_parameters, sensing_state, noise, thrusters,
                allocation, plant, steps_per_tick, dt_control, limits,
            )  # fmt: skip


@njit(cache=True)
def _fleet_vehicle_act(
    i: int,
    kernel,
    fleet: Fleet,
    sensing_parameters: np.ndarray,
    sensing_state: np.ndarray,
    noise: tuple,
    thrusters,
    allocation,
    plant: Plant,
    steps_per_tick: int,
    dt_control: float,
    limits: np.ndarray,
) -> int:
    """:func:`act` of vehicle ``i`` of the fleet (the body of :func:`fleet_act`'s loop, a
    function of its own: numba's parallel loop is kept to the loop itself)."""
    imu, ahrs, dvl, depth, usbl, init, offsets = noise
    sensing = IdealSensing(
        sensing_parameters, sensing_state, SensorNoise(imu, ahrs, dvl, depth, usbl, init, offsets)
    )
    mj, schedule, scratch, out, controller = _vehicle(fleet, i, steps_per_tick, dt_control)
    io = AgentIO(limits, fleet.observation[i], fleet.measures[i])
    own = vehicle_allocation(allocation, fleet.parameters[i])
    status = act(
        kernel, controller, sensing, thrusters, own, mj, plant, schedule, fleet.rows[i],
        scratch, out, io,
    )  # fmt: skip
    warnings = carray(_as_int32_pointer(fleet.mujoco[i, 7]), (14,))  # 7 mjWarningStat
    for k in UNSTABLE_WARNINGS:
        if warnings[2 * k] > 0 and (status == 0 or status == NEEDS_INPUTS):
            return UNSTABLE
    return status
