"""Conventional sliding-mode control, Eq. 34: τ = −K sgn(s) + k_s ∫ν_r dt, per body DOF.

The integral term is the literal reading of the paper's "∫ k_s η̇_r" with ν_r its body-frame
form (docs/formulation.md §5); with k_s = 0.01 it is tiny, and kept. Table 2: K = 20, k_s = 0.01.
"""

from __future__ import annotations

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


@njit(cache=True, _nrt=True)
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
    """Body wrench τ (6,) [N, N m] and s (6,); advances the integral in ``state`` by ``dt`` [s].

    Parameters
    ----------
    gains : ndarray, shape (3,)
        K [N, N m], k_s [N/m, N m/rad], λ [1/s] (``SMCGains`` in order).
    state : ndarray, shape (6,)
        ∫ν_r dt [m, rad]; τ uses its value before this tick's step.
    dt : float
        Control period [s].
    eta, nu : ndarray, shape (6,)
        Measured pose [m, rad] and body velocity [m/s, rad/s].
    p_d, v_d : ndarray, shape (3,)
        Desired position [m] and velocity [m/s] in W.
    tau, s : ndarray, shape (6,)
        Receive τ [N, N m] in B and s [m/s, rad/s].
    """
    K, k_s, lam = gains[0], gains[1], gains[2]
    nu_r = np.empty(6)
    point_sliding(eta, nu, p_d, v_d, lam, nu_r, s)
    for i in range(6):
        tau[i] = -K * sign(s[i]) + k_s * state[i]
        state[i] += nu_r[i] * dt


@njit(cache=True, _nrt=True)
def smc_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """One control tick on the loop's records (``control.interface``): τ and s into ``out``.

    Parameters
    ----------
    parameters : ndarray, shape (3,)
        K [N, N m], k_s [N/m, N m/rad], λ [1/s].
    state : ndarray, shape (6,)
        ∫ν_r dt [m, rad]; updated in place.
    tick : ndarray, shape (TICK_SIZE,)
        The tick record (``control.interface``): time [s], dt [s], η [m, rad], ν [m/s, rad/s],
        p_d [m], v_d [m/s], a_d [m/s²].
    out : ndarray, shape (OUT_SIZE,)
        Receives τ (6) [N, N m] in B and s (6) [m/s, rad/s] of Eq. 34.

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` unless 3 parameters, ``KERNEL_BAD_STATE`` unless
        6 state floats (``out`` is then untouched).
    """
    if parameters.shape[0] != 3:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    smc_wrench(
        parameters, state, tick[TICK_DT], tick[TICK_ETA : TICK_ETA + 6],
        tick[TICK_NU : TICK_NU + 6], tick[TICK_P_D : TICK_P_D + 3], tick[TICK_V_D : TICK_V_D + 3],
        out[0:6], out[6:12],
    )  # fmt: skip
    return KERNEL_OK


@controller_kernel
def smc_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`smc_tick` (signature ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: K, k_s, λ; ∫ν_r dt [m, rad]; the tick record; τ and s.
    n_parameters, n_state : int64
        The lengths of ``parameters`` (3) and ``state``.

    Returns
    -------
    int64
        :func:`smc_tick`'s status.
    """
    return smc_tick(
        carray(parameters, (n_parameters,)), carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)), carray(out, (OUT_SIZE,)),
    )  # fmt: skip


CONTROLLER = Controller(
    name="smc",
    description="conventional sliding-mode control, Eq. 34 (K = 20 N, k_s = 0.01)",
    gains=SMCGains,
    label="SMC",
    state_size=STATE_SIZE,
    kernel=smc_kernel,
    tick=smc_tick,
)
"""The built-in conventional SMC, registered under ``odin_sim.controllers`` as ``smc``."""
