"""The MuJoCo vehicle against what is known without any simulation: closed forms and balances.

All runs use the default model (semi-implicit Euler, 1 ms, compiled path) unless stated.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import trimesh

from odin_sim.assets import HULL_MESH
from odin_sim.hydro.currents import ConstantCurrent
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.simulator import Simulator
from tests.support import fossen_reference as fr

RHO = HydroParams().water_density


def _mesh_volume() -> float:
    """Displaced volume V [m^3] of the committed hull mesh, straight from trimesh."""
    return float(trimesh.load(HULL_MESH, force="mesh").volume)


@pytest.mark.parametrize(
    ("axis", "wrench", "duration_s", "cross_talk"),
    [
        (0, [20.0, 0, 0, 0, 0, 0], 200.0, 1e-8),
        (2, [0, 0, -15.0, 0, 0, 0], 60.0, 1e-12),
        (5, [0, 0, 0, 0, 0, 2.0], 60.0, 1e-12),
    ],
    ids=["surge", "heave", "yaw"],
)
def test_terminal_velocity(
    axis: int, wrench: list[float], duration_s: float, cross_talk: float
) -> None:
    """Constant thrust F: steady |ν| solves D_l ν + D_q ν² = |F| on that axis alone.

    Euler's fixed point is the continuous one, so the match is to 1e-9. Surge runs 200 s: the
    CG below the origin couples surge to a pitch oscillation (ζ ≈ 0.03) that takes that long
    to fall below 1e-9 m/s; the heave it stirred is damped across the motion by the sphere's
    D_l + D_q ‖v‖ = 43 N s/m, (m + a) / 43 N s/m = 4.5 s (``cross_talk``: the other five
    components, measured 1.2e-9; the per-axis form damps it with D_l alone, 39 s, and leaves
    2e-5 m/s). Measured: surge 0.470058 m/s at 20 N, heave −0.4032 m/s at −15 N, yaw 0.6667
    rad/s at 2 N m.
    """
    params = HydroParams()
    sim = Simulator(params=params)
    commanded = sim.set_wrench(np.array(wrench))
    np.testing.assert_allclose(commanded, wrench, atol=1e-9)
    sim.advance(duration_s)
    F = abs(wrench[axis])
    d_l, d_q = params.damping_linear[axis], params.damping_quadratic[axis]
    terminal = (-d_l + math.sqrt(d_l * d_l + 4.0 * d_q * F)) / (2.0 * d_q)
    nu = sim.nu
    assert nu[axis] == pytest.approx(math.copysign(terminal, wrench[axis]), abs=1e-9)
    others = np.delete(nu, axis)
    assert np.abs(others).max() < cross_talk


def test_initial_heave_acceleration_is_thrust_over_mass_plus_added_mass() -> None:
    """From rest, with the thrusters already at F: ẇ = F / (m + a), m + a = ρV + ½ρV.

    Neutral trim makes m = ρV; the sphere's added mass is a = ½ρV (V from the mesh). Without
    the added mass the acceleration would be 1.5 times larger.
    """
    sim = Simulator()
    thrust = np.array([0, 0, 0, 0, 4.0, 4.0, 4.0, 4.0])  # 16 N up, no moment
    sim.set_thrusts(thrust)
    sim.data.act[:] = thrust  # thrusters already at the command (no lag transient)
    sim.step(1)
    expected = 16.0 / (1.5 * RHO * _mesh_volume())
    assert sim.data.qacc[2] == pytest.approx(expected, rel=1e-9)
    assert sim.data.qvel[2] / sim.timestep == pytest.approx(expected, rel=1e-9)
    assert np.abs(sim.data.qacc[[0, 1, 3, 4, 5]]).max() < 1e-12


def test_initial_surge_acceleration_includes_the_cg_coupling() -> None:
    """Surge from rest: the CG below the origin couples surge and pitch (M_RB of Eq. 3.44).

    u̇ = F (I_y + A_q) / ((m + a)(I_y + A_q) − (m z_g)²), about 1 % below F / (m + a).
    """
    sim = Simulator()
    v = sim.vehicle
    thrust = np.array([-3.0, -3.0, 3.0, 3.0, 0, 0, 0, 0])
    F = float((v.configuration_matrix @ thrust)[0])
    sim.set_thrusts(thrust)
    sim.data.act[:] = thrust
    sim.step(1)
    m, a, z_g = v.mass, v.added_mass, v.center_of_gravity[2]
    inertia = v.inertia_origin[1, 1] + v.added_inertia[1]
    expected = F * inertia / ((m + a) * inertia - (m * z_g) ** 2)
    assert sim.data.qacc[0] == pytest.approx(expected, rel=1e-9)
    assert abs(expected / (F / (m + a)) - 1.0) > 5e-3


def test_neutral_vehicle_at_rest_stays_put() -> None:
    """Neutral trim, level, still water, no thrust: ≤ 1e-6 m and ≤ 1e-9 rad over 60 s.

    Measured: 1.1e-12 m (heave), no rotation.
    """
    sim = Simulator(initial_eta=np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0]))
    drift = 0.0
    tilt = 0.0
    for _ in range(60):
        sim.advance(1.0)
        drift = max(drift, float(np.linalg.norm(sim.eta[:3] - [0.0, 1.0, 0.0])))
        tilt = max(tilt, float(np.abs(sim.eta[3:]).max()))
    assert sim.time == pytest.approx(60.0)
    assert drift <= 1e-6
    assert tilt <= 1e-9


def _zero_crossings(t: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Times of the sign changes of ``angle``, linearly interpolated."""
    i = np.nonzero(np.sign(angle[:-1]) * np.sign(angle[1:]) < 0)[0]
    return t[i] - angle[i] * (t[i + 1] - t[i]) / (angle[i + 1] - angle[i])


@pytest.mark.parametrize("damped", [False, True], ids=["undamped", "damped"])
@pytest.mark.parametrize("axis", [3, 4], ids=["roll", "pitch"])
def test_roll_pitch_free_decay_period(axis: int, damped: bool) -> None:
    """Period of a 1° release against T = 2π √((I + A) / (W·BG)).

    I is the rigid-body inertia about the CB reduced by the CG–translation coupling,
    I_o − (m z_g)² / (m + a): the free vehicle sways as it rolls. T gets the large-amplitude
    factor 1 + θ₀²/16 and, damped, the factor 1/√(1 − ζ²) of the linear damping,
    ζ = D_l / (2 √(W·BG (I + A))). Measured: 2.616505 s undamped (closed form 2.616506 s),
    2.617940 s damped (closed form 2.617967 s). The tolerance 1e-4 covers the quadratic
    damping's effect on the period; the uncoupled I_o + A would be 0.55 % off.
    """
    zero = (0.0,) * 6
    params = HydroParams() if damped else HydroParams(damping_linear=zero, damping_quadratic=zero)
    sim = Simulator(params=params)
    theta0 = math.radians(1.0)
    eta = np.zeros(6)
    eta[axis] = theta0
    sim.reset(eta)
    n = round(11.5 / sim.timestep)  # four periods and a bit
    angle = np.empty(n)
    for i in range(n):
        sim.step(1)
        angle[i] = sim.eta[axis]
    t = sim.timestep * np.arange(1, n + 1)
    crossings = _zero_crossings(t, angle)
    assert crossings.size >= 8
    measured = 2.0 * (crossings[8] - crossings[0]) / 8.0

    v = sim.vehicle
    m, a, z_g = v.mass, v.added_mass, v.center_of_gravity[2]
    restoring = v.weight * (-z_g)  # W·BG [N m/rad], CB at the origin
    inertia = v.inertia_origin[axis - 3, axis - 3] + v.added_inertia[axis - 3]
    inertia_eff = inertia - (m * z_g) ** 2 / (m + a)
    zeta = params.damping_linear[axis] / (2.0 * math.sqrt(restoring * inertia_eff))
    closed_form = (
        2.0
        * math.pi
        * math.sqrt(inertia_eff / restoring)
        * (1.0 + theta0**2 / 16.0)
        / math.sqrt(1.0 - zeta**2)
    )
    assert measured == pytest.approx(closed_form, rel=1e-4)
    peaks = [np.abs(angle[(t > c0) & (t < c1)]).max() for c0, c1 in itertools.pairwise(crossings)]
    if damped:
        assert all(later < earlier for earlier, later in itertools.pairwise(peaks))
    else:
        assert max(peaks) == pytest.approx(theta0, rel=1e-3)


def test_released_vehicle_drifts_with_the_current() -> None:
    """At rest in a constant current, the vehicle's velocity converges to the water's.

    |v − V_c| falls monotonically (sampled every second) and is below 1e-4 m/s after 300 s
    (the linear-damping time constant (m + a) / D_l is 39 s). Measured: 2.4e-5 m/s.
    """
    current_mps = np.array([0.3, -0.2, 0.1])
    sim = Simulator(current=ConstantCurrent(tuple(current_mps)))
    slip = []
    for _ in range(300):
        sim.advance(1.0)
        slip.append(float(np.linalg.norm(sim.data.qvel[:3] - current_mps)))
    assert all(later <= earlier for earlier, later in itertools.pairwise(slip))
    assert slip[-1] < 1e-4
    assert np.abs(sim.data.qvel[3:6]).max() < 1e-6
    assert np.linalg.norm(sim.nu_relative[:3]) == pytest.approx(slip[-1], rel=1e-9, abs=1e-15)


def test_energy_never_increases_without_thrust_in_still_water() -> None:
    """E = ½ νᵀ (M_RB + M_A) ν + m g z_G − ρ g V z_B, evaluated at every step for 20 s.

    Started tilted (0.3, −0.2, 0.1 rad) and moving in all six DOFs. Each step's change is
    ≤ 1e-12 J (rounding); the total falls from −2.2 J to −35.4 J.
    """
    sim = Simulator()
    params = fr.ReferenceParams.from_vehicle(sim.vehicle)
    sim.reset(np.array([0, 0, 0, 0.3, -0.2, 0.1]), np.array([0.4, -0.3, 0.2, 0.5, -0.4, 0.8]))
    n = round(20.0 / sim.timestep)
    energy = np.empty(n + 1)
    for i in range(n + 1):
        energy[i] = fr.mechanical_energy(params, sim.data.qpos[:3], sim.data.qpos[3:7], sim.nu)
        sim.step(1)
    assert np.diff(energy).max() <= 1e-12
    assert energy[-1] < energy[0] - 30.0
