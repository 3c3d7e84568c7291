"""The hull's translational quadratic drag: isotropic for the sphere, per axis on request.

A sphere's drag is −½ ρ C_d A ‖v_r‖ v_r along the water-relative velocity v_r, whatever the
body axes; the per-axis form −D_q |v_r,i| v_r,i (``HydroParams(quadratic_drag="per_axis")``)
gives 1/√3 of it along a diagonal. Checked here on the force kernel (``hydro.forces``), on the
controller's nominal D̂(ν) (``control.model_terms``) and on the simulated vehicle's terminal
velocity, against closed forms written in this file.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.common.frames import quat_to_rotation
from odin_sim.control.model_terms import damping_times, nominal_model
from odin_sim.hydro.forces import hydro_generalized_force, pack_coefficients
from odin_sim.hydro.model import VehicleModel, build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.simulator import Simulator

RNG_SEED = 20261216
N_SAMPLES = 200


@pytest.fixture(scope="module")
def isotropic_vehicle() -> VehicleModel:
    return build_model(HydroParams())


@pytest.fixture(scope="module")
def per_axis_vehicle() -> VehicleModel:
    return build_model(HydroParams(quadratic_drag="per_axis"))


def _random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _drag_world(
    vehicle: VehicleModel, q: np.ndarray, v_world: np.ndarray, current: np.ndarray
) -> np.ndarray:
    """The kernel's translational damping force [N] in W: its force minus the buoyancy.

    No current acceleration and no rotation, so the kernel's force is the damping force on
    v_r plus the upward buoyancy ρ g V.
    """
    qpos = np.concatenate([np.zeros(3), q])
    qvel = np.concatenate([v_world, np.zeros(3)])
    out = np.empty(6)
    hydro_generalized_force(qpos, qvel, current, np.zeros(3), pack_coefficients(vehicle), out)
    np.testing.assert_array_equal(out[3:], 0.0)
    return out[:3] - np.array([0.0, 0.0, vehicle.buoyancy])


def _sphere_drag(params: HydroParams, v_r: np.ndarray) -> np.ndarray:
    """−(D_l + D_q ‖v_r‖) v_r [N] of a sphere (equal coefficients on the three axes)."""
    d_l, d_q = params.damping_linear[0], params.damping_quadratic[0]
    return -(d_l + d_q * float(np.linalg.norm(v_r))) * v_r


def test_default_hull_coefficients_are_the_same_on_every_axis() -> None:
    """Premise of the closed forms below: the sphere's D_l and D_q are one number each."""
    params = HydroParams()
    assert params.quadratic_drag == "isotropic"
    assert len(set(params.damping_linear[:3])) == 1
    assert len(set(params.damping_quadratic[:3])) == 1
    assert params.damping_quadratic[0] == pytest.approx(
        0.5 * params.water_density * 0.5 * math.pi * 0.315**2, rel=1e-12
    )


def test_drag_is_antiparallel_to_the_relative_velocity(isotropic_vehicle: VehicleModel) -> None:
    """Random attitudes, velocities and currents: F = −(D_l + D_q ‖v_r‖) v_r in W, to 1e-12.

    v_r = v − V_c in the world frame: the force is along −v_r (F × v_r = 0, F · v_r < 0) with
    the sphere's magnitude. The per-axis form fails this for any v_r off the body axes.
    """
    rng = np.random.default_rng(RNG_SEED)
    params = isotropic_vehicle.params
    for _ in range(N_SAMPLES):
        q = _random_quaternion(rng)
        v_world = rng.normal(size=3) * 0.5
        current = rng.normal(size=3) * 0.2
        v_r = v_world - current
        force = _drag_world(isotropic_vehicle, q, v_world, current)
        scale = float(np.linalg.norm(force))
        assert np.linalg.norm(np.cross(force, v_r)) <= 1e-12 * scale * np.linalg.norm(v_r)
        assert force @ v_r < 0.0
        np.testing.assert_allclose(force, _sphere_drag(params, v_r), rtol=0, atol=1e-12 * scale)


def test_drag_does_not_depend_on_the_attitude(isotropic_vehicle: VehicleModel) -> None:
    """One world-frame relative velocity, 200 random attitudes: one world-frame force, to 1e-12.

    The sphere's drag is rotation invariant; the per-axis form's magnitude varies with the
    attitude by up to a factor √3 in its quadratic part.
    """
    rng = np.random.default_rng(RNG_SEED + 1)
    current = np.array([0.05, 0.05, 0.05])  # the paper's diagonal current [m/s]
    v_world = np.zeros(3)  # held still: v_r = −V_c
    forces = np.array(
        [
            _drag_world(isotropic_vehicle, _random_quaternion(rng), v_world, current)
            for _ in range(N_SAMPLES)
        ]
    )
    scale = float(np.linalg.norm(forces[0]))
    assert np.abs(forces - forces[0]).max() <= 1e-12 * scale
    np.testing.assert_allclose(
        forces[0], _sphere_drag(isotropic_vehicle.params, -current), rtol=1e-12
    )


def test_per_axis_form_is_the_former_kernel(per_axis_vehicle: VehicleModel) -> None:
    """``quadratic_drag="per_axis"``: f_i = −(D_l,i + D_q,i |v_r,i|) v_r,i in B, F = R f, to
    1e-12 — the kernel's behaviour before the isotropic form — and it is not the sphere's."""
    rng = np.random.default_rng(RNG_SEED + 2)
    params = per_axis_vehicle.params
    d_l = np.asarray(params.damping_linear[:3])
    d_q = np.asarray(params.damping_quadratic[:3])
    R = np.empty((3, 3))
    largest_departure = 0.0
    for _ in range(N_SAMPLES):
        q = _random_quaternion(rng)
        v_world = rng.normal(size=3) * 0.5
        current = rng.normal(size=3) * 0.2
        quat_to_rotation(q, R)
        v_body = R.T @ (v_world - current)
        expected = R @ (-(d_l + d_q * np.abs(v_body)) * v_body)
        force = _drag_world(per_axis_vehicle, q, v_world, current)
        scale = float(np.linalg.norm(force))
        np.testing.assert_allclose(force, expected, rtol=0, atol=1e-12 * scale)
        sphere = _sphere_drag(params, v_world - current)
        largest_departure = max(largest_departure, np.linalg.norm(force - sphere) / scale)
    assert largest_departure > 0.1


def test_diagonal_per_axis_drag_is_one_over_root_three_of_the_sphere() -> None:
    """Body-aligned diagonal v_r (level, heading 0, diagonal current): the quadratic parts of
    the two forms differ by √3 exactly, D_q |v|²/√3 against D_q |v|²."""
    current = np.array([0.05, 0.05, 0.05])
    zero_linear = (0.0,) * 6
    q_level = np.array([1.0, 0.0, 0.0, 0.0])
    sphere = _drag_world(
        build_model(HydroParams(damping_linear=zero_linear)), q_level, np.zeros(3), current
    )
    per_axis = _drag_world(
        build_model(HydroParams(damping_linear=zero_linear, quadratic_drag="per_axis")),
        q_level,
        np.zeros(3),
        current,
    )
    assert np.linalg.norm(sphere) / np.linalg.norm(per_axis) == pytest.approx(
        math.sqrt(3.0), rel=1e-12
    )
    d_q = HydroParams().damping_quadratic[0]
    assert np.linalg.norm(sphere) == pytest.approx(d_q * float(current @ current), rel=1e-12)


@pytest.mark.parametrize("form", ["isotropic", "per_axis"])
@pytest.mark.parametrize("model_error", [0.0, 0.3])
def test_nominal_damping_is_the_simulated_hull_s(form: str, model_error: float) -> None:
    """The controller's D̂(ν) x (``damping_times``) has the simulated hull's form.

    D̂(ν) = (1 + e) diag(D_l + D_q s), s = ‖ν₁‖ on the translation with the isotropic drag,
    |ν_i| per axis, |ν_i| on the rotation; checked against that closed form for x ≠ ν, and, at
    x = ν, against the force kernel's damping on ν (still water, level: body = world axes).
    """
    params = HydroParams(quadratic_drag=form)
    vehicle = build_model(params)
    coefficients = nominal_model(vehicle, model_error).coefficients
    d_l = np.asarray(params.damping_linear)
    d_q = np.asarray(params.damping_quadratic)
    rng = np.random.default_rng(RNG_SEED + 3)
    out = np.empty(6)
    for _ in range(50):
        nu = rng.normal(size=6) * 0.4
        x = rng.normal(size=6) * 0.4
        speed = np.abs(nu)
        if form == "isotropic":
            speed[:3] = np.linalg.norm(nu[:3])
        damping_times(coefficients, nu, x, out)
        expected = (1.0 + model_error) * (d_l + d_q * speed) * x
        np.testing.assert_allclose(out, expected, rtol=1e-13, atol=1e-14)

        damping_times(coefficients, nu, nu, out)
        qpos = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        kernel = np.empty(6)
        hydro_generalized_force(
            qpos, nu, np.zeros(3), np.zeros(3), pack_coefficients(vehicle), kernel
        )
        kernel[2] -= vehicle.buoyancy  # isotropic added inertia: no Munk moment
        np.testing.assert_allclose(out, -(1.0 + model_error) * kernel, rtol=1e-12, atol=1e-13)


def _terminal_speed(d_l: float, d_q: float, force: float) -> float:
    """The positive root of D_l v + D_q v² = F [m/s]."""
    return (-d_l + math.sqrt(d_l * d_l + 4.0 * d_q * force)) / (2.0 * d_q)


TERMINAL_FORCES = {
    "diagonal": np.array([1.0, 1.0, 1.0]) * 20.0 / math.sqrt(3.0),  # 20 N along (1, 1, 1)
    "oblique": np.array([15.0, -8.0, 6.0]),
}


@pytest.mark.parametrize("direction", TERMINAL_FORCES)
def test_terminal_velocity_along_the_force(direction: str) -> None:
    """Constant body force F off the axes: the steady velocity is along F, with ‖v‖ solving
    D_l ‖v‖ + D_q ‖v‖² = ‖F‖, to 1e-9 m/s after 200 s (Euler's fixed point is the continuous
    one; the CG-pitch transient has decayed). Measured: 0.470058 m/s at 20 N diagonal (2e-11
    m/s off), as along an axis; per axis it would be 0.606553 m/s, each component solving
    its own equation."""
    force = TERMINAL_FORCES[direction]
    params = HydroParams()
    sim = Simulator(params=params)
    commanded = sim.set_wrench(np.concatenate([force, np.zeros(3)]))
    np.testing.assert_allclose(commanded[:3], force, atol=1e-9)
    sim.advance(200.0)
    v = sim.nu[:3]
    norm_f = float(np.linalg.norm(force))
    speed = _terminal_speed(params.damping_linear[0], params.damping_quadratic[0], norm_f)
    assert np.linalg.norm(v) == pytest.approx(speed, abs=1e-9)
    np.testing.assert_allclose(v, speed * force / norm_f, rtol=0, atol=1e-9)
    assert np.abs(sim.nu[3:]).max() < 1e-8


def test_terminal_velocity_per_axis_form() -> None:
    """``quadratic_drag="per_axis"``: each body component solves D_l v_i + D_q v_i² = F_i on
    its own (the former behaviour), to 1e-9 m/s after 200 s."""
    force = TERMINAL_FORCES["oblique"]
    params = HydroParams(quadratic_drag="per_axis")
    sim = Simulator(params=params)
    sim.set_wrench(np.concatenate([force, np.zeros(3)]))
    sim.advance(200.0)
    expected = [
        math.copysign(
            _terminal_speed(params.damping_linear[i], params.damping_quadratic[i], abs(f)), f
        )
        for i, f in enumerate(force)
    ]
    np.testing.assert_allclose(sim.nu[:3], expected, rtol=0, atol=1e-9)
