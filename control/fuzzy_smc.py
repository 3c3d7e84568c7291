"""Fuzzy sliding-mode control, Eq. 38: τ = −K_f(s, ṡ) sgn(s) + k_s ∫ν_r dt, per body DOF.

K_f comes from the Mamdani system of Table 1 (``control.fuzzy_gain``), read from its
precomputed surface; ṡ is the backward difference of s over one control step (zero at the
first step). Table 2: K_f in [5, 25], k_s = 0.01.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from odin_sim.control.fuzzy_surface import fuzzy_gain
from odin_sim.control.point_reference import point_sliding, sign
from odin_sim.hydro.validation import require_nonnegative, require_positive

STATE_SIZE = 13  # ∫ν_r dt (6), previous s (6), 1 once a previous s exists


@dataclass(frozen=True)
class FuzzySMCGains:
    """Gains of Eq. 38 (defaults: Table 2); the switching gain is the fuzzy K_f.

    Attributes
    ----------
    k_s : integral gain [N/m, N m/rad]
    lam : λ of the sliding surface [1/s]
    """

    k_s: float = 0.01
    lam: float = 1.0

    def __post_init__(self) -> None:
        require_nonnegative("fuzzy_smc", "k_s", self.k_s)
        require_positive("fuzzy_smc", "lam", self.lam)

    def pack(self) -> np.ndarray:
        """[k_s, λ] for the kernel."""
        return np.array([self.k_s, self.lam])


@njit(cache=True)
def fuzzy_smc_wrench(
    gains: np.ndarray,
    state: np.ndarray,
    dt: float,
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    s_grid: np.ndarray,
    s_dot_grid: np.ndarray,
    table: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
) -> None:
    """Body wrench τ (6,) [N, N m] and s (6,); updates ∫ν_r and the stored s in ``state``."""
    k_s, lam = gains[0], gains[1]
    nu_r = np.empty(6)
    point_sliding(eta, nu, p_d, v_d, lam, nu_r, s)
    have_previous = state[12] > 0.5
    for i in range(6):
        s_dot = (s[i] - state[6 + i]) / dt if have_previous else 0.0
        K_f = fuzzy_gain(s[i], s_dot, s_grid, s_dot_grid, table)
        tau[i] = -K_f * sign(s[i]) + k_s * state[i]
        state[i] += nu_r[i] * dt
        state[6 + i] = s[i]
    state[12] = 1.0
