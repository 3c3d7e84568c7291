"""Fuzzy sliding-mode control, Eq. 38: τ = −K_f(s, ṡ) sgn(s) + k_s ∫ν_r dt, per body DOF.

K_f comes from the Mamdani system of Table 1 (``control.fuzzy_gain``), read from its
precomputed surface; ṡ is the backward difference of s over one control step (zero at the
first step). Table 2: K_f in [5, 25], k_s = 0.01.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import carray, njit

from odin_sim.common.validation import require_nonnegative, require_positive
from odin_sim.control.fuzzy_surface import fuzzy_gain
from odin_sim.control.fuzzy_surface_cache import cached_fuzzy_gain_surface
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
    ControllerContext,
    controller_kernel,
    gain_vector,
)
from odin_sim.control.point_reference import point_sliding, sign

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


@njit(cache=True, _nrt=True)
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
    """Body wrench τ (6,) [N, N m] and s (6,); updates ∫ν_r and the stored s in ``state``.

    Parameters
    ----------
    gains : ndarray, shape (2,)
        k_s [N/m, N m/rad], λ [1/s].
    state : ndarray, shape (13,)
        ∫ν_r dt (6) [m, rad], the previous tick's s (6) [m/s, rad/s], and 1 once it exists
        (ṡ is 0 at the first tick, then the backward difference).
    dt : float
        Control period [s], the step of ṡ's difference.
    eta : ndarray, shape (6,)
        Measured pose [m, rad].
    nu : ndarray, shape (6,)
        Measured body velocity [m/s, rad/s].
    p_d, v_d : ndarray, shape (3,)
        p_d [m] and v_d [m/s] in W.
    s_grid, s_dot_grid : ndarray
        The K_f surface's grids of s [m/s] and ṡ [m/s²].
    table : ndarray, shape (len(s_grid), len(s_dot_grid))
        K_f on the grid [N].
    tau, s : ndarray, shape (6,)
        Receive τ = −K_f sgn(s) + k_s ∫ν_r [N, N m] in B, and s [m/s, rad/s].
    """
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


def fuzzy_smc_parameters(gains: FuzzySMCGains, context: ControllerContext) -> np.ndarray:
    """[k_s, λ, n_s, n_ṡ, s grid (n_s), ṡ grid (n_ṡ), K_f table (n_s × n_ṡ, row-major)].

    The surface is Table 1's Mamdani system, precomputed and cached on disk
    (``control.fuzzy_surface``); only this controller builds it.

    Parameters
    ----------
    gains : FuzzySMCGains
        k_s [N/m, N m/rad] and λ [1/s].
    context : ControllerContext
        Not read (the surface does not depend on the vehicle).

    Returns
    -------
    ndarray
        The vector above, float64: grids of s [m/s] and ṡ [m/s²], K_f [N].
    """
    del context
    surface = cached_fuzzy_gain_surface()
    n_s, n_s_dot = surface.s_grid.shape[0], surface.s_dot_grid.shape[0]
    return np.concatenate(
        [
            gain_vector(gains),
            [float(n_s), float(n_s_dot)],
            surface.s_grid,
            surface.s_dot_grid,
            np.ascontiguousarray(surface.table).ravel(),
        ]
    )


@njit(cache=True, _nrt=True)
def fuzzy_smc_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """One control tick on the loop's records (``control.interface``): τ and s into ``out``.

    Parameters
    ----------
    parameters : ndarray, shape (4 + n_s + n_ṡ + n_s n_ṡ,)
        ``fuzzy_smc_parameters``' vector: k_s, λ, the grid sizes, grids, table.
    state : ndarray, shape (13,)
        ∫ν_r dt (6), previous s (6), its flag (1); updated in place.
    tick : ndarray, shape (TICK_SIZE,)
        The tick record (``control.interface``): time [s], dt [s], η [m, rad], ν [m/s, rad/s],
        p_d [m], v_d [m/s], a_d [m/s²].
    out : ndarray, shape (OUT_SIZE,)
        Receives τ (6) [N, N m] in B and s (6) [m/s, rad/s] of Eq. 38.

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` unless both grids have >= 2 points and the
        length fits them, ``KERNEL_BAD_STATE`` unless 13 state floats (``out`` is then
        untouched).
    """
    if parameters.shape[0] < 4:
        return KERNEL_BAD_PARAMETERS
    n_s, n_s_dot = int(parameters[2]), int(parameters[3])
    if n_s < 2 or n_s_dot < 2 or parameters.shape[0] != 4 + n_s + n_s_dot + n_s * n_s_dot:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    start = 4 + n_s + n_s_dot
    fuzzy_smc_wrench(
        parameters[0:2], state, tick[TICK_DT], tick[TICK_ETA : TICK_ETA + 6],
        tick[TICK_NU : TICK_NU + 6], tick[TICK_P_D : TICK_P_D + 3], tick[TICK_V_D : TICK_V_D + 3],
        parameters[4 : 4 + n_s], parameters[4 + n_s : start],
        parameters[start : start + n_s * n_s_dot].reshape((n_s, n_s_dot)), out[0:6], out[6:12],
    )  # fmt: skip
    return KERNEL_OK


@controller_kernel
def fuzzy_smc_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`fuzzy_smc_tick` (signature ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: ``fuzzy_smc_parameters``' vector; ∫ν_r, the previous s and its flag;
        the tick record; τ and s.
    n_parameters, n_state : int64
        The lengths of ``parameters`` (4 + n_s + n_ṡ + n_s n_ṡ) and ``state``.

    Returns
    -------
    int64
        :func:`fuzzy_smc_tick`'s status.
    """
    return fuzzy_smc_tick(
        carray(parameters, (n_parameters,)), carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)), carray(out, (OUT_SIZE,)),
    )  # fmt: skip


CONTROLLER = Controller(
    name="fuzzy_smc",
    description="fuzzy SMC, Eq. 38 and Table 1 (K_f from a Mamdani system, 5-25 N)",
    gains=FuzzySMCGains,
    label="fuzzy SMC",
    state_size=STATE_SIZE,
    kernel=fuzzy_smc_kernel,
    tick=fuzzy_smc_tick,
    parameters=fuzzy_smc_parameters,
)
"""The built-in fuzzy SMC, registered under ``odin_sim.controllers`` as ``fuzzy_smc``."""
