"""The region STSMC's reference (Eq. 21-22) and the nominal model terms of its equivalent control.

- ν̇_r from ``region_reference`` is the time derivative of its ν_r along a smooth, consistent
  trajectory (η̇ = J(η) ν) with the vehicle outside the region (Δe ≠ 0), for λ_p = 0 and 1;
- the Kirchhoff Coriolis form is skew-symmetric and gives Kirchhoff's equations;
- ĝ(η) is zero at level attitude with neutral trim and is the closed-form restoring term
  W·BG·[cosθ sinφ, sinθ, 0] otherwise, with the sign MuJoCo's vehicle agrees with.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.control.interface import gain_vector
from odin_sim.control.kinematics import jacobian_inv, rotation_matrix
from odin_sim.control.model_terms import coriolis_times, nominal_model, restoring
from odin_sim.control.region_stsmc import RegionSTSMCGains, region_reference
from odin_sim.control.regions import SphereRegion
from odin_sim.hydro.model import build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.simulator import Simulator

RNG = np.random.default_rng(7)
REGION = SphereRegion(radius_m=0.2, kp=1.0)

# central-difference step [s]: the trajectory's time scales are >= 1 s, so the truncation error
# h²/6·|d³ν_r/dt³| is ~2e-9·|d³ν_r/dt³| (≲ 1e-7 here) and the rounding error ε·|ν_r|/h ~ 1e-12.
H_STEP = 1e-4
# tolerance on ν̇_r [m/s², rad/s²]: 10x the truncation estimate above, and 4-5 orders of magnitude
# below the terms under test (J̇⁻¹η̇_r and α H Δṗ, both asserted > 1e-2 below).
FD_TOL = 1e-6


# ------------------------------------------------------------------ a smooth consistent trajectory


def _pose(t: float) -> tuple[np.ndarray, np.ndarray]:
    """η(t) and η̇(t): a translating, rolling, pitching and yawing vehicle."""
    eta = np.array([
        1.0 + 0.3 * math.sin(0.9 * t),
        -0.5 + 0.2 * math.cos(1.3 * t),
        0.3 + 0.4 * math.sin(0.6 * t),
        0.3 * math.sin(0.8 * t),
        0.25 * math.cos(0.7 * t),
        0.4 + 0.6 * math.sin(0.5 * t),
    ])  # fmt: skip
    eta_dot = np.array([
        0.27 * math.cos(0.9 * t),
        -0.26 * math.sin(1.3 * t),
        0.24 * math.cos(0.6 * t),
        0.24 * math.cos(0.8 * t),
        -0.175 * math.sin(0.7 * t),
        0.3 * math.cos(0.5 * t),
    ])  # fmt: skip
    return eta, eta_dot


def _desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """p_d(t), v_d = ṗ_d, a_d = p̈_d."""
    p = np.array([0.2 * math.cos(0.4 * t), 0.3 * math.sin(0.5 * t), -0.1 + 0.1 * t])
    v = np.array([-0.08 * math.sin(0.4 * t), 0.15 * math.cos(0.5 * t), 0.1])
    a = np.array([-0.032 * math.cos(0.4 * t), -0.075 * math.sin(0.5 * t), 0.0])
    return p, v, a


def _state(t: float) -> tuple[np.ndarray, np.ndarray]:
    """η(t) and the body velocity ν(t) = J⁻¹(η) η̇ that is consistent with it."""
    eta, eta_dot = _pose(t)
    return eta, jacobian_inv(eta) @ eta_dot


def _reference(gains: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    eta, nu = _state(t)
    p_d, v_d, a_d = _desired(t)
    kinds, params, kp = REGION.arrays()
    nu_r, nu_r_dot, de = np.empty(6), np.empty(6), np.empty(3)
    region_reference(gains, eta, nu, p_d, v_d, a_d, kinds, params, kp, nu_r, nu_r_dot, de)
    return nu_r, nu_r_dot, de


def test_trajectory_is_consistent_and_outside_the_region():
    """Preconditions of the finite-difference test: η̇ is the derivative of η, and f > 0."""
    for t in np.linspace(0.0, 3.0, 13):
        eta_p, _ = _pose(t + H_STEP)
        eta_m, _ = _pose(t - H_STEP)
        _, eta_dot = _pose(t)
        np.testing.assert_allclose((eta_p - eta_m) / (2 * H_STEP), eta_dot, atol=1e-8)
        p_d, _, _ = _desired(t)
        dp = _pose(t)[0][:3] - p_d
        assert dp @ dp - REGION.radius_m**2 > 0.1  # well outside: Δe ≠ 0, H smooth


@pytest.mark.parametrize("lam_p", [0.0, 1.0])
def test_nu_r_dot_is_the_derivative_of_nu_r(lam_p):
    """ν̇_r (Eq. 22: d/dt J⁻¹, η̈_d, Δṗ and the Hessian term αHΔṗ) = dν_r/dt by central
    differences, to FD_TOL (see its derivation at the top of the module)."""
    gains = gain_vector(RegionSTSMCGains(lam_p=lam_p))
    worst = 0.0
    for t in np.linspace(0.0, 3.0, 25):
        nu_r_p, _, _ = _reference(gains, t + H_STEP)
        nu_r_m, _, _ = _reference(gains, t - H_STEP)
        _, nu_r_dot, de = _reference(gains, t)
        assert np.linalg.norm(de) > 0.1
        fd = (nu_r_p - nu_r_m) / (2 * H_STEP)
        worst = max(worst, float(np.max(np.abs(fd - nu_r_dot))))
    assert worst < FD_TOL, f"max |ν̇_r − FD| = {worst:.3e}"


def test_the_finite_difference_test_sees_every_term():
    """The rotation term J̇⁻¹ η̇_r and the region term α H Δṗ are each ≫ FD_TOL on this
    trajectory, so a ν̇_r missing either would fail the test above."""
    gains = gain_vector(RegionSTSMCGains())
    alpha = RegionSTSMCGains().alpha
    rotation_term = 0.0
    region_term = 0.0
    for t in np.linspace(0.0, 3.0, 7):
        eta, nu = _state(t)
        eta_p, _ = _state(t + H_STEP)
        eta_m, _ = _state(t - H_STEP)
        nu_r, _, _ = _reference(gains, t)
        eta_r_dot = np.linalg.solve(jacobian_inv(eta), nu_r)
        j_inv_dot = (jacobian_inv(eta_p) - jacobian_inv(eta_m)) / (2 * H_STEP)
        rotation_term = max(rotation_term, float(np.linalg.norm(j_inv_dot @ eta_r_dot)))
        p_d, v_d, _ = _desired(t)
        dp_dot = rotation_matrix(*eta[3:]) @ nu[:3] - v_d
        H = REGION.error_jacobian(eta[:3] - p_d)
        region_term = max(region_term, float(np.linalg.norm(alpha * H @ dp_dot)))
    assert rotation_term > 1e-2
    assert region_term > 1e-2


# ------------------------------------------------------------------ Coriolis and restoring terms


@pytest.fixture(scope="module")
def vehicle():
    return build_model()


def _coriolis_matrix(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    C = np.empty((6, 6))
    out = np.empty(6)
    for j in range(6):
        coriolis_times(M, nu, np.eye(6)[j], out)
        C[:, j] = out
    return C


@pytest.mark.parametrize("model_error", [0.0, 0.3])
def test_coriolis_is_skew_symmetric(vehicle, model_error):
    """xᵀ Ĉ(ν) x = 0 for every x, ν (Ĉ + Ĉᵀ = 0): M̂ is constant, so Ṁ̂ − 2Ĉ is skew."""
    M = nominal_model(vehicle, model_error).mass_matrix
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    out = np.empty(6)
    for _ in range(20):
        nu = RNG.normal(size=6)
        x = RNG.normal(size=6)
        coriolis_times(M, nu, x, out)
        scale = np.linalg.norm(M @ nu) * (x @ x)
        assert abs(x @ out) <= 1e-13 * scale
        C = _coriolis_matrix(M, nu)
        np.testing.assert_allclose(C + C.T, 0.0, atol=1e-13 * np.abs(C).max())


def test_coriolis_gives_kirchhoffs_equations(vehicle):
    """Ĉ(ν) ν = [ω × h₁; v × h₁ + ω × h₂] with [h₁; h₂] = M̂ ν (Fossen 2011, Eq. 3.46 / 6.43),
    computed here with numpy's cross product, independently of the kernel."""
    M = nominal_model(vehicle).mass_matrix
    out = np.empty(6)
    for _ in range(10):
        nu = RNG.normal(size=6)
        h = M @ nu
        v, w = nu[:3], nu[3:]
        expected = np.concatenate([np.cross(w, h[:3]), np.cross(v, h[:3]) + np.cross(w, h[3:])])
        coriolis_times(M, nu, nu, out)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12 * np.abs(h).max())


def _g(coefficients: np.ndarray, phi: float, theta: float, psi: float) -> np.ndarray:
    out = np.empty(6)
    restoring(coefficients, rotation_matrix(phi, theta, psi), out)
    return out


def test_restoring_is_zero_level_with_neutral_trim(vehicle):
    """W = B, CG straight below CB: ĝ(level) = 0 at any heading."""
    c = nominal_model(vehicle).coefficients
    W, B = c[12], c[13]
    assert W == pytest.approx(B, rel=1e-12)
    np.testing.assert_allclose(c[14:16], 0.0, atol=1e-12)  # CG horizontally at the CB
    for psi in (0.0, 1.0, -2.5):
        np.testing.assert_allclose(_g(c, 0.0, 0.0, psi), 0.0, atol=1e-9 * W)


@pytest.mark.parametrize(
    ("phi", "theta", "psi"),
    [(0.2, 0.0, 0.0), (-0.35, 0.0, 0.7), (0.0, 0.25, 0.0), (0.0, -0.4, -1.0), (0.3, -0.2, 2.0)],
)
def test_restoring_moment_closed_form(vehicle, phi, theta, psi):
    """ĝ = [0; W·BG·cosθ sinφ; W·BG·sinθ; 0] (Fossen 2011, Eq. 4.6 with x_g = y_g = 0,
    written z-up), BG = z_b − z_g > 0: the restoring roll moment K = −ĝ₄ has the sign of −φ."""
    c = nominal_model(vehicle).coefficients
    W = c[12]
    bg = c[19] - c[16]
    assert bg > 0.01  # CG below CB
    g = _g(c, phi, theta, psi)
    expected = np.array(
        [0, 0, 0, W * bg * math.cos(theta) * math.sin(phi), W * bg * math.sin(theta), 0]
    )
    np.testing.assert_allclose(g, expected, atol=1e-9 * W)
    if phi != 0.0:
        assert np.sign(-g[3]) == -np.sign(phi)  # rolls back
    if theta != 0.0:
        assert np.sign(-g[4]) == -np.sign(theta)  # pitches back


def test_restoring_force_of_net_buoyancy():
    """B − W = 2 N: ĝ₃ = −2 N level (ĝ is on the left of Mν̇ + … + ĝ = τ: the vehicle rises)."""
    vehicle = build_model(HydroParams(net_buoyancy=2.0))
    c = nominal_model(vehicle).coefficients
    assert c[13] - c[12] == pytest.approx(2.0, rel=1e-9)
    g = _g(c, 0.0, 0.0, 0.3)
    np.testing.assert_allclose(g[:3], [0.0, 0.0, -2.0], atol=1e-9)


def test_restoring_term_agrees_with_the_mujoco_vehicle():
    """Released at rest at a tilted attitude (ν = 0: no Coriolis, no damping), MuJoCo's first
    step gives ν̇ = −M̂⁻¹ ĝ(η): the controller's M̂ and ĝ are the simulated vehicle's."""
    eta0 = np.array([0.0, 0.0, 0.0, 0.3, -0.2, 0.5])
    sim = Simulator(initial_eta=eta0)
    dt = sim.timestep
    nominal = nominal_model(sim.vehicle)
    g = _g(nominal.coefficients, *eta0[3:])
    expected = -np.linalg.solve(nominal.mass_matrix, g)
    sim.step(1)
    measured = sim.nu / dt
    assert np.abs(expected[3:]).max() > 0.1  # a real angular acceleration [rad/s²]
    np.testing.assert_allclose(measured, expected, atol=1e-6 * np.abs(expected).max())
