"""Each controller's distinguishing law, read back from a closed-loop run's recorded signals.

The compiled loop records, per control step, the measured state (over ground here, so ν is
what the controller read), the sliding variable s and the wrench τ the controller asked for
(before allocation). The laws are rebuilt here in NumPy from those records and the paper's
equations, not from the controller kernels:

- SMC (Eq. 34): τ = −K sgn s + k_s ∫ν_r dt;
- fuzzy SMC (Eq. 38): |τ − k_s ∫ν_r dt| = K_f(s, ṡ) with K_f from scikit-fuzzy's own
  Mamdani inference of Table 1 (``fuzzy_gain_direct``), in a run where s varies enough that
  K_f spans more than 0.3 N (8.2 to 8.6 N);
- STSMC (Eq. 39): τ = −κ|s|^½ sgn s + z + k_s ∫ν_r dt with z = −K Σ sgn s dt (ż = −K sgn s);
- region STSMC (Eq. 18, 21): s = ν − J⁻¹(η)[ṗ_d − λ_p Δp − α Δe; −λΘ] with Δe = 2k_p f⁺Δp
  (zero inside the region), and the jump of τ at each step is −κ times that of |s|^½ sgn s
  (the equivalent control is smooth, z moves by K dt): κ fitted from the record.

These catch wrong or swapped gains and a fuzzy gain replaced by a constant.
"""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.control.fuzzy_gain import fuzzy_gain_direct
from odin_sim.control.registry import make_gains
from odin_sim.hydro.currents import ConstantCurrent
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.scenarios import make_scenario

START = [1.2, -0.9, 0.6, 0.1, -0.08, 0.3]  # [m, rad]: off the set point, tilted, yawed
LAW_TOL = 1e-9  # [N, m/s]: the same arithmetic in another order


def scenario(duration_s: float, **overrides: object) -> Scenario:
    values: dict[str, object] = {
        "duration_s": duration_s,
        "velocity_feedback": "ground",
        "initial_eta": START,
        "current": ConstantCurrent((0.05, 0.05, 0.05)),
        "perturbation_window_s": (0.0, duration_s),
    }
    return make_scenario(**{**values, **overrides})


def rotation(eta: np.ndarray) -> np.ndarray:
    """(N, 3, 3) body-to-world rotations of ZYX Euler angles (Fossen's R)."""
    phi, theta, psi = eta[:, 3], eta[:, 4], eta[:, 5]
    c, s = np.cos, np.sin
    return np.stack(
        [
            np.stack([c(psi) * c(theta), -s(psi) * c(phi) + c(psi) * s(theta) * s(phi),
                      s(psi) * s(phi) + c(psi) * c(phi) * s(theta)], axis=-1),
            np.stack([s(psi) * c(theta), c(psi) * c(phi) + s(phi) * s(theta) * s(psi),
                      -c(psi) * s(phi) + s(theta) * s(psi) * c(phi)], axis=-1),
            np.stack([-s(theta), c(theta) * s(phi), c(theta) * c(phi)], axis=-1),
        ],
        axis=-2,
    )  # fmt: skip


def euler_rate_inverse(eta: np.ndarray) -> np.ndarray:
    """(N, 3, 3) T⁻¹(Θ): body angular velocity from Euler-angle rates (Fossen, ZYX)."""
    phi, theta = eta[:, 3], eta[:, 4]
    c, s = np.cos, np.sin
    zero, one = np.zeros_like(phi), np.ones_like(phi)
    return np.stack(
        [
            np.stack([one, zero, -s(theta)], axis=-1),
            np.stack([zero, c(phi), c(theta) * s(phi)], axis=-1),
            np.stack([zero, -s(phi), c(theta) * c(phi)], axis=-1),
        ],
        axis=-2,
    )


def before_each_step(x: np.ndarray, dt: float) -> np.ndarray:
    """dt Σ_{j<k} x_j: an integral state that is used, then advanced."""
    return dt * np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)[:-1]])


def integral_of_nu_r(signals, dt: float) -> np.ndarray:
    """∫ν_r dt as the point controllers hold it: ν_r = ν − s."""
    return before_each_step(signals.nu - signals.sliding, dt)


@pytest.fixture(scope="module")
def point_runs():
    return {name: run(scenario(5.0), name) for name in ("smc", "fuzzy_smc", "stsmc")}


def test_smc_switches_with_amplitude_k(point_runs):
    result = point_runs["smc"]
    sig, g = result.signals, result.gains
    dt = float(sig.time_s[1] - sig.time_s[0])
    expected = -g.K * np.sign(sig.sliding) + g.k_s * integral_of_nu_r(sig, dt)
    np.testing.assert_allclose(sig.wrench_command, expected, rtol=0, atol=LAW_TOL)
    assert (g.K, g.k_s) == (20.0, 0.01)  # Table 2
    # the run exercises the law: s changes sign, and ∫ν_r is not negligible
    assert np.any(np.diff(np.sign(sig.sliding), axis=0) != 0)
    assert np.abs(g.k_s * integral_of_nu_r(sig, dt)).max() > 1e-3


def test_stsmc_integrates_minus_k_sgn_s(point_runs):
    result = point_runs["stsmc"]
    sig, g = result.signals, result.gains
    dt = float(sig.time_s[1] - sig.time_s[0])
    s = sig.sliding
    z = -g.K * before_each_step(np.sign(s), 1.0) * dt
    expected = -g.kappa * np.sqrt(np.abs(s)) * np.sign(s) + z + g.k_s * integral_of_nu_r(sig, dt)
    np.testing.assert_allclose(sig.wrench_command, expected, rtol=0, atol=LAW_TOL)
    assert (g.kappa, g.K) == (25.0, 5.0)  # Table 2
    assert np.abs(z).max() > 1.0  # the integral term matters in this run [N]


def test_fuzzy_gain_follows_table_1_at_the_measured_s(point_runs):
    """The applied switching amplitude |τ_i − k_s ∫ν_r| against skfuzzy's inference at the
    recorded (s_i, ṡ_i), ṡ the backward difference (zero at the first step)."""
    result = point_runs["fuzzy_smc"]
    sig, g = result.signals, result.gains
    dt = float(sig.time_s[1] - sig.time_s[0])
    s = sig.sliding
    s_dot = np.vstack([np.zeros((1, 6)), np.diff(s, axis=0) / dt])
    applied = np.abs(sig.wrench_command - g.k_s * integral_of_nu_r(sig, dt))
    # samples spread over the range of |s| the run reaches, on every DOF
    rows, cols = np.nonzero(np.abs(s) > 0)
    order = np.argsort(np.abs(s[rows, cols]))
    picks = order[np.linspace(0, order.size - 1, 40).astype(int)]
    expected = np.array([fuzzy_gain_direct(s[r, c], s_dot[r, c]) for r, c in
                         zip(rows[picks], cols[picks], strict=True)])  # fmt: skip
    got = applied[rows[picks], cols[picks]]
    assert np.ptp(expected) > 0.3, "premise: K_f must vary over the run [N]"
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-3)  # surface interpolation


REGION_STARTS = {
    "outside": [0.45, -0.3, 0.25, 0.1, -0.08, 0.3],  # 0.6 m off: Δe ≠ 0 throughout
    "inside": [0.08, -0.05, 0.04, 0.1, -0.08, 0.3],  # 0.1 m off: Δe = 0 throughout
}


@pytest.fixture(scope="module", params=list(REGION_STARTS))
def region_run(request):
    sc = scenario(15.0, initial_eta=REGION_STARTS[request.param])
    return run(sc, "region_stsmc"), sc, request.param


def test_region_reference_has_no_region_term_inside(region_run):
    """s = ν − J⁻¹[ṗ_d − λ_p Δp − αΔe; −λΘ] at every sample, Δe = 2k_p max(0, |Δp|² − r²)Δp
    (Eq. 18, 21): inside the region the position rows of ν_r are the path's velocity alone."""
    result, sc, start = region_run
    sig, g = result.signals, result.gains
    dp = sig.position_error
    f_plus = np.maximum(np.sum(dp**2, axis=1) - sc.region.radius_m**2, 0.0)
    de = 2.0 * sc.region.kp * f_plus[:, None] * dp
    p_rate = -g.lam_p * dp - g.alpha * de  # ṗ_d = 0 for a point
    att_rate = -g.lam * sig.eta[:, 3:]
    nu_r = np.concatenate(
        [
            np.einsum("kji,kj->ki", rotation(sig.eta), p_rate),  # Rᵀ
            np.einsum("kij,kj->ki", euler_rate_inverse(sig.eta), att_rate),
        ],
        axis=1,
    )
    np.testing.assert_allclose(sig.sliding, sig.nu - nu_r, rtol=0, atol=LAW_TOL)
    inside = f_plus == 0
    assert inside.mean() == (1.0 if start == "inside" else 0.0), "premise: where the run is"
    assert (g.alpha, g.lam_p) == (0.3, 0.0)


def test_region_switching_gain_is_kappa(region_run):
    """Between two steps the equivalent control moves smoothly and z by K dt, while the
    continuous super-twisting term −κ|s|^½ sgn s jumps: regressing Δτ on Δ(|s|^½ sgn s) over
    the steps where the latter is large (sign flips of s) recovers κ."""
    result = region_run[0]
    sig = result.signals
    x = np.sqrt(np.abs(sig.sliding)) * np.sign(sig.sliding)
    dx = np.diff(x, axis=0).ravel()
    dtau = np.diff(sig.wrench_command, axis=0).ravel()
    big = np.abs(dx) > 2e-3  # [(m/s)^½]: chattering flips, far above the smooth drift
    assert big.sum() > 100
    kappa = -np.sum(dx[big] * dtau[big]) / np.sum(dx[big] ** 2)
    assert kappa == pytest.approx(make_gains("region_stsmc").kappa, rel=0.05)
