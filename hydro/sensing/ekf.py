"""Error-state extended Kalman filter: IMU propagation, sensor updates (Solà's ESKF).

Nominal state x̂ = (p [m] in W, v [m/s] over ground in W, q (body → W), b_g [rad/s],
b_a [m/s²], V_c [m/s] water velocity in W); error state δx = (δp, δv, δθ, δb_g, δb_a, δV_c)
with R = R̂ Exp(δθ) (local attitude error), 18 states, covariance P.

Propagation over the IMU period Δt with ω̂ = ω_m − b̂_g, f̂ = f_m − b̂_a, g = (0, 0, −g)::

    q ← q ⊗ Exp(ω̂ Δt),  p ← p + v Δt + ½ a Δt (Δt + h),  v ← v + a Δt,  a = R̂(q) f̂ + g

(h: the step of the semi-implicit integrator that produced the truth, MuJoCo's 1 ms, for
which Σ v_{j+1} h over Δt/h steps at constant a is exactly that; h = 0 is the continuous
½ a Δt². The difference, ½ a Δt h ≲ 3 µm per IMU period, matters only without noise.)
    P ← F P Fᵀ + Q,  F = I + A Δt,  A: δṗ = δv,  δv̇ = −R̂ [f̂]× δθ − R̂ δb_a,
                                       δθ̇ = −[ω̂]× δθ − δb_g
    Q = diag(0, N_a² Δt, N_g² Δt, W_g² Δt, W_a² Δt, W_c² Δt)

(N the white-noise densities, W the random walks; b_g, b_a and V_c are random walks.)

Updates are sequential scalar Kalman updates of δx for each component of a measurement with
diagonal noise (exact for a linearised vector measurement), then δx is injected into x̂
(q ← q ⊗ Exp(δθ)) and reset to zero. Measurement models, with their Jacobians H:

- AHRS: r = Log(q̂⁻¹ ⊗ q_m) ≈ δθ, H_θ = I;
- depth: r = z_m − p̂_z, H_p = e_z;
- DVL bottom track: h = R̂ᵀ v̂, H_v = R̂ᵀ, H_θ = [R̂ᵀ v̂]×;
- DVL water track: h = R̂ᵀ (v̂ − V̂_c), H_v = R̂ᵀ, H_θ = [R̂ᵀ (v̂ − V̂_c)]×, H_c = −R̂ᵀ;
- USBL: r = p_m − p̂(t_m), H_p = I, where p̂(t_m) is the estimate when the fix was taken:
  the delayed fix corrects the present state through the displacement the filter itself
  estimated since then (cross-covariance between then and now neglected).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from odin_sim.common.frames import (
    quat_error,
    quat_exp,
    quat_multiply,
    quat_normalize,
    quat_to_rotation,
)
from odin_sim.hydro.sensing.layout import (
    E_BA,
    E_BG,
    E_C,
    E_P,
    E_TH,
    E_V,
    N_ERR,
    X_BA,
    X_BG,
    X_C,
    X_P,
    X_Q,
    X_V,
)

VARIANCE_FLOOR = 1e-14
"""Smallest measurement variance [unit²] the filter assumes (a zero-noise sensor stays finite)."""


@njit(cache=True, _nrt=True)
def _apply_a(X: np.ndarray, Rh: np.ndarray, f: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:
    """out = A X for the continuous error dynamics A (see module docstring); X (18, n)."""
    n = X.shape[1]
    out[:, :] = 0.0
    for j in range(n):
        for i in range(3):
            out[E_P + i, j] = X[E_V + i, j]
        # −R̂ [f]× δθ − R̂ δb_a
        c0 = f[1] * X[E_TH + 2, j] - f[2] * X[E_TH + 1, j]
        c1 = f[2] * X[E_TH + 0, j] - f[0] * X[E_TH + 2, j]
        c2 = f[0] * X[E_TH + 1, j] - f[1] * X[E_TH + 0, j]
        for i in range(3):
            out[E_V + i, j] = -(
                Rh[i, 0] * (c0 + X[E_BA + 0, j])
                + Rh[i, 1] * (c1 + X[E_BA + 1, j])
                + Rh[i, 2] * (c2 + X[E_BA + 2, j])
            )
        # −[ω]× δθ − δb_g
        out[E_TH + 0, j] = -(w[1] * X[E_TH + 2, j] - w[2] * X[E_TH + 1, j]) - X[E_BG + 0, j]
        out[E_TH + 1, j] = -(w[2] * X[E_TH + 0, j] - w[0] * X[E_TH + 2, j]) - X[E_BG + 1, j]
        out[E_TH + 2, j] = -(w[0] * X[E_TH + 1, j] - w[1] * X[E_TH + 0, j]) - X[E_BG + 2, j]


@njit(cache=True, _nrt=True)
def propagate(
    x: np.ndarray,
    P: np.ndarray,
    imu: np.ndarray,
    dt: float,
    gravity: float,
    q_diag: np.ndarray,
    h: float,
) -> None:
    """Propagate x̂ (19) and P (18, 18) over dt [s] with the IMU sample (gyro, accel) (6).

    Parameters
    ----------
    x : ndarray, shape (19,)
        The nominal state x̂ (module docstring), updated in place.
    P : ndarray, shape (18, 18)
        The error covariance, updated in place (symmetrised).
    imu : ndarray, shape (6,)
        The IMU sample: angular rate ω_m [rad/s] and specific force f_m [m/s²] in B.
    dt : float
        The IMU period Δt [s].
    gravity : float
        |g| [m/s²].
    q_diag : ndarray, shape (18,)
        The process-noise spectral densities [unit²/s] (Q = diag(q_diag) Δt).
    h : float
        The truth's integrator step [s] (module docstring); 0 for the continuous form.
    """
    Rh = np.empty((3, 3))
    quat_to_rotation(x[X_Q : X_Q + 4], Rh)
    w = np.empty(3)
    f = np.empty(3)
    for i in range(3):
        w[i] = imu[i] - x[X_BG + i]
        f[i] = imu[3 + i] - x[X_BA + i]
    # covariance first (A at the pre-step estimate): P ← (I + AΔt) P (I + AΔt)ᵀ + Q
    AP = np.empty((N_ERR, N_ERR))
    _apply_a(P, Rh, f, w, AP)
    M = P + dt * AP
    AMt = np.empty((N_ERR, N_ERR))
    _apply_a(M.T.copy(), Rh, f, w, AMt)
    for i in range(N_ERR):
        for j in range(N_ERR):
            P[i, j] = M[i, j] + dt * AMt[j, i]
    for i in range(N_ERR):
        for j in range(i + 1, N_ERR):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s
        P[i, i] += q_diag[i] * dt
    # nominal state: attitude first, then the velocity with the end-of-period R̂ (the IMU's
    # mean specific force is resolved in the body frame at the end of its period)
    e = np.empty(4)
    quat_exp(w[0] * dt, w[1] * dt, w[2] * dt, e)
    q_new = np.empty(4)
    quat_multiply(x[X_Q : X_Q + 4], e, q_new)
    quat_normalize(q_new)
    x[X_Q : X_Q + 4] = q_new
    quat_to_rotation(q_new, Rh)
    for i in range(3):
        a = Rh[i, 0] * f[0] + Rh[i, 1] * f[1] + Rh[i, 2] * f[2] - (gravity if i == 2 else 0.0)
        x[X_P + i] += x[X_V + i] * dt + 0.5 * a * dt * (dt + h)
        x[X_V + i] += a * dt


@njit(cache=True, _nrt=True)
def scalar_update(
    P: np.ndarray, dx: np.ndarray, h: np.ndarray, residual: float, variance: float
) -> float:
    """One scalar update of δx and P: r − h·δx with noise ``variance``; returns h P hᵀ + r.

    Parameters
    ----------
    P : ndarray, shape (18, 18)
        The error covariance, updated in place.
    dx : ndarray, shape (18,)
        The error state δx, updated in place.
    h : ndarray, shape (18,)
        The measurement's row of H, in the measurement's unit per error-state unit.
    residual : float
        r = measured − predicted, in the measurement's unit.
    variance : float
        The measurement noise σ² [unit²], floored at :data:`VARIANCE_FLOOR`.

    Returns
    -------
    float
        The innovation variance h P hᵀ + σ² [unit²] (P before the update).
    """
    Ph = np.zeros(N_ERR)
    for i in range(N_ERR):
        if h[i] != 0.0:
            for j in range(N_ERR):
                Ph[j] += P[j, i] * h[i]
    innovation = residual
    s = max(variance, VARIANCE_FLOOR)
    for i in range(N_ERR):
        innovation -= h[i] * dx[i]
        s += h[i] * Ph[i]
    for i in range(N_ERR):
        k = Ph[i] / s
        dx[i] += k * innovation
        for j in range(N_ERR):
            P[i, j] -= k * Ph[j]
    return s


@njit(cache=True, _nrt=True)
def inject(x: np.ndarray, P: np.ndarray, dx: np.ndarray) -> None:
    """x̂ ← x̂ ⊕ δx (q ← q ⊗ Exp(δθ)), δx ← 0, P symmetrised.

    Parameters
    ----------
    x : ndarray, shape (19,)
        The nominal state x̂, updated in place (q renormalised).
    P : ndarray, shape (18, 18)
        The error covariance, symmetrised in place (not reset: δθ's frame change is
        neglected).
    dx : ndarray, shape (18,)
        The error state δx [m, m/s, rad, rad/s, m/s², m/s]; zeroed.
    """
    for i in range(3):
        x[X_P + i] += dx[E_P + i]
        x[X_V + i] += dx[E_V + i]
        x[X_BG + i] += dx[E_BG + i]
        x[X_BA + i] += dx[E_BA + i]
        x[X_C + i] += dx[E_C + i]
    e = np.empty(4)
    quat_exp(dx[E_TH], dx[E_TH + 1], dx[E_TH + 2], e)
    q_new = np.empty(4)
    quat_multiply(x[X_Q : X_Q + 4], e, q_new)
    quat_normalize(q_new)
    x[X_Q : X_Q + 4] = q_new
    for i in range(N_ERR):
        dx[i] = 0.0
        for j in range(i + 1, N_ERR):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s


@njit(cache=True, _nrt=True)
def update_attitude(
    x: np.ndarray, P: np.ndarray, dx: np.ndarray, q_measured: np.ndarray, std: np.ndarray
) -> None:
    """AHRS update: r = Log(q̂⁻¹ ⊗ q_m), H_θ = I, σ (3) [rad] per local axis.

    Parameters
    ----------
    x, P, dx : ndarray
        x̂ (19,), P (18, 18) and the zero scratch δx (18,), updated as :func:`inject` says.
    q_measured : ndarray, shape (4,)
        The AHRS attitude q_m [w, x, y, z], body to W.
    std : ndarray, shape (3,)
        σ per local axis [rad].
    """
    r = np.empty(3)
    quat_error(x[X_Q : X_Q + 4], q_measured, r)
    h = np.zeros(N_ERR)
    for i in range(3):
        h[:] = 0.0
        h[E_TH + i] = 1.0
        scalar_update(P, dx, h, r[i], std[i] * std[i])
    inject(x, P, dx)


@njit(cache=True, _nrt=True)
def update_depth(x: np.ndarray, P: np.ndarray, dx: np.ndarray, z: float, std: float) -> None:
    """Pressure update: r = z_m − p̂_z, H_p = e_z, σ [m].

    Parameters
    ----------
    x, P, dx : ndarray
        x̂ (19,), P (18, 18) and the zero scratch δx (18,), updated as :func:`inject` says.
    z : float
        The measured z of the vehicle in W [m] (up positive: −depth).
    std : float
        σ [m].
    """
    h = np.zeros(N_ERR)
    h[E_P + 2] = 1.0
    scalar_update(P, dx, h, z - x[X_P + 2], std * std)
    inject(x, P, dx)


@njit(cache=True, _nrt=True)
def update_velocity(
    x: np.ndarray, P: np.ndarray, dx: np.ndarray, v_body: np.ndarray, std: float, water: bool
) -> None:
    """DVL update: body velocity over ground (bottom track) or relative to the water.

    Parameters
    ----------
    x, P, dx : ndarray
        x̂ (19,), P (18, 18) and the zero scratch δx (18,), updated as :func:`inject` says.
    v_body : ndarray, shape (3,)
        The measured velocity in B [m/s].
    std : float
        σ per axis [m/s].
    water : bool
        True for water track (h = R̂ᵀ (v̂ − V̂_c)), False for bottom track (h = R̂ᵀ v̂).
    """
    Rh = np.empty((3, 3))
    quat_to_rotation(x[X_Q : X_Q + 4], Rh)
    rel = np.empty(3)
    for i in range(3):
        rel[i] = x[X_V + i] - (x[X_C + i] if water else 0.0)
    hb = np.empty(3)  # R̂ᵀ (v̂ − V̂_c)
    for i in range(3):
        hb[i] = Rh[0, i] * rel[0] + Rh[1, i] * rel[1] + Rh[2, i] * rel[2]
    # [hb]× rows
    skew = np.zeros((3, 3))
    skew[0, 1], skew[0, 2] = -hb[2], hb[1]
    skew[1, 0], skew[1, 2] = hb[2], -hb[0]
    skew[2, 0], skew[2, 1] = -hb[1], hb[0]
    h = np.zeros(N_ERR)
    for i in range(3):
        for j in range(3):
            h[E_V + j] = Rh[j, i]
            h[E_TH + j] = skew[i, j]
            h[E_C + j] = -Rh[j, i] if water else 0.0
        scalar_update(P, dx, h, v_body[i] - hb[i], std * std)
    inject(x, P, dx)


@njit(cache=True, _nrt=True)
def update_position(
    x: np.ndarray,
    P: np.ndarray,
    dx: np.ndarray,
    p_measured: np.ndarray,
    p_then: np.ndarray,
    std: float,
) -> None:
    """USBL update: r = p_m − p̂(t_m), H_p = I, σ [m] per axis.

    Parameters
    ----------
    x, P, dx : ndarray
        x̂ (19,), P (18, 18) and the zero scratch δx (18,), updated as :func:`inject` says.
    p_measured : ndarray, shape (3,)
        The fix p_m in W [m].
    p_then : ndarray, shape (3,)
        The estimate p̂(t_m) [m] in W when the fix was taken.
    std : float
        σ per axis [m].
    """
    h = np.zeros(N_ERR)
    for i in range(3):
        h[:] = 0.0
        h[E_P + i] = 1.0
        scalar_update(P, dx, h, p_measured[i] - p_then[i], std * std)
    inject(x, P, dx)
