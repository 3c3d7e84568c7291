"""The four controllers on the real ODIN simulator (``runs.loop.closed_loop.run``).

- station keeping at the origin in a constant 0.05 m/s current on x, y, z;
- a short straight line (``PaperPath`` with a smooth approach) in the same current;
- the region controller's Lyapunov balance without disturbance (see ``test_region_lyapunov``).

Every run is 1 kHz control on the 1 ms physics step, velocity over ground fed back.
"""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.control.reference import PaperPath
from odin_sim.control.regions import SphereRegion
from odin_sim.control.registry import PAPER_CONTROLLERS, make_gains
from odin_sim.hydro.currents import ConstantCurrent, NoCurrent
from odin_sim.hydro.model import ThrusterParams, build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.scenarios import make_scenario

RADIUS = 0.2
CURRENT = (0.05, 0.05, 0.05)
POINT_CONTROLLERS = ("smc", "fuzzy_smc", "stsmc")
STATION_TOL = 0.05  # [m] point controllers (the requirement)
REGION_TOL = RADIUS + 0.02  # [m] region controller (the requirement)
# Regression guards, well below those requirements: over ground a 0.05 m/s current is a matched
# disturbance of about 0.60 N per axis (the sphere's drag on ‖V_c‖ = 0.087 m/s) that every
# controller rejects (measured 1.7e-5 to 4.8e-5 m for the point controllers, 9.2e-4 m for the
# region one); these bounds leave a factor of about 2 and catch an order-of-magnitude
# regression the requirements would let through.
STATION_GUARD = 1e-4  # [m]
REGION_GUARD = 2e-3  # [m]


def scenario(**overrides: object) -> Scenario:
    values: dict[str, object] = {
        "duration_s": 60.0,
        "velocity_feedback": "ground",
        "region": SphereRegion(RADIUS),
        "current": ConstantCurrent(CURRENT),
        "perturbation_window_s": (0.0, 60.0),
    }
    return make_scenario(**{**values, **overrides})


def _error(signals) -> np.ndarray:
    return np.linalg.norm(signals.position_error, axis=1)


# ------------------------------------------------------------------ station keeping


@pytest.fixture(scope="module")
def station():
    return {name: run(scenario(), name).signals for name in PAPER_CONTROLLERS}


@pytest.mark.parametrize("name", PAPER_CONTROLLERS)
def test_station_keeping_in_a_current(station, name):
    """Start at rest at the set point, current on from t = 0, 60 s. The vehicle starts at its
    target, so the only transient is the current's onset; the bound is asserted over the whole
    run (which implies it after 10 s too): point controllers within 0.05 m, the region
    controller inside r + 0.02 m. Attitude stays level (desired attitude 0) within 1°."""
    signals = station[name]
    error = _error(signals)
    bound = REGION_TOL if name == "region_stsmc" else STATION_TOL
    assert error.max() <= bound, f"{name}: max |Δp| = {error.max():.4g} m"
    guard = REGION_GUARD if name == "region_stsmc" else STATION_GUARD
    assert error.max() <= guard, f"{name}: max |Δp| = {error.max():.4g} m (regression guard)"
    assert np.abs(signals.eta[:, 3:]).max() < np.radians(1.0)


@pytest.mark.parametrize("name", PAPER_CONTROLLERS)
def test_station_keeping_thrust_cancels_the_current_drag(station, name):
    """Held still in the current, the thrusters must cancel the drag on ν_r = −[Rᵀ V_c; 0]:
    mean body force over [30, 60] s = −(D_l + D_q ‖V_c‖) V_c, the sphere's isotropic drag
    (level attitude, the heading stays ≈ 0, so body ≈ world axes; the per-axis form would give
    a quadratic part √3 smaller in this diagonal current) — the disturbance is real and is
    being rejected."""
    signals = station[name]
    hydro = HydroParams()
    assert hydro.quadratic_drag == "isotropic"
    vc = np.asarray(CURRENT)
    drag = np.asarray(hydro.damping_linear[:3]) + np.asarray(
        hydro.damping_quadratic[:3]
    ) * np.linalg.norm(vc)
    expected = -drag * vc
    late = signals.time_s >= 30.0
    mean_force = signals.wrench_realized[late, :3].mean(axis=0)
    np.testing.assert_allclose(mean_force, expected, rtol=0.02)


# ------------------------------------------------------------------ a short straight line

LINE = PaperPath(
    initial_m=(0.0, 0.0, 0.0),
    start_tracking_m=(0.3, 0.0, -0.2),
    finish_m=(1.0, 0.2, 0.0),
    approach="smooth",
    approach_duration_s=10.0,
    line_duration_s=15.0,
)
LINE_DURATION = 35.0  # 10 s of hold after the line's end


@pytest.fixture(scope="module")
def line():
    sc = scenario(path=LINE, duration_s=LINE_DURATION, perturbation_window_s=(0.0, LINE_DURATION))
    return {name: run(sc, name).signals for name in PAPER_CONTROLLERS}


def test_line_is_within_the_super_twisting_authority():
    """Premise of the line test. A super-twisting loop keeps its sliding mode while the rate of
    the force it must supply stays below K (Moreno's condition K > L): here
    L ≈ (m + a)·max|d³p_d/dt³| + drag rate, which must be below the Table 2 K = 5 N/s. The
    drag rate of F = (D_l + D_q ‖v_r‖) v_r, v_r = v − V_c, per axis is at most
    (D_l + D_q ‖v_r‖)|a_i| + D_q ‖a‖ |v_r,i|, with ‖v_r‖ ≤ ‖v‖ + ‖V_c‖. (The
    paper's longer, faster line, 1.5 m in 10 s, needs ≈ 18 N/s: STSMC then loses the sliding
    mode and oscillates by ±0.4 m, which is tuning, not a defect.)"""
    t = np.arange(0.0, LINE_DURATION, 1e-3)
    _, v, a = LINE.sample(t)
    jerk = np.gradient(a, t, axis=0)
    vehicle = build_model()
    m = vehicle.mass + vehicle.added_mass
    hydro = HydroParams()
    assert hydro.quadratic_drag == "isotropic"
    d_l, d_q = np.asarray(hydro.damping_linear[:3]), np.asarray(hydro.damping_quadratic[:3])
    speed = np.linalg.norm(v, axis=1) + np.linalg.norm(CURRENT)
    drag_rate = (d_l + d_q * speed[:, None]) * np.abs(a) + d_q * (
        np.abs(v) + np.abs(CURRENT)
    ) * np.linalg.norm(a, axis=1)[:, None]
    rate = m * np.abs(jerk) + drag_rate
    assert rate.max() < make_gains("stsmc").K
    assert np.linalg.norm(LINE.finish_m - LINE.initial_m) > 1.0  # it does go somewhere


@pytest.mark.parametrize("name", PAPER_CONTROLLERS)
def test_tracks_a_short_line(line, name):
    """Along the whole path the point controllers stay within 0.05 m of p_d(t) and the region
    controller inside r + 0.02 m; over the last 5 s (the path holds its finish from 25 s)
    each is near the finish point by the same bounds."""
    signals = line[name]
    error = _error(signals)
    bound = REGION_TOL if name == "region_stsmc" else STATION_TOL
    assert error.max() <= bound, f"{name}: max |Δp| = {error.max():.4g} m"
    late = signals.time_s >= LINE_DURATION - 5.0
    to_finish = np.linalg.norm(signals.eta[late, :3] - LINE.finish_m, axis=1)
    assert to_finish.max() <= bound, f"{name}: |p − finish| = {to_finish.max():.4g} m"


# ------------------------------------------------------------------ Lyapunov balance

LYAPUNOV_DURATION = 20.0
LYAPUNOV_ETA0 = [0.5, -0.4, 0.3, 0.15, -0.1, 0.4]  # 0.71 m off, outside the region, tilted
WINDOW_S = 0.05
# Discretization allowance, relative to the gross energy flux ∫(|sᵀτ_st| + δ) dt: the balance
# residual is first order in the step (measured: 0.14 % of the flux at 1 ms, 0.07 % at 0.5 ms,
# λ_p = 0), coming half from the semi-implicit Euler step and half from the thrusters' one-step
# delay (below). 0.5 % leaves 3.5x margin; a 20 % model error makes it 7 %.
RELATIVE_TOL = 5e-3


@pytest.fixture(scope="module", params=[0.0, 1.0], ids=["lam_p=0", "lam_p=1"])
def lyapunov_run(request):
    sc = scenario(
        duration_s=LYAPUNOV_DURATION,
        initial_eta=LYAPUNOV_ETA0,
        current=NoCurrent(),
        perturbation_window_s=(float("nan"), float("nan")),
        # thruster lag 0.1 ms, saturation out of reach: see test_region_lyapunov
        thrusters=ThrusterParams(time_constant=1e-4, max_thrust=1e6),
        controller_gains={"region_stsmc": {"lam_p": request.param}},
    )
    return run(sc, "region_stsmc"), sc


def test_region_lyapunov(lyapunov_run):
    """What the region STSMC's Lyapunov argument (Eq. 27-33, body-frame reading) really gives.

    Exact model (model_error 0: M̂ = M, Ĉ, D̂, ĝ the simulated vehicle's), no current, so the
    vehicle obeys M ν̇ + C(ν)ν + D(ν)ν + g(η) = τ with C skew. With τ = τ_eq + τ_st,
    τ_eq = M ν̇_r + C(ν)ν_r + D(ν)ν_r + g − Rᵀ Δe (position rows) and s = ν − ν_r:

        M ṡ = τ_st − C(ν) s − D(ν) s − [Rᵀ Δe; 0].

    With V₁ = ½ sᵀ M s + P(Δp), P = k_p/2 max(0, f)², Ṗ = Δeᵀ Δṗ, and the position rows of
    ν_r, R ν_r,p = ṗ_d − λ_p Δp − α Δe:

        V̇₁ = sᵀ τ_st − sᵀ D(ν) s − α |Δe|² − λ_p Δeᵀ Δp  =: sᵀ τ_st − δ,   δ ≥ 0

    (sᵀ C s = 0; Δeᵀ Δp = 2 k_p f |Δp|² ≥ 0). The super-twisting power sᵀ τ_st =
    −κ Σ|s_i|^{3/2} + sᵀ z has no sign (z is an integral state), and the closed loop is not the
    scalar ṡ_i = τ_st,i of Moreno's quadratic form (M couples the DOFs, C, D and Δe enter ṡ), so
    neither V₁ nor Eq. 27 (V₁ + ζᵀ P̄ ζ) is monotone — the paper's Eq. 31 simply drops sᵀ τ_st.
    What must hold, and is tested:

    1. the balance V₁(t) − V₁(0) = ∫₀ᵗ (sᵀ τ_st − δ) dt, to RELATIVE_TOL of the gross flux;
    2. W(t) = V₁(t) − ∫₀ᵗ sᵀ τ_st dt is non-increasing: over every 50 ms window
       ΔW ≤ RELATIVE_TOL × the window's gross flux (in continuous time ΔW = −∫δ ≤ 0).

    τ_st is rebuilt from the recorded s: z_k = −K dt Σ_{j<k} sgn s_j (z advances after use).
    The identity needs the realized wrench to be the commanded one: with the default 50 ms
    thruster lag the term sᵀ(τ_realized − τ_cmd) is not small and W rises (measured: +0.16 J per
    window); with a 0.1 ms lag (filterexact: the thrust equals the previous step's command to
    e⁻¹⁰) the only difference is the unavoidable one-step delay, an O(dt) error like the
    integrator's. max_thrust = 1e6 N keeps the allocation from scaling the wrench down.
    """
    result, sc = lyapunov_run
    signals, gains, vehicle = result.signals, result.gains, result.vehicle
    t = signals.time_s
    dt = float(t[1] - t[0])
    s = signals.sliding
    nu = signals.nu
    dp = signals.position_error

    M = vehicle.rigid_body_mass_matrix() + vehicle.added_mass_matrix()
    kp = sc.region.kp
    f = np.einsum("ki,ki->k", dp, dp) - sc.region.radius_m**2
    f_plus = np.maximum(f, 0.0)
    potential = 0.5 * kp * f_plus**2
    region_error = (kp * f_plus)[:, None] * 2.0 * dp
    V1 = 0.5 * np.einsum("ki,ij,kj->k", s, M, s) + potential

    sg = np.sign(s)
    z = -gains.K * dt * np.vstack([np.zeros((1, 6)), np.cumsum(sg, axis=0)[:-1]])
    tau_st = -gains.kappa * np.sqrt(np.abs(s)) * sg + z
    power_st = np.einsum("ki,ki->k", s, tau_st)
    # D(ν) of the isotropic hull: D_l + D_q ‖ν₁‖ on the translation, D_l + D_q |ν_i| on the rotation
    assert sc.hydro.quadratic_drag == "isotropic"
    speed = np.abs(nu)
    speed[:, :3] = np.linalg.norm(nu[:, :3], axis=1)[:, None]
    damping = np.asarray(sc.hydro.damping_linear) + np.asarray(sc.hydro.damping_quadratic) * speed
    delta = (
        np.einsum("ki,ki->k", damping * s, s)
        + gains.alpha * np.einsum("ki,ki->k", region_error, region_error)
        + gains.lam_p * np.einsum("ki,ki->k", region_error, dp)
    )  # δ ≥ 0 term by term (see above): asserting it here could not fail

    def integral(x: np.ndarray) -> np.ndarray:  # trapezoid, from 0
        return np.concatenate([[0.0], np.cumsum(0.5 * (x[1:] + x[:-1]) * dt)])

    flux = integral(np.abs(power_st) + delta)
    # the run is not trivial: the vehicle starts outside the region, V₁ falls by > 99 %, and the
    # super-twisting power is a large part of the balance
    assert potential[0] > 0.05
    assert V1[-1] < 1e-2 * V1[0]
    assert integral(np.abs(power_st))[-1] > 0.1 * V1[0]

    # 1. the balance
    residual = V1 - V1[0] - integral(power_st - delta)
    assert np.abs(residual).max() <= RELATIVE_TOL * flux[-1], (
        f"balance residual {np.abs(residual).max():.3e} J, flux {flux[-1]:.3e} J"
    )

    # 2. W non-increasing
    W = V1 - integral(power_st)
    n = round(WINDOW_S / dt)
    dW = W[n::n] - W[:-n:n]
    allowance = RELATIVE_TOL * (flux[n::n] - flux[:-n:n])
    worst = int(np.argmax(dW - allowance))
    assert np.all(dW <= allowance), (
        f"W rose by {dW[worst]:.3e} J in the window ending at {t[n::n][worst]:.2f} s"
    )
