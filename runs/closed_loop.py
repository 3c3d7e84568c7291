"""One closed-loop run: the vehicle in MuJoCo, the hydrodynamics, a controller, the allocation.

Each control step (``control_rate_hz``) reads the state, computes the controller's body wrench,
allocates it to the thrusters and holds the commands for the physics steps until the next
control step. The loop is compiled with numba and calls MuJoCo's C ``mj_step`` directly
(``hydro.mjc``); ``run(..., compiled=False)`` runs the same kernels from a plain Python loop
over ``hydro.simulator.Simulator``'s reference path, which the tests compare it against.

What the controller measures (formulation §7): pose always; body velocity over ground
(``velocity_feedback = "ground"``, an INS or bottom-tracking DVL) or relative to the water
(``"water"``, a water-tracking DVL).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numba import njit
from odin_sim.control.fuzzy_smc import STATE_SIZE as FUZZY_STATE_SIZE
from odin_sim.control.fuzzy_smc import fuzzy_smc_wrench
from odin_sim.control.fuzzy_surface import cached_fuzzy_gain_surface
from odin_sim.control.kinematics import euler_from_quat_wxyz
from odin_sim.control.model_terms import nominal_model
from odin_sim.control.region_stsmc import STATE_SIZE as REGION_STATE_SIZE
from odin_sim.control.region_stsmc import region_stsmc_wrench
from odin_sim.control.registry import CONTROLLER_IDS, REGION_CONTROLLERS, check_name, make_gains
from odin_sim.control.smc import STATE_SIZE as SMC_STATE_SIZE
from odin_sim.control.smc import smc_wrench
from odin_sim.control.stsmc import STATE_SIZE as STSMC_STATE_SIZE
from odin_sim.control.stsmc import stsmc_wrench
from odin_sim.hydro.allocation import allocate
from odin_sim.hydro.forces import hydro_generalized_force, quat_to_rotation
from odin_sim.hydro.mjc import addresses, mj_step
from odin_sim.hydro.model import VehicleModel
from odin_sim.hydro.simulator import Simulator
from odin_sim.runs.errors import SimulationUnstableError
from odin_sim.runs.signals import RunSignals

if TYPE_CHECKING:
    from odin_sim.runs.scenario import Scenario

SMC, FUZZY_SMC, STSMC, REGION_STSMC = (
    CONTROLLER_IDS[name] for name in ("smc", "fuzzy_smc", "stsmc", "region_stsmc")
)
STATE_SIZES = {
    "smc": SMC_STATE_SIZE,
    "fuzzy_smc": FUZZY_STATE_SIZE,
    "stsmc": STSMC_STATE_SIZE,
    "region_stsmc": REGION_STATE_SIZE,
}
PROGRESS_CHUNKS = 50


@dataclass(frozen=True)
class RunResult:
    """A finished run: its signals, the gains used, the vehicle model, and its cost."""

    signals: RunSignals
    gains: object
    vehicle: VehicleModel
    wall_time_s: float


@dataclass(frozen=True)
class LoopInputs:
    """Everything the loop reads, as arrays (built once per run by ``prepare``)."""

    controller_id: int
    gains: np.ndarray
    state_size: int
    water_feedback: bool
    steps_per_tick: int
    dt_control: float
    time_s: np.ndarray
    p_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    region_kinds: np.ndarray
    region_params: np.ndarray
    region_kp: np.ndarray
    mass_matrix: np.ndarray
    model_coefficients: np.ndarray
    fuzzy_s: np.ndarray
    fuzzy_s_dot: np.ndarray
    fuzzy_table: np.ndarray
    current_velocity: np.ndarray
    current_acceleration: np.ndarray


@njit(cache=True)
def controller_wrench(
    controller_id: int,
    gains: np.ndarray,
    state: np.ndarray,
    dt: float,
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    region_kinds: np.ndarray,
    region_params: np.ndarray,
    region_kp: np.ndarray,
    mass_matrix: np.ndarray,
    model_coefficients: np.ndarray,
    fuzzy_s: np.ndarray,
    fuzzy_s_dot: np.ndarray,
    fuzzy_table: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
) -> None:
    """Dispatch to the controller ``controller_id`` (``control.registry.CONTROLLER_IDS``)."""
    if controller_id == 0:
        smc_wrench(gains, state, dt, eta, nu, p_d, v_d, tau, s)
    elif controller_id == 1:
        fuzzy_smc_wrench(
            gains, state, dt, eta, nu, p_d, v_d, fuzzy_s, fuzzy_s_dot, fuzzy_table, tau, s
        )
    elif controller_id == 2:
        stsmc_wrench(gains, state, dt, eta, nu, p_d, v_d, tau, s)
    else:
        region_stsmc_wrench(
            gains, state, dt, eta, nu, p_d, v_d, a_d, region_kinds, region_params, region_kp,
            mass_matrix, model_coefficients, tau, s,
        )  # fmt: skip


@njit(cache=True)
def measure(
    qpos: np.ndarray,
    qvel: np.ndarray,
    current_velocity: np.ndarray,
    water_feedback: bool,
    eta: np.ndarray,
    nu: np.ndarray,
    nu_measured: np.ndarray,
) -> None:
    """η (6,), ν over ground (6,) and the ν the controller measures, from the MuJoCo state."""
    R = np.empty((3, 3))
    quat_to_rotation(qpos[3:7], R)
    phi, theta, psi = euler_from_quat_wxyz(qpos[3:7])
    for i in range(3):
        eta[i] = qpos[i]
        nu[i] = R[0, i] * qvel[0] + R[1, i] * qvel[1] + R[2, i] * qvel[2]
        nu[3 + i] = qvel[3 + i]
    eta[3], eta[4], eta[5] = phi, theta, psi
    for i in range(6):
        nu_measured[i] = nu[i]
    if water_feedback:
        for i in range(3):
            nu_measured[i] -= (
                R[0, i] * current_velocity[0]
                + R[1, i] * current_velocity[1]
                + R[2, i] * current_velocity[2]
            )


@njit(cache=True)
def closed_loop_chunk(
    model_address: int,
    data_address: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qfrc_applied: np.ndarray,
    ctrl: np.ndarray,
    act: np.ndarray,
    first_tick: int,
    n_ticks: int,
    steps_per_tick: int,
    dt_control: float,
    controller_id: int,
    gains: np.ndarray,
    state: np.ndarray,
    water_feedback: bool,
    p_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    region_kinds: np.ndarray,
    region_params: np.ndarray,
    region_kp: np.ndarray,
    mass_matrix: np.ndarray,
    model_coefficients: np.ndarray,
    fuzzy_s: np.ndarray,
    fuzzy_s_dot: np.ndarray,
    fuzzy_table: np.ndarray,
    allocation: np.ndarray,
    max_thrust: np.ndarray,
    configuration: np.ndarray,
    hydro_coefficients: np.ndarray,
    current_velocity: np.ndarray,
    current_acceleration: np.ndarray,
    out_eta: np.ndarray,
    out_nu: np.ndarray,
    out_wrench_command: np.ndarray,
    out_wrench_realized: np.ndarray,
    out_thrust_command: np.ndarray,
    out_thrust: np.ndarray,
    out_sliding: np.ndarray,
) -> None:
    """Control ticks ``first_tick`` … ``first_tick + n_ticks − 1``, each followed by its steps."""
    eta = np.empty(6)
    nu = np.empty(6)
    nu_measured = np.empty(6)
    tau = np.empty(6)
    s = np.empty(6)
    u = np.empty(8)
    force = np.empty(6)
    for tick in range(first_tick, first_tick + n_ticks):
        step = tick * steps_per_tick
        measure(qpos, qvel, current_velocity[step], water_feedback, eta, nu, nu_measured)
        controller_wrench(
            controller_id, gains, state, dt_control, eta, nu_measured,
            p_d[tick], v_d[tick], a_d[tick], region_kinds, region_params, region_kp,
            mass_matrix, model_coefficients, fuzzy_s, fuzzy_s_dot, fuzzy_table, tau, s,
        )  # fmt: skip
        allocate(tau, allocation, max_thrust, u)
        for k in range(8):
            ctrl[k] = u[k]
            out_thrust_command[tick, k] = u[k]
            out_thrust[tick, k] = act[k]
        for i in range(6):
            out_eta[tick, i] = eta[i]
            out_nu[tick, i] = nu[i]
            out_wrench_command[tick, i] = tau[i]
            out_sliding[tick, i] = s[i]
            realized = 0.0
            for k in range(8):
                realized += configuration[i, k] * act[k]
            out_wrench_realized[tick, i] = realized
        for j in range(steps_per_tick):
            hydro_generalized_force(
                qpos, qvel, current_velocity[step + j], current_acceleration[step + j],
                hydro_coefficients, force,
            )  # fmt: skip
            for i in range(6):
                qfrc_applied[i] = force[i]
            mj_step(model_address, data_address)


def prepare(scenario: Scenario, controller: str, simulator: Simulator) -> tuple[LoopInputs, object]:
    """The loop's arrays for ``controller`` on ``scenario`` (validated), and its gain object."""
    check_name(controller)
    gains = make_gains(controller, scenario.controller_gains.get(controller, {}))
    dt_physics = simulator.timestep
    steps_per_tick = round(1.0 / (scenario.control_rate_hz * dt_physics))
    dt_control = steps_per_tick * dt_physics
    n_ticks = round(scenario.duration_s / dt_control)
    time_s = np.arange(n_ticks) * dt_control
    p_d, v_d, a_d = scenario.path.sample(time_s)
    kinds, params, kp = scenario.region.arrays()
    nominal = nominal_model(simulator.vehicle, scenario.model_error)
    if controller == "fuzzy_smc":
        surface = cached_fuzzy_gain_surface()
        fuzzy_s, fuzzy_s_dot, fuzzy_table = surface.s_grid, surface.s_dot_grid, surface.table
    else:  # the other controllers never read the surface: skip building it (seconds)
        fuzzy_s, fuzzy_s_dot, fuzzy_table = np.zeros(2), np.zeros(2), np.zeros((2, 2))
    current_velocity, current_acceleration = simulator.current_samples(
        n_ticks * steps_per_tick + 1
    )
    inputs = LoopInputs(
        controller_id=CONTROLLER_IDS[controller],
        gains=gains.pack(),
        state_size=STATE_SIZES[controller],
        water_feedback=scenario.velocity_feedback == "water",
        steps_per_tick=steps_per_tick,
        dt_control=dt_control,
        time_s=time_s,
        p_d=np.ascontiguousarray(p_d),
        v_d=np.ascontiguousarray(v_d),
        a_d=np.ascontiguousarray(a_d),
        region_kinds=np.ascontiguousarray(kinds, dtype=np.int64),
        region_params=np.ascontiguousarray(params, dtype=float),
        region_kp=np.ascontiguousarray(kp, dtype=float),
        mass_matrix=np.ascontiguousarray(nominal.mass_matrix),
        model_coefficients=nominal.coefficients,
        fuzzy_s=fuzzy_s,
        fuzzy_s_dot=fuzzy_s_dot,
        fuzzy_table=fuzzy_table,
        current_velocity=np.ascontiguousarray(current_velocity),
        current_acceleration=np.ascontiguousarray(current_acceleration),
    )
    return inputs, gains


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


def run(
    scenario: Scenario,
    controller: str,
    progress: Callable[[float], None] | None = None,
    compiled: bool = True,
) -> RunResult:
    """Run ``controller`` on ``scenario`` and return its full-rate signals.

    Parameters
    ----------
    scenario : a loaded scenario (``runs.scenario.load_scenario``)
    controller : one of ``control.registry.CONTROLLER_NAMES``
    progress : called with the fraction done, about every 2 % of the run
    compiled : the compiled loop (True) or the plain-Python reference loop (False)
    """
    start = time.perf_counter()
    simulator = make_simulator(scenario, compiled=compiled)
    inputs, gains = prepare(scenario, controller, simulator)
    n = inputs.time_s.shape[0]
    out = {
        "eta": np.zeros((n, 6)),
        "nu": np.zeros((n, 6)),
        "wrench_command": np.zeros((n, 6)),
        "wrench_realized": np.zeros((n, 6)),
        "thrust_command": np.zeros((n, 8)),
        "thrust": np.zeros((n, 8)),
        "sliding": np.zeros((n, 6)),
    }
    state = np.zeros(inputs.state_size)
    loop = _compiled_chunk if compiled else _reference_chunk
    chunk = max(1, -(-n // PROGRESS_CHUNKS))
    for first in range(0, n, chunk):
        loop(simulator, inputs, state, first, min(chunk, n - first), out)
        _check_stable(simulator, controller, first + min(chunk, n - first), inputs.dt_control)
        if progress is not None:
            progress(min(1.0, (first + chunk) / n))
    vehicle = simulator.vehicle
    region = scenario.region if controller in REGION_CONTROLLERS else None
    region_radius = np.nan if region is None else float(region.bounding_radius_m)
    steps = np.arange(n) * inputs.steps_per_tick
    signals = RunSignals(
        time_s=inputs.time_s,
        eta=out["eta"],
        nu=out["nu"],
        position_desired=inputs.p_d,
        position_error=out["eta"][:, :3] - inputs.p_d,
        wrench_command=out["wrench_command"],
        wrench_realized=out["wrench_realized"],
        thrust_command=out["thrust_command"],
        thrust=out["thrust"],
        current=inputs.current_velocity[steps],
        sliding=out["sliding"],
        region_radius_m=region_radius,
        perturbation_window_s=tuple(scenario.perturbation_window_s),
        region=region,
    )
    return RunResult(signals, gains, vehicle, time.perf_counter() - start)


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
    simulator: Simulator, inputs: LoopInputs, state: np.ndarray, first: int, count: int, out: dict
) -> None:
    model_address, data_address = addresses(simulator.model, simulator.data)
    data = simulator.data
    closed_loop_chunk(
        model_address, data_address, data.qpos, data.qvel, data.qfrc_applied, data.ctrl,
        data.act, first, count, inputs.steps_per_tick, inputs.dt_control,
        inputs.controller_id, inputs.gains, state, inputs.water_feedback,
        inputs.p_d, inputs.v_d, inputs.a_d, inputs.region_kinds, inputs.region_params,
        inputs.region_kp, inputs.mass_matrix, inputs.model_coefficients, inputs.fuzzy_s,
        inputs.fuzzy_s_dot, inputs.fuzzy_table, simulator.allocation,
        simulator.vehicle.max_thrust, simulator.vehicle.configuration_matrix,
        simulator.coefficients, inputs.current_velocity, inputs.current_acceleration,
        out["eta"], out["nu"], out["wrench_command"], out["wrench_realized"],
        out["thrust_command"], out["thrust"], out["sliding"],
    )  # fmt: skip


def _reference_chunk(
    simulator: Simulator, inputs: LoopInputs, state: np.ndarray, first: int, count: int, out: dict
) -> None:
    """The straightforward loop: Python, the interpreter-run kernels, the callback simulator."""
    data = simulator.data
    configuration = simulator.vehicle.configuration_matrix
    for tick in range(first, first + count):
        step = tick * inputs.steps_per_tick
        assert simulator.steps_taken == step
        eta = np.empty(6)
        nu = np.empty(6)
        nu_measured = np.empty(6)
        measure.py_func(
            data.qpos, data.qvel, inputs.current_velocity[step], inputs.water_feedback,
            eta, nu, nu_measured,
        )  # fmt: skip
        tau = np.empty(6)
        s = np.empty(6)
        controller_wrench.py_func(
            inputs.controller_id, inputs.gains, state, inputs.dt_control, eta, nu_measured,
            inputs.p_d[tick], inputs.v_d[tick], inputs.a_d[tick], inputs.region_kinds,
            inputs.region_params, inputs.region_kp, inputs.mass_matrix,
            inputs.model_coefficients, inputs.fuzzy_s, inputs.fuzzy_s_dot, inputs.fuzzy_table,
            tau, s,
        )  # fmt: skip
        u = np.empty(8)
        allocate.py_func(tau, simulator.allocation, simulator.vehicle.max_thrust, u)
        out["thrust"][tick] = data.act
        out["thrust_command"][tick] = u
        out["eta"][tick] = eta
        out["nu"][tick] = nu
        out["wrench_command"][tick] = tau
        out["sliding"][tick] = s
        out["wrench_realized"][tick] = configuration @ data.act
        data.ctrl[:] = u
        simulator.step(inputs.steps_per_tick)
