"""Conventional sliding-mode control, Eq. 34: τ = −K sgn(s) + k_s ∫ν_r dt, per body DOF.

The integral term is the literal reading of the paper's "∫ k_s η̇_r" with ν_r its body-frame
form (formulation §5); with k_s = 0.01 it is tiny, and kept. Table 2: K = 20, k_s = 0.01.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from odin_sim.control.point_reference import point_sliding, sign
from odin_sim.hydro.validation import require_nonnegative, require_positive

STATE_SIZE = 6  # ∫ν_r dt [m, rad]


@dataclass(frozen=True)
class SMCGains:
    """Gains of Eq. 34 (defaults: Table 2).

    Attributes
    ----------
    K : switching gain [N, N m]
    k_s : integral gain [N/m, N m/rad]
    lam : λ of the sliding surface, Eq. 36 [1/s]
    """

    K: float = 20.0
    k_s: float = 0.01
    lam: float = 1.0

    def __post_init__(self) -> None:
        require_positive("smc", "K", self.K)
        require_nonnegative("smc", "k_s", self.k_s)
        require_positive("smc", "lam", self.lam)

    def pack(self) -> np.ndarray:
        """[K, k_s, λ] for the kernel."""
        return np.array([self.K, self.k_s, self.lam])


@njit(cache=True)
def smc_wrench(
    gains: np.ndarray,
    state: np.ndarray,
    dt: float,
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
) -> None:
    """Body wrench τ (6,) [N, N m] and s (6,); advances the integral in ``state`` by ``dt`` [s]."""
    K, k_s, lam = gains[0], gains[1], gains[2]
    nu_r = np.empty(6)
    point_sliding(eta, nu, p_d, v_d, lam, nu_r, s)
    for i in range(6):
        tau[i] = -K * sign(s[i]) + k_s * state[i]
        state[i] += nu_r[i] * dt
