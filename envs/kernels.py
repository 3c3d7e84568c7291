"""The compiled agent step: one control tick of the closed loop, cut where the agent acts.

The closed loop runs, per tick k, the stage list ``runs.loop.pipeline.STAGES``: true state,
measurement and reference (the tick record), then the controller, the allocation, the
thrusters, the record of row k and the physics steps to tick k + 1. An agent step is that
list cut after :data:`OBSERVED_AFTER` (``runs.loop.driver.split_loop``: the tick record is
complete), so that the agent sees tick k's measurement before it acts. Nothing here restates
the order of the stages; a stage added to the list runs in the environments too:

- :func:`observe` (at reset, and at a chunk's first tick): the first part of tick k, and the
  observation made from its records;
- :func:`act`: the rest of tick k with the agent's controller (``envs.agent.AGENT``), then
  :func:`observe` of tick k + 1 when it lies in the chunk (else :data:`NEEDS_INPUTS`: the
  caller fetches the next chunk's inputs and observes).

Both parts are the loop's own compiled chunk function (one tick of it), on the loop's own
records and slots, so an episode of constant actions is a ``run`` of the constant controller
bit for bit (tested). :func:`fleet_act` steps N vehicles in one call, in parallel (numba
``prange``; each vehicle its own MuJoCo model and data, MuJoCo's C ``mj_step`` runs without
the GIL).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from llvmlite import ir
from numba import carray, njit, prange, types
from numba.extending import intrinsic, overload

from odin_sim.control.interface import TICK_ETA, TICK_NU, TICK_P_D, TICK_V_D
from odin_sim.control.kinematics import rotation_matrix_into
from odin_sim.envs.agent import DirectThrustSlot  # also registers its allocation stage
from odin_sim.hydro.fault_allocation import BlindAllocationSlot
from odin_sim.hydro.sensing.stage import SensorNoise
from odin_sim.hydro.stepping import MuJoCoState
from odin_sim.runs.loop.driver import loop_of, split_loop
from odin_sim.runs.loop.records import (
    ControllerSlot,
    IdealSensing,
    LoopOutputs,
    Plant,
    Schedule,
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

OBSERVED_AFTER = "reference"
"""The stage after which the agent observes and acts (the tick record is then complete)."""
LOOP = loop_of()
"""The closed loop of ``runs.loop.pipeline.STAGES``: its records, slots and their order."""
_OBSERVED, _ACTED = split_loop(OBSERVED_AFTER)
observed_part = _OBSERVED.compiled
"""The stages of a tick up to :data:`OBSERVED_AFTER` (the loop's chunk function, compiled)."""
acted_part = _ACTED.compiled
"""The stages of a tick after :data:`OBSERVED_AFTER`."""
pack_slots = LOOP.pack_slots
"""The loop's slots tuple from the slots by name (``runs.loop.driver.Loop.pack_slots``)."""
_RECORD = {name: k for k, name in enumerate(LOOP.records)}
_ROTATION, _TRUTH, _TICK = _RECORD["rotation"], _RECORD["truth"], _RECORD["tick"]
_CONTROL_OUT = _RECORD["control_out"]
_NO_DIAGNOSTICS = ()


class AgentIO(NamedTuple):
    """What the agent step exchanges with Python besides the loop's records.

    Attributes
    ----------
    limits : np.ndarray
        (14,) τ_max (6) [N, N m], then u_max (8) [N].
    observation : np.ndarray
        (:data:`OBSERVATION_SIZE`,) the observation (units there).
    measures : np.ndarray
        (:data:`MEASURE_SIZE`,) the reward's measures (units there).
    """

    limits: np.ndarray
    observation: np.ndarray
    measures: np.ndarray


def rows_of(arrays: Any, i: int) -> Any:
    """Row ``i`` of each array of ``arrays`` (a tuple or a NamedTuple of arrays), as the same
    kind of tuple: one vehicle's records among the fleet's stacked ones (views, no copy).

    Parameters
    ----------
    arrays : tuple or NamedTuple of np.ndarray
        Arrays of one first dimension, N [vehicles].
    i : int
        The row [vehicle].

    Returns
    -------
    tuple or NamedTuple of np.ndarray
        ``arrays[k][i]`` for each k, of the type of ``arrays``.
    """
    views = [array[i] for array in arrays]
    return type(arrays)(*views) if hasattr(arrays, "_fields") else tuple(views)


@overload(rows_of)
def _rows_of(arrays, i):
    """numba's :func:`rows_of`: one ``arrays[k][i]`` per item (a heterogeneous tuple is
    indexed by constants only), made for the tuple's length."""
    items = "".join(f"arrays[{k}][i], " for k in range(len(arrays.types)))
    kind = getattr(arrays, "instance_class", None)
    namespace: dict[str, object] = {"kind": kind}
    made = f"kind({items})" if kind is not None else f"({items})"
    exec(f"def rows(arrays, i):\n    return {made}\n", namespace)
    return namespace["rows"]


@njit(cache=True, _nrt=False)
def observation_into(tick: np.ndarray, R: np.ndarray, observation: np.ndarray) -> None:
    """The observation (:data:`OBSERVATION_SIZE`) from the tick record; ``R`` (3, 3) work.

    Parameters
    ----------
    tick : np.ndarray
        The tick record (``control.interface.TICK_SIZE``,): measured η [m, rad] and ν [m/s,
        rad/s], p_d [m], v_d [m/s].
    R : np.ndarray
        (3, 3) work array, overwritten with the measured attitude's rotation body → W.
    observation : np.ndarray
        (:data:`OBSERVATION_SIZE`,) written: η, ν, Rᵀ(p_d − p) [m], v_d [m/s].

    Returns
    -------
    None
    """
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


@njit(cache=True, _nrt=True)
def observe(
    kernel,
    slots: tuple,
    mj: MuJoCoState,
    plant: Plant,
    schedule: Schedule,
    row: int,
    records: tuple,
    out: LoopOutputs,
    io: AgentIO,
) -> None:
    """The stages of tick ``row`` up to :data:`OBSERVED_AFTER`, and the agent's observation.

    Parameters
    ----------
    kernel : the agent's controller kernel (``envs.agent.AGENT_KERNEL``)
    slots : tuple
        The loop's slots (``runs.loop.driver.Loop.slot_names``' order).
    mj : MuJoCoState
        The vehicle's MuJoCo state (``hydro.stepping.mujoco_state``).
    plant : Plant
        B (6, 8) and the hydro coefficients.
    schedule : Schedule
        The chunk's timing and inputs.
    row : int
        The tick's row of the chunk.
    records : tuple
        The loop's records between its stages (``Loop.allocate_records``).
    out : LoopOutputs
        The chunk's signal rows.
    io : AgentIO
        Written: the observation, and the true position error p − p_d (3,) [m] into
        ``measures[0:3]``.

    Returns
    -------
    None
    """
    observed_part(kernel, slots, mj, plant, schedule, row, 1, records, out, _NO_DIAGNOSTICS)
    truth, tick, R = records[_TRUTH], records[_TICK], records[_ROTATION]
    for i in range(3):
        io.measures[i] = truth[i] - schedule.p_d[row, i]
    observation_into(tick, R, io.observation)  # R is not read again before the next tick


@njit(cache=True, _nrt=True)
def act(
    kernel,
    slots: tuple,
    mj: MuJoCoState,
    plant: Plant,
    schedule: Schedule,
    row: int,
    records: tuple,
    out: LoopOutputs,
    io: AgentIO,
) -> int:
    """The rest of tick ``row`` with the agent's action (in the controller slot's parameters),
    its physics steps, and :func:`observe` of tick ``row + 1`` if it is in the chunk.

    Parameters
    ----------
    kernel, slots, mj, plant, schedule, row, records, out : as :func:`observe`
    io : AgentIO
        Read: the limits τ_max [N, N m] and u_max [N]; written: the efforts [-] into
        ``measures[3:5]``, and the next observation.

    Returns
    -------
    int
        0, :data:`NEEDS_INPUTS`, :data:`UNSTABLE`, or the kernel's non-zero status.
    """
    status, _ = acted_part(
        kernel, slots, mj, plant, schedule, row, 1, records, out, _NO_DIAGNOSTICS
    )
    if status != 0:
        return status
    control_out = records[_CONTROL_OUT]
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
    observe(kernel, slots, mj, plant, schedule, row + 1, records, out, io)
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
an unstable simulation (``runs.loop.driver``'s check); ``mjWarningStat`` is two int32,
so warning k's count is int32 number 2k from ``warning[0].number``."""


class Fleet(NamedTuple):
    """N vehicles' arrays besides the loop's records, stacked along the first axis (vehicle i
    is row i of each). The loop's records and signal rows, stacked the same way, are passed
    beside it (numba's parallel loop takes records of arrays, not records of records).

    Attributes
    ----------
    mujoco : np.ndarray
        (N, 8) int64: model, data, the addresses of :data:`MJ_ARRAYS`, and of the warnings.
    sizes : np.ndarray
        (5,) int64: the lengths of :data:`MJ_ARRAYS`.
    parameters : np.ndarray
        (N, 14) the agents' parameter vectors: τ [N, N m], u [N].
    controller_state : np.ndarray
        (N, 0) the agents' (empty) states.
    time_s : np.ndarray
        (N, C) the chunk's tick times [s].
    p_d, v_d, a_d : np.ndarray
        (N, C, 3) the reference [m, m/s, m/s²] in W.
    current_velocity, current_acceleration : np.ndarray
        (N, C · steps, 3) the water's velocity [m/s] and its derivative [m/s²] in W.
    rows : np.ndarray
        (N,) int64: each vehicle's row in its chunk.
    lengths : np.ndarray
        (N,) int64: each vehicle's chunk length [ticks].
    observation : np.ndarray
        (N, :data:`OBSERVATION_SIZE`).
    measures : np.ndarray
        (N, :data:`MEASURE_SIZE`).
    status : np.ndarray
        (N,) int64: :func:`act`'s status of the last call.
    active : np.ndarray
        (N,) bool: the vehicles to step.
    """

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
    observation: np.ndarray  # (N, OBSERVATION_SIZE)
    measures: np.ndarray  # (N, MEASURE_SIZE)
    status: np.ndarray  # (N,) int64: act's status of the last call
    active: np.ndarray  # (N,) bool: the vehicles to step


@njit(cache=True, _nrt=True)
def _vehicle(fleet: Fleet, i: int, steps_per_tick: int, dt_control: float):
    """Vehicle ``i``'s MuJoCo state, schedule and controller slot, as the single-vehicle
    kernels take them (views of row i)."""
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
    controller = ControllerSlot(fleet.parameters[i], fleet.controller_state[i])
    return mj, schedule, controller


def vehicle_allocation(allocation: Any, parameters: np.ndarray) -> Any:
    """A vehicle's allocation slot in the fleet: the shared blind slot, or a
    :class:`envs.agent.DirectThrustSlot` over the vehicle's own parameter vector.

    Parameters
    ----------
    allocation : BlindAllocationSlot or DirectThrustSlot
        The fleet's shared slot.
    parameters : np.ndarray
        (14,) the vehicle's agent parameter vector: τ [N, N m], u [N].

    Returns
    -------
    BlindAllocationSlot or DirectThrustSlot
        The vehicle's slot.
    """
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


@njit(cache=True, parallel=True, _nrt=True)
def fleet_act(
    kernel,
    fleet: Fleet,
    records: tuple,
    out: LoopOutputs,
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
    arrays, not records of records, so the slots are made inside the loop's body.

    Parameters
    ----------
    kernel : the agent's controller kernel (``envs.agent.AGENT_KERNEL``)
    fleet : Fleet
        The vehicles' arrays; ``fleet.active`` says which to step.
    records : tuple
        The loop's records, each stacked (N, *shape) (``envs.vehicle.allocate_stacked``).
    out : LoopOutputs
        The chunk's signal rows, each stacked (N, C, k).
    sensing_parameters, sensing_state : np.ndarray
        The shared ideal sensing slot's vectors (``hydro.sensing.layout``).
    noise : tuple
        The fields of its (empty) ``SensorNoise``.
    thrusters : ThrusterSlot
        The shared thruster slot (faults).
    allocation : BlindAllocationSlot or DirectThrustSlot
        The shared allocation slot (:func:`vehicle_allocation`).
    plant : Plant
        B (6, 8) and the hydro coefficients (the vehicles are alike).
    steps_per_tick : int
        Physics steps per control tick.
    dt_control : float
        Control period [s].
    limits : np.ndarray
        (14,) τ_max [N, N m] and u_max [N] (:class:`AgentIO`).
    status : np.ndarray
        (N,) int64, written: each stepped vehicle's :func:`act` status.

    Returns
    -------
    None
    """
    for i in prange(fleet.rows.shape[0]):
        if fleet.active[i]:
            status[i] = _fleet_vehicle_act(
                i, kernel, fleet, records, out, sensing_parameters, sensing_state, noise,
                thrusters, allocation, plant, steps_per_tick, dt_control, limits,
            )  # fmt: skip


@njit(cache=True, _nrt=True)
def fleet_act_serial(
    kernel,
    fleet: Fleet,
    records: tuple,
    out: LoopOutputs,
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
    thread-pool hand-off, which costs milliseconds on a loaded machine).

    Parameters
    ----------
    kernel, fleet, records, out, sensing_parameters, sensing_state, noise, thrusters, \
allocation, plant, steps_per_tick, dt_control, limits, status : as :func:`fleet_act`

    Returns
    -------
    None
    """
    for i in range(fleet.rows.shape[0]):
        if fleet.active[i]:
            status[i] = _fleet_vehicle_act(
                i, kernel, fleet, records, out, sensing_parameters, sensing_state, noise,
                thrusters, allocation, plant, steps_per_tick, dt_control, limits,
            )  # fmt: skip


@njit(cache=True, _nrt=True)
def _fleet_vehicle_act(
    i: int,
    kernel,
    fleet: Fleet,
    records: tuple,
    out: LoopOutputs,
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
    mj, schedule, controller = _vehicle(fleet, i, steps_per_tick, dt_control)
    own = vehicle_allocation(allocation, fleet.parameters[i])
    slots = pack_slots(sensing=sensing, controller=controller, allocation=own, thrusters=thrusters)
    io = AgentIO(limits, fleet.observation[i], fleet.measures[i])
    status = act(
        kernel, slots, mj, plant, schedule, fleet.rows[i], rows_of(records, i),
        rows_of(out, i), io,
    )  # fmt: skip
    warnings = carray(_as_int32_pointer(fleet.mujoco[i, 7]), (14,))  # 7 mjWarningStat
    for k in UNSTABLE_WARNINGS:
        if warnings[2 * k] > 0 and (status == 0 or status == NEEDS_INPUTS):
            return UNSTABLE
    return status
