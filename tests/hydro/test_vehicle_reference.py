"""The MuJoCo vehicle against an independent integration of Fossen's equations.

``tests/support/fossen_reference.py`` integrates the same equations with SciPy (DOP853, rtol 1e-10),
written without ``hydro``'s force code, driven by the same scripted thrusts (sums of sines held
over 20 ms control periods, so that both models see exactly the same input) and the same
current. Errors are taken at every control instant over 20 s.
"""

from __future__ import annotations

import math
from functools import cache

import mujoco
import numpy as np
import pytest

from odin_sim.hydro.currents import ConstantCurrent, SineNoiseCurrent
from odin_sim.hydro.forces import hydro_generalized_force, pack_coefficients
from odin_sim.hydro.model import build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.simulator import Simulator
from tests.support import fossen_reference as fr

DURATION_S = 20.0
N_PERIODS = round(DURATION_S / fr.CONTROL_PERIOD_S)
DEFAULT_TIMESTEP_S = 0.001  # assets/odin.xml
POSITION_LIMIT_M = 5e-3
ATTITUDE_LIMIT_DEG = 0.1


def hydro_current(current: fr.ReferenceCurrent) -> ConstantCurrent | SineNoiseCurrent:
    """The ``hydro.currents`` object with the reference current's numbers."""
    if not any(current.amplitude):
        return ConstantCurrent(current.mean)
    return SineNoiseCurrent(
        amplitude_mps=current.amplitude,
        frequency_hz=current.frequency_hz,
        mean_mps=current.mean,
        phase_rad=current.phase_rad,
    )


CURRENTS = {"constant": fr.CONSTANT_CURRENT, "sine": fr.SINE_CURRENT}


@cache
def reference_trajectory(current_name: str) -> fr.Trajectory:
    """The reference solution for the default vehicle (computed once per session)."""
    params = fr.ReferenceParams.from_vehicle(build_model())
    x0 = fr.initial_state(fr.INITIAL_ETA, fr.INITIAL_NU)
    return fr.simulate(
        params, fr.scripted_thrusts, CURRENTS[current_name], x0, fr.CONTROL_PERIOD_S, N_PERIODS
    )


def mujoco_errors(
    current_name: str, timestep: float, integrator: str = "euler", compiled: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and attitude [deg] errors of one MuJoCo run against the reference."""
    sim = Simulator(
        current=hydro_current(CURRENTS[current_name]),
        timestep=timestep,
        integrator=integrator,
        compiled=compiled,
    )
    sim.reset(fr.INITIAL_ETA, fr.INITIAL_NU)
    qpos = fr.drive(sim, fr.scripted_thrusts, N_PERIODS)
    return fr.trajectory_errors(qpos, reference_trajectory(current_name))


def test_scripted_motion_is_six_dof() -> None:
    """The comparison exercises translation and rotation of several degrees on every axis."""
    ref = reference_trajectory("sine")
    travel = ref.positions.max(axis=0) - ref.positions.min(axis=0)
    assert np.all(travel > 0.2), travel
    angles = np.array([_euler_zyx(q) for q in ref.quaternions])
    swing_deg = np.degrees(angles.max(axis=0) - angles.min(axis=0))
    assert np.all(swing_deg > 5.0), swing_deg
    assert np.abs(ref.states[:, 13:21]).max() <= 20.0


@pytest.mark.parametrize("current_name", ["constant", "sine"])
def test_euler_matches_reference_and_converges(current_name: str) -> None:
    """≤ 5 mm and ≤ 0.1° over 20 s at the default 1 ms; halving the step halves the error.

    Measured (constant / sine current): 0.157 / 0.790 mm and 0.019 / 0.020° at 1 ms,
    0.079 / 0.395 mm and 0.0095 / 0.0100° at 0.5 ms. Semi-implicit Euler is first order:
    the ratio 0.6 leaves room for higher-order terms, while a mismatch between the models
    would leave an error floor that does not shrink.
    """
    position, attitude = mujoco_errors(current_name, DEFAULT_TIMESTEP_S)
    position_half, attitude_half = mujoco_errors(current_name, DEFAULT_TIMESTEP_S / 2)
    assert position.max() <= POSITION_LIMIT_M
    assert attitude.max() <= ATTITUDE_LIMIT_DEG
    assert position_half[-1] <= 0.6 * position[-1]
    assert position_half.max() <= 0.6 * position.max()
    assert attitude_half.max() <= 0.6 * attitude.max()


def test_rk4_matches_reference_to_integration_accuracy() -> None:
    """RK4 at 2 ms through the reference (callback) path: the models are the same equations.

    With a sine current (current-acceleration and Froude–Krylov terms active) RK4 agrees with
    the reference to 2.3e-9 m and 1.7e-7° (measured), 60–400 times inside the bounds below: any
    missing or wrong term would show at the Euler error level (~1 mm) or above.
    """
    position, attitude = mujoco_errors("sine", 0.002, integrator="rk4", compiled=False)
    assert position.max() <= 1e-6
    assert attitude.max() <= 1e-5


def test_anisotropic_added_inertia_and_net_buoyancy() -> None:
    """A non-default vehicle: the Munk moment −ω × (A ω), buoyancy ≠ weight, no Froude–Krylov.

    RK4 at 2 ms against the reference over 10 s, sine current.
    """
    params = HydroParams(
        added_inertia_rotational=(0.5, 1.5, 3.0), net_buoyancy=8.0, froude_krylov=False
    )
    sim = Simulator(
        current=hydro_current(fr.SINE_CURRENT),
        params=params,
        timestep=0.002,
        integrator="rk4",
        compiled=False,
    )
    sim.reset(fr.INITIAL_ETA, fr.INITIAL_NU)
    n = N_PERIODS // 2
    qpos = fr.drive(sim, fr.scripted_thrusts, n)
    ref_params = fr.ReferenceParams.from_vehicle(sim.vehicle)
    assert ref_params.buoyancy - ref_params.weight == pytest.approx(8.0, abs=1e-9)
    x0 = fr.initial_state(fr.INITIAL_ETA, fr.INITIAL_NU)
    ref = fr.simulate(ref_params, fr.scripted_thrusts, fr.SINE_CURRENT, x0, fr.CONTROL_PERIOD_S, n)
    position, attitude = fr.trajectory_errors(qpos, ref)
    assert ref.positions[-1, 2] - ref.positions[0, 2] > 0.1  # it rises: buoyancy is felt
    assert position.max() <= 1e-6
    assert attitude.max() <= 1e-5


def test_per_axis_drag_matches_reference() -> None:
    """The per-axis drag (``quadratic_drag="per_axis"``, for non-spherical hulls) against the
    reference's per-axis damping: RK4 at 2 ms, 10 s, sine current, the bounds of the RK4 test.
    Measured: 3.2e-10 m and 1.2e-8°; the per-axis vehicle is 0.3–0.4 m from the isotropic
    reference after 20 s, so the bounds tell the two forms apart.
    """
    params = HydroParams(quadratic_drag="per_axis")
    sim = Simulator(
        current=hydro_current(fr.SINE_CURRENT),
        params=params,
        timestep=0.002,
        integrator="rk4",
        compiled=False,
    )
    sim.reset(fr.INITIAL_ETA, fr.INITIAL_NU)
    n = N_PERIODS // 2
    qpos = fr.drive(sim, fr.scripted_thrusts, n)
    ref_params = fr.ReferenceParams.from_vehicle(sim.vehicle)
    assert not ref_params.isotropic_drag
    x0 = fr.initial_state(fr.INITIAL_ETA, fr.INITIAL_NU)
    ref = fr.simulate(ref_params, fr.scripted_thrusts, fr.SINE_CURRENT, x0, fr.CONTROL_PERIOD_S, n)
    position, attitude = fr.trajectory_errors(qpos, ref)
    assert position.max() <= 1e-6
    assert attitude.max() <= 1e-5


def test_compiled_and_reference_paths_agree() -> None:
    """The numba loop and the Python mjcb_passive callback: same Euler steps to 1e-9.

    3 s of scripted thrusts in a sine current with noise.
    """
    current = SineNoiseCurrent(
        amplitude_mps=(0.1, -0.05, 0.03),
        frequency_hz=0.3,
        mean_mps=(0.02, 0.0, 0.0),
        noise_std_mps=(0.02, 0.02, 0.01),
        seed=7,
    )
    runs = []
    for compiled in (True, False):
        sim = Simulator(current=current, compiled=compiled)
        sim.reset(fr.INITIAL_ETA, fr.INITIAL_NU)
        qpos = fr.drive(sim, fr.scripted_thrusts, 150)
        runs.append((qpos, sim.data.qvel.copy(), sim.data.act.copy()))
    (qpos_c, qvel_c, act_c), (qpos_r, qvel_r, act_r) = runs
    assert np.abs(qpos_c[-1, :3] - qpos_c[0, :3]).max() > 0.05  # it moved
    np.testing.assert_allclose(qpos_c, qpos_r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(qvel_c, qvel_r, rtol=0, atol=1e-9)
    np.testing.assert_allclose(act_c, act_r, rtol=0, atol=1e-9)


def test_free_joint_force_convention_matches_mj_apply_ft() -> None:
    """qfrc[0:3] = world force at the body origin, qfrc[3:6] = body-frame moment about it."""
    vehicle = build_model()
    model = vehicle.model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    data.qpos[0:3] = rng.normal(size=3)
    q = rng.normal(size=4)
    data.qpos[3:7] = q / np.linalg.norm(q)
    mujoco.mj_forward(model, data)
    body = vehicle.body_id
    R = data.xmat[body].reshape(3, 3)
    force_world = rng.normal(size=3) * 10
    moment_body = rng.normal(size=3) * 10
    qfrc = np.zeros(model.nv)
    mujoco.mj_applyFT(model, data, force_world, R @ moment_body, data.xpos[body], body, qfrc)
    np.testing.assert_allclose(qfrc[:6], np.concatenate([force_world, moment_body]), atol=1e-12)
    # The convention is not the centre-of-mass one MuJoCo uses for xfrc_applied:
    assert np.linalg.norm(data.xipos[body] - data.xpos[body]) > 0.01


@pytest.mark.parametrize("quadratic_drag", ["isotropic", "per_axis"])
def test_force_kernel_is_the_reference_wrench(quadratic_drag: str) -> None:
    """hydro.forces' generalized force = the reference's −D(ν_r)ν_r + buoyancy + current terms.

    The reference's body-frame wrench is mapped through ``mj_applyFT`` at the body origin,
    for a random pose, velocity, current and current acceleration, with either drag form.
    """
    vehicle = build_model(
        HydroParams(added_inertia_rotational=(0.5, 1.5, 3.0), quadratic_drag=quadratic_drag)
    )
    params = fr.ReferenceParams.from_vehicle(vehicle)
    model = vehicle.model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(11)
    q = rng.normal(size=4)
    data.qpos[3:7] = q / np.linalg.norm(q)
    data.qvel[:6] = rng.normal(size=6) * 0.5
    mujoco.mj_forward(model, data)
    current = rng.normal(size=3) * 0.2
    current_acceleration = rng.normal(size=3) * 0.1
    kernel = np.empty(6)
    hydro_generalized_force(
        data.qpos, data.qvel, current, current_acceleration, pack_coefficients(vehicle), kernel
    )

    R = fr.rotation_from_quat(data.qpos[3:7])
    omega = data.qvel[3:6]
    nu_r = np.concatenate([R.T @ (data.qvel[0:3] - current), omega])
    # MuJoCo applies the weight itself; the kernel adds the rest of g(η): the buoyancy
    f_weight = R.T @ np.array([0.0, 0.0, -params.weight])
    weight_wrench = np.concatenate([f_weight, np.cross(params.r_g, f_weight)])
    buoyancy_wrench = -fr.restoring(params, R) - weight_wrench
    # the rotational added-mass Coriolis moment MuJoCo's armature does not produce
    munk = -np.cross(omega, params.added_inertia * omega)
    # (a + ρV) Rᵀ V̇_c: the added-mass part of M_A ν̇_r and the Froude–Krylov force
    current_force = (params.added_mass + params.density * params.volume) * (
        R.T @ current_acceleration
    )
    wrench_body = -fr.damping(params, nu_r) + buoyancy_wrench
    wrench_body[:3] += current_force
    wrench_body[3:] += munk
    expected = np.zeros(model.nv)
    body = vehicle.body_id
    mujoco.mj_applyFT(
        model, data, R @ wrench_body[:3], R @ wrench_body[3:], data.xpos[body], body, expected
    )
    assert np.abs(munk).max() > 1e-3
    np.testing.assert_allclose(kernel, expected[:6], rtol=0, atol=1e-10)


def _euler_zyx(q: np.ndarray) -> np.ndarray:
    R = fr.rotation_from_quat(q)
    return np.array(
        [
            math.atan2(R[2, 1], R[2, 2]),
            -math.asin(max(-1.0, min(1.0, R[2, 0]))),
            math.atan2(R[1, 0], R[0, 0]),
        ]
    )
