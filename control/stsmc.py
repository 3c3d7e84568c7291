"""Super-twisting sliding-mode control, Eq. 9–11 and 39, per body DOF.

τ = −κ |s|^½ sgn(s) + z + k_s ∫ν_r dt,  ż = −K sgn(s)  (z is the paper's τ₁ of Eq. 10).
Table 2: κ = 25, K = 5, k_s = 0.01. The integrator z advances once per control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import carray, njit

from odin_sim.common.validation import require_nonnegative, require_positive
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_SIZE,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_SIZE,
    TICK_V_D,
    Controller,
    controller_kernel,
)
from odin_sim.control.point_reference import point_sliding, sign

STATE_SIZE = 12  # z (6) [N, N m], ∫ν_r dt (6) [m, rad]


@dataclass(frozen=True)
class STSMCGains:
    """Gains of Eq. 39 (defaults: Table 2).

    Attributes
    ----------
    kappa : κ, continuous gain [N/(m/s)^½, N m/(rad/s)^½]
    K : integral (discontinuous) gain [N/s, N m/s]
    k_s : integral gain of ∫ν_r [N/m, N m/rad]
    lam : λ of the sliding surface [1/s]
    """

    kappa: float = 25.0
    K: float = 5.0
    k_s: float = 0.01
    lam: float = 1.0

    def __post_init__(self) -> None:
        require_positive("stsmc", "kappa", self.kappa)
        require_positive("stsmc", "K", self.K)
        require_nonnegative("stsmc", "k_s", self.k_s)
        require_positive("stsmc", "lam", self.lam)


@njit(cache=True, _nrt=True)
def super_twisting(
    kappa: float, K: float, s: np.ndarray, z: np.ndarray, dt: float, tau: np.ndarray
) -> None:
    """τ = −κ|s|^½ sgn(s) + z (Eq. 9–11), then z ← z − K sgn(s) dt.

    Parameters
    ----------
    kappa : float
        κ [N/(m/s)^½, N m/(rad/s)^½].
    K : float
        Integral gain [N/s, N m/s].
    s : ndarray, shape (6,)
        Sliding variable [m/s, rad/s].
    z : ndarray, shape (6,)
        The integral state [N, N m]; advanced in place by one step.
    dt : float
        Step [s].
    tau : ndarray, shape (6,)
        Receives τ [N, N m].
    """
    for i in range(6):
        sg = sign(s[i])
        tau[i] = -kappa * math.sqrt(abs(s[i])) * sg + z[i]
        z[i] -= K * sg * dt


@njit(cache=True, _nrt=True)
def stsmc_wrench(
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
    """Body wrench τ (6,) [N, N m] and s (6,); advances z and ∫ν_r in ``state`` by ``dt``.

    Parameters
    ----------
    gains : ndarray, shape (4,)
        κ, K, k_s [N/m, N m/rad], λ [1/s] (``STSMCGains`` in order).
    state : ndarray, shape (12,)
        z (6) [N, N m] and ∫ν_r dt (6) [m, rad].
    dt : float
        Control period [s].
    eta, nu : ndarray, shape (6,)
        Pose [m, rad] and body velocity [m/s, rad/s], as measured.
    p_d, v_d : ndarray, shape (3,)
        Desired position [m] and desired velocity [m/s], in W.
    tau, s : ndarray, shape (6,)
        Receive the wrench τ [N, N m] in B and the sliding variable s [m/s, rad/s].
    """
    kappa, K, k_s, lam = gains[0], gains[1], gains[2], gains[3]
    nu_r = np.empty(6)
    point_sliding(eta, nu, p_d, v_d, lam, nu_r, s)
    super_twisting(kappa, K, s, state[0:6], dt, tau)
    for i in range(6):
        tau[i] += k_s * state[6 + i]
        state[6 + i] += nu_r[i] * dt


@njit(cache=True, _nrt=True)
def stsmc_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """One control tick on the loop's records (``control.interface``): τ and s into ``out``.

    Parameters
    ----------
    parameters : ndarray, shape (4,)
        κ, K, k_s, λ (``STSMCGains``).
    state : ndarray, shape (12,)
        z (6) [N, N m], ∫ν_r dt (6) [m, rad]; updated in place.
    tick : ndarray, shape (TICK_SIZE,)
        The tick record (``control.interface``): time [s], dt [s], η [m, rad], ν [m/s, rad/s],
        p_d [m], v_d [m/s], a_d [m/s²].
    out : ndarray, shape (OUT_SIZE,)
        Receives τ (6) [N, N m] in B and s (6) [m/s, rad/s] of Eq. 39.

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` unless 4 parameters, ``KERNEL_BAD_STATE`` unless
        12 state floats (``out`` is then untouched).
    """
    if parameters.shape[0] != 4:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    stsmc_wrench(
        parameters, state, tick[TICK_DT], tick[TICK_ETA : TICK_ETA + 6],
        tick[TICK_NU : TICK_NU + 6], tick[TICK_P_D : TICK_P_D + 3], tick[TICK_V_D : TICK_V_D + 3],
        out[0:6], out[6:12],
    )  # fmt: skip
    return KERNEL_OK


@controller_kernel
def stsmc_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`stsmc_tick` (signature ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: κ, K, k_s, λ; z and ∫ν_r dt; the tick record; τ and s.
    n_parameters, n_state : int64
        The lengths of ``parameters`` (4) and ``state``.

    Returns
    -------
    int64
        :func:`stsmc_tick`'s status.
    """
    return stsmc_tick(
        carray(parameters, (n_parameters,)), carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)), carray(out, (OUT_SIZE,)),
    )  # fmt: skip


CONTROLLER = Controller(
    name="stsmc",
    description="super-twisting SMC, Eq. 39 (kappa = 25, K = 5)",
    gains=STSMCGains,
    label="super-twisting SMC",
    state_size=STATE_SIZE,
    kernel=stsmc_kernel,
    tick=stsmc_tick,
)
"""The built-in super-twisting SMC, registered under ``odin_sim.controllers`` as ``stsmc``."""
