"""Super-twisting SMC with a region boundary, the paper's proposed controller (Eq. 14–26).

Body-frame Slotine–Li reading of docs/formulation.md §5:

- region error on position, Δe = Σ k_p max(0, f) ∇f (Eq. 18, ``control.regions``);
- reference (Eq. 21): position rows η̇_r = ṗ_d − λ_p Δp − α Δe, attitude rows −λ ΔΘ;
  ν_r = J⁻¹(η) η̇_r. Departure: λ_p = 0 by default (the printed −Δη would pull the vehicle to
  the region's centre, against the paper's own Remark 3.2); λ_p = λ gives the printed Eq. 21;
- ν̇_r = (d/dt J⁻¹) η̇_r + J⁻¹ η̈_r with η̈_r = p̈_d − λ_p Δṗ − α H Δṗ (H = ∂Δe/∂Δp) for
  position and −λ Θ̇ for attitude (Eq. 22);
- τ = τ_st(s) + τ_eq (Eq. 19), s = ν − ν_r, τ_st the super-twisting law of Eq. 9–11 with
  κ = 14.5, K = 0.5, and the equivalent control
  τ_eq = M̂ ν̇_r + Ĉ(ν) ν_r + D̂(ν) ν_r + ĝ(η) − Jᵀ [Δe; 0]. Departure: the printed Eq. 25,
  Jᵀ(M η̈_r + C η̇ + D η̇ + g), mixes frames; this is the form for which Eq. 27–33 hold.
Table 2: α = 0.3, k_p = diag(1, 1, 1).

Units. With f in m² and k_p in 1/m², Δe is a length [m] and α Δe a velocity (α in 1/s); the
printed law subtracts Jᵀ Δe from a force, i.e. with an implicit gain of 1 N/m, kept here.
What the controller measures: ṗ = R ν uses the measured ν, so with water-relative feedback
(docs/formulation.md §7) Δṗ and the feed-forward H Δṗ of ν̇_r are off by the current, as they would
be for a vehicle with that sensor.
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
    TICK_A_D,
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
from odin_sim.control.kinematics import (
    euler_rate_matrix_into,
    jacobian_inv_dot_into,
    jacobian_inv_into,
    rotation_matrix_into,
)
from odin_sim.control.model_terms import coriolis_times, damping_times, restoring
from odin_sim.control.regions import region_terms_into
from odin_sim.control.stsmc import super_twisting

STATE_SIZE = 6  # z [N, N m]


@dataclass(frozen=True)
class RegionSTSMCGains:
    """Gains of Eq. 19–26 (defaults: Table 2); k_p belongs to the region (``control.regions``).

    Attributes
    ----------
    kappa : κ [N/(m/s)^½, N m/(rad/s)^½]
    K : super-twisting integral gain [N/s, N m/s]
    alpha : α, weight of the region error in the reference [1/s per unit of Δe]
    lam : λ, attitude rows of the reference [1/s]
    lam_p : λ_p, position rows (0: docs/formulation.md §5; λ reproduces the printed Eq. 21) [1/s]
    """

    kappa: float = 14.5
    K: float = 0.5
    alpha: float = 0.3
    lam: float = 1.0
    lam_p: float = 0.0

    def __post_init__(self) -> None:
        require_positive("region_stsmc", "kappa", self.kappa)
        require_positive("region_stsmc", "K", self.K)
        require_positive("region_stsmc", "alpha", self.alpha)
        require_positive("region_stsmc", "lam", self.lam)
        require_nonnegative("region_stsmc", "lam_p", self.lam_p)


@njit(cache=True, _nrt=True)
def region_reference(
    gains: np.ndarray,
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    region_kinds: np.ndarray,
    region_params: np.ndarray,
    region_kp: np.ndarray,
    nu_r: np.ndarray,
    nu_r_dot: np.ndarray,
    region_error: np.ndarray,
) -> float:
    """ν_r, ν̇_r (6,) [m/s, rad/s, m/s², rad/s²] and Δe (3,); returns the potential P (Eq. 16).

    Parameters
    ----------
    gains : ndarray, shape (5,)
        Packed ``RegionSTSMCGains``: κ, K, α, λ [1/s], λ_p [1/s] (α, λ, λ_p are read).
    eta, nu : ndarray, shape (6,)
        Measured pose [m, rad] and body velocity [m/s, rad/s].
    p_d, v_d, a_d : ndarray, shape (3,)
        Desired position [m], velocity [m/s], acceleration [m/s²] in W.
    region_kinds, region_params, region_kp : ndarray
        The region (``RegionSet.arrays()``): kinds (n,), params (n, 3) [m], k_p (n,).
    nu_r, nu_r_dot : ndarray, shape (6,)
        Receive ν_r [m/s, rad/s] and ν̇_r [m/s², rad/s²] in B.
    region_error : ndarray, shape (3,)
        Receives Δe [m] in W.

    Returns
    -------
    float
        The potential P [m²].

    Raises
    ------
    ValueError
        Near the Euler singularity (``control.kinematics``) or on an unknown region kind.
    """
    alpha, lam, lam_p = gains[2], gains[3], gains[4]
    # The temporaries are views of one array: one allocation a control tick, not ten.
    work = np.empty(2 * 9 + 2 * 36 + 2 * 3 + 9 + 3 * 6)
    R = work[0:9].reshape((3, 3))
    rotation_matrix_into(eta[3], eta[4], eta[5], R)
    T = work[9:18].reshape((3, 3))
    euler_rate_matrix_into(eta[3], eta[4], T)
    J_inv = work[18:54].reshape((6, 6))
    jacobian_inv_into(eta, J_inv)

    dp = work[54:57]
    p_dot = work[57:60]
    for i in range(3):
        dp[i] = eta[i] - p_d[i]
        p_dot[i] = R[i, 0] * nu[0] + R[i, 1] * nu[1] + R[i, 2] * nu[2]
    H = work[60:69].reshape((3, 3))
    potential = region_terms_into(dp, region_kinds, region_params, region_kp, region_error, H)

    eta_dot = work[69:75]
    eta_r_dot = work[75:81]
    eta_r_ddot = work[81:87]
    for i in range(3):
        eta_dot[i] = p_dot[i]
        eta_dot[3 + i] = T[i, 0] * nu[3] + T[i, 1] * nu[4] + T[i, 2] * nu[5]
    for i in range(3):
        dp_dot_i = p_dot[i] - v_d[i]
        h_dp_dot = 0.0
        for j in range(3):
            h_dp_dot += H[i, j] * (p_dot[j] - v_d[j])
        eta_r_dot[i] = v_d[i] - lam_p * dp[i] - alpha * region_error[i]
        eta_r_ddot[i] = a_d[i] - lam_p * dp_dot_i - alpha * h_dp_dot
        # attitude rows: desired attitude level and still, ΔΘ = Θ (angles already in (−π, π])
        eta_r_dot[3 + i] = -lam * eta[3 + i]
        eta_r_ddot[3 + i] = -lam * eta_dot[3 + i]

    J_inv_dot = work[87:123].reshape((6, 6))
    jacobian_inv_dot_into(eta, eta_dot, J_inv_dot)
    for i in range(6):
        acc_v = 0.0
        acc_a = 0.0
        for j in range(6):
            acc_v += J_inv[i, j] * eta_r_dot[j]
            acc_a += J_inv_dot[i, j] * eta_r_dot[j] + J_inv[i, j] * eta_r_ddot[j]
        nu_r[i] = acc_v
        nu_r_dot[i] = acc_a
    return potential


@njit(cache=True, _nrt=True)
def region_stsmc_wrench(
    gains: np.ndarray,
    state: np.ndarray,
    dt: float,
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    a_d: np.ndarray,
    region_kinds: np.ndarray,
    region_params: np.ndarray,
    region_kp: np.ndarray,
    mass_matrix: np.ndarray,
    model_coefficients: np.ndarray,
    tau: np.ndarray,
    s: np.ndarray,
) -> None:
    """Body wrench τ (6,) [N, N m] and s (6,) of Eq. 26; advances z in ``state`` by ``dt`` [s].

    Parameters
    ----------
    gains : ndarray, shape (5,)
        κ, K, α, λ, λ_p (``RegionSTSMCGains`` in order).
    state : ndarray, shape (6,)
        The super-twisting integral z [N, N m].
    dt : float
        Control period [s].
    eta, nu : ndarray, shape (6,)
        Measured pose [m, rad] and body velocity [m/s, rad/s].
    p_d, v_d, a_d : ndarray, shape (3,)
        Desired position [m], velocity [m/s], acceleration [m/s²] in W.
    region_kinds, region_params, region_kp : ndarray
        The region: kinds (n,), params (n, 3) [m], k_p (n,).
    mass_matrix : ndarray, shape (6, 6)
        The nominal M̂ [kg, kg m, kg m²].
    model_coefficients : ndarray, shape (21,)
        The nominal model's packed coefficients (``control.model_terms``).
    tau, s : ndarray, shape (6,)
        Receive τ [N, N m] in B and s = ν − ν_r [m/s, rad/s].

    Raises
    ------
    ValueError
        Near the Euler singularity (``control.kinematics``) or on an unknown region kind.
    """
    kappa, K = gains[0], gains[1]
    # The temporaries are views of one array: one allocation a control tick, not seven.
    work = np.empty(2 * 6 + 3 + 9 + 3 * 6)
    nu_r = work[0:6]
    nu_r_dot = work[6:12]
    region_error = work[12:15]
    region_reference(
        gains, eta, nu, p_d, v_d, a_d, region_kinds, region_params, region_kp,
        nu_r, nu_r_dot, region_error,
    )  # fmt: skip
    for i in range(6):
        s[i] = nu[i] - nu_r[i]
    super_twisting(kappa, K, s, state[0:6], dt, tau)

    R = work[15:24].reshape((3, 3))
    rotation_matrix_into(eta[3], eta[4], eta[5], R)
    coriolis = work[24:30]
    coriolis_times(mass_matrix, nu, nu_r, coriolis)
    damping = work[30:36]
    damping_times(model_coefficients, nu, nu_r, damping)
    gravity = work[36:42]
    restoring(model_coefficients, R, gravity)
    for i in range(6):
        inertial = 0.0
        for j in range(6):
            inertial += mass_matrix[i, j] * nu_r_dot[j]
        tau[i] += inertial + coriolis[i] + damping[i] + gravity[i]
    for i in range(3):
        # −Jᵀ [Δe; 0]: the region error, a world-frame vector, seen in the body frame
        tau[i] -= R[0, i] * region_error[0] + R[1, i] * region_error[1] + R[2, i] * region_error[2]


N_GAINS = 5
"""Length of the gain part of the parameter vector: κ, K, α, λ, λ_p."""
MASS_MATRIX_SIZE = 36
"""M̂, 6 × 6 row-major, in the parameter vector."""


def region_stsmc_parameters(gains: RegionSTSMCGains, context: ControllerContext) -> np.ndarray:
    """[κ, K, α, λ, λ_p, n_regions, n_coefficients, kinds (n), region params (n × 3), k_p (n),
    M̂ (36, row-major), nominal coefficients (n_coefficients)] for :func:`region_stsmc_tick`.

    Parameters
    ----------
    gains : RegionSTSMCGains
        κ, K, α, λ [1/s], λ_p [1/s].
    context : ControllerContext
        The run's region (``region``: kinds, params [m], k_p) and nominal model (M̂ [kg, kg m,
        kg m²] and its coefficients).

    Returns
    -------
    ndarray
        The vector above, float64 (the kinds as floats).
    """
    kinds, params, kp = context.region
    coefficients = np.asarray(context.nominal.coefficients, dtype=np.float64)
    return np.concatenate(
        [
            gain_vector(gains),
            [float(kinds.shape[0]), float(coefficients.shape[0])],
            np.asarray(kinds, dtype=np.float64),
            np.ascontiguousarray(params, dtype=np.float64).ravel(),
            np.asarray(kp, dtype=np.float64),
            np.ascontiguousarray(context.nominal.mass_matrix, dtype=np.float64).ravel(),
            coefficients,
        ]
    )


@njit(cache=True, _nrt=True)
def region_stsmc_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """One control tick on the loop's records (``control.interface``): τ and s into ``out``.

    Parameters
    ----------
    parameters : ndarray
        :func:`region_stsmc_parameters`' vector.
    state : ndarray, shape (6,)
        z [N, N m]; updated in place.
    tick : ndarray, shape (TICK_SIZE,)
        The tick record: dt [s], η [m, rad], ν [m/s, rad/s], p_d [m], v_d [m/s], a_d [m/s²].
    out : ndarray, shape (OUT_SIZE,)
        Receives τ (6) [N, N m] in B and s (6) [m/s, rad/s] of Eq. 26.

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` unless at least one region row and a length
        that fits the counts, ``KERNEL_BAD_STATE`` unless 6 state floats.
    """
    head = N_GAINS + 2
    if parameters.shape[0] < head:
        return KERNEL_BAD_PARAMETERS
    n, n_coefficients = int(parameters[N_GAINS]), int(parameters[N_GAINS + 1])
    if n < 1 or parameters.shape[0] != head + 5 * n + MASS_MATRIX_SIZE + n_coefficients:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    kinds = parameters[head : head + n]
    region_params = parameters[head + n : head + 4 * n].reshape((n, 3))
    region_kp = parameters[head + 4 * n : head + 5 * n]
    mass_start = head + 5 * n
    mass_matrix = parameters[mass_start : mass_start + MASS_MATRIX_SIZE].reshape((6, 6))
    coefficients = parameters[mass_start + MASS_MATRIX_SIZE :]
    region_stsmc_wrench(
        parameters[0:N_GAINS], state, tick[TICK_DT], tick[TICK_ETA : TICK_ETA + 6],
        tick[TICK_NU : TICK_NU + 6], tick[TICK_P_D : TICK_P_D + 3], tick[TICK_V_D : TICK_V_D + 3],
        tick[TICK_A_D : TICK_A_D + 3], kinds, region_params, region_kp, mass_matrix, coefficients,
        out[0:6], out[6:12],
    )  # fmt: skip
    return KERNEL_OK


@controller_kernel
def region_stsmc_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`region_stsmc_tick` (signature ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: :func:`region_stsmc_parameters`' vector; z; the tick record; τ and s.
    n_parameters, n_state : int64
        Their lengths (of ``parameters`` and ``state``).

    Returns
    -------
    int64
        :func:`region_stsmc_tick`'s status.
    """
    return region_stsmc_tick(
        carray(parameters, (n_parameters,)), carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)), carray(out, (OUT_SIZE,)),
    )  # fmt: skip


CONTROLLER = Controller(
    name="region_stsmc",
    description="proposed: super-twisting SMC with a region boundary, Eq. 19-26 "
    "(kappa = 14.5, K = 0.5, alpha = 0.3)",
    gains=RegionSTSMCGains,
    label="proposed (region STSMC)",
    state_size=STATE_SIZE,
    kernel=region_stsmc_kernel,
    tick=region_stsmc_tick,
    parameters=region_stsmc_parameters,
    tracks_region=True,
)
"""The proposed controller, registered under ``odin_sim.controllers`` as ``region_stsmc``."""
