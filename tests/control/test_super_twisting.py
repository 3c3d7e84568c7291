"""Super-twisting (Eq. 9-11) against first-order SMC on a scalar plant, Euler at 1 kHz.

Plant ṡ = u + d(t), d = 0.5 sin t + 0.3 cos 2t: |d| ≤ D = 0.8, |ḋ| ≤ L = 1.1.

- Super-twisting u = −κ|s|^½ sgn s + z, ż = −K sgn s (``control.stsmc.super_twisting`` on a
  6-vector, the other five entries zero). The gains satisfy Levant's sufficient condition
  (Levant 1993; Moreno & Osorio 2008) K > L, κ² ≥ 4L(K + L)/(K − L): K = 2L = 2.2,
  κ = 4 (κ² = 16 ≥ 13.2). Theory: s = ṡ = 0 in finite time, z → −d (the integral term
  estimates the disturbance), u continuous; Euler sampling leaves |s| = O(dt²).
- SMC u = −K_smc sgn s with K_smc = 2.0 > D: s reaches zero but the control switches at the
  sampling rate and |s| stays at O(K_smc·dt).

The Table 2 STSMC gains (κ = 25, K = 5) are not used here: on this unit-mass plant κ²·dt = 0.6
is not small and the sampled law chatters (κ acts on the vehicle through M ≈ 194 kg, where
κ/m ≈ 0.13).
"""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.control.stsmc import super_twisting

DT = 1e-3
T_END = 20.0
N = round(T_END / DT)
S0 = 1.0
D_MAX = 0.8
L_MAX = 1.1
KAPPA = 4.0
K_ST = 2.2
K_SMC = 2.0
LATE = 10.0  # [s] start of the window in which steady behaviour is measured


def disturbance(t: np.ndarray | float) -> np.ndarray | float:
    return 0.5 * np.sin(t) + 0.3 * np.cos(2.0 * t)


def _simulate_st() -> tuple[np.ndarray, np.ndarray]:
    s = np.zeros(6)
    s[0] = S0
    z = np.zeros(6)
    tau = np.zeros(6)
    S = np.empty(N)
    U = np.empty(N)
    for k in range(N):
        super_twisting(KAPPA, K_ST, s, z, DT, tau)
        assert not np.any(tau[1:]) and not np.any(s[1:])
        S[k] = s[0]
        U[k] = tau[0]
        s[0] += DT * (tau[0] + disturbance(k * DT))
    return S, U


def _simulate_smc() -> tuple[np.ndarray, np.ndarray]:
    s = S0
    S = np.empty(N)
    U = np.empty(N)
    for k in range(N):
        u = -K_SMC * np.sign(s)
        S[k] = s
        U[k] = u
        s += DT * (u + disturbance(k * DT))
    return S, U


@pytest.fixture(scope="module")
def runs():
    t = np.arange(N) * DT
    return t, _simulate_st(), _simulate_smc()


def _total_variation_per_s(u: np.ndarray) -> float:
    return float(np.abs(np.diff(u)).sum() / (u.size * DT))


def _sign_changes_per_s(u: np.ndarray) -> float:
    sg = np.sign(u)
    return float(np.count_nonzero(sg[1:] != sg[:-1]) / (u.size * DT))


def test_premises():
    """The disturbance bounds and the gain conditions the statements rely on."""
    t = np.linspace(0.0, 2.0 * np.pi, 200001)
    d = disturbance(t)
    d_dot = 0.5 * np.cos(t) - 0.6 * np.sin(2.0 * t)
    assert np.abs(d).max() <= D_MAX
    assert np.abs(d_dot).max() <= L_MAX
    assert K_ST > L_MAX
    assert KAPPA**2 >= 4.0 * L_MAX * (K_ST + L_MAX) / (K_ST - L_MAX)
    assert K_SMC > D_MAX


def test_super_twisting_reaches_and_stays(runs):
    """|s| < 1e-3 from a finite time t_r on (measured t_r ≈ 0.6 s from s₀ = 1; 5 s is only a
    "finite and early" bound), and after LATE the accuracy is O(dt²), far below SMC's O(K·dt)."""
    t, (s, _), _ = runs
    outside = np.flatnonzero(np.abs(s) >= 1e-3)
    assert outside.size > 0  # it did start outside
    t_reach = t[outside[-1] + 1]
    assert t_reach < 5.0
    assert np.abs(s[t >= t_reach]).max() < 1e-3
    assert np.abs(s[t >= LATE]).max() < 0.05 * K_SMC * DT


def test_super_twisting_integral_estimates_the_disturbance(runs):
    """In the second-order sliding mode ṡ ≈ 0, so u ≈ −d; SMC's u − (−d) is ≥ K_smc − D
    at every step (it never equals −d)."""
    t, (_, u_st), (_, u_smc) = runs
    late = t >= LATE
    d = disturbance(t[late])
    assert np.abs(u_st[late] + d).max() < 0.05
    assert np.abs(u_smc[late] + d).min() >= K_SMC - D_MAX - 1e-12


def test_chattering_super_twisting_vs_smc(runs):
    """Chattering indices over [LATE, T_END]: total variation of u per second and sign changes
    of u per second. ST's u is a sampled −d(t) with a jitter of O(κ√|s|) = O(κ²·dt): it
    changes sign only where d itself is within that jitter of zero; SMC's switches at the
    sampling rate."""
    t, (_, u_st), (_, u_smc) = runs
    late = t >= LATE
    u_st, u_smc, d = u_st[late], u_smc[late], disturbance(t[late])
    tv_st, tv_smc = _total_variation_per_s(u_st), _total_variation_per_s(u_smc)
    sc_st, sc_smc = _sign_changes_per_s(u_st), _sign_changes_per_s(u_smc)
    assert sc_smc > 100.0  # switching, not sliding smoothly
    assert tv_smc > 1000.0
    assert tv_st < 0.01 * tv_smc
    assert sc_st < 0.01 * sc_smc
    flips = np.flatnonzero(np.sign(u_st[1:]) != np.sign(u_st[:-1]))
    jitter = np.abs(u_st + d).max()
    assert np.abs(d[flips]).max() <= jitter + np.abs(np.diff(d)).max()


def test_smc_oscillation_amplitude_is_of_order_k_dt(runs):
    """Sampled SMC cannot hold s = 0: once |s| < (K_smc − D)·dt the next step overshoots. The
    oscillation's half peak-to-peak lies in [½ K dt, (K + D) dt] and |s| ≤ (K + D) dt."""
    t, _, (s, _) = runs
    late = s[t >= LATE]
    half_p2p = 0.5 * (late.max() - late.min())
    assert 0.5 * K_SMC * DT <= half_p2p <= (K_SMC + D_MAX) * DT
    assert np.abs(late).max() <= (K_SMC + D_MAX) * DT
