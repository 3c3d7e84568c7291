"""The realistic measurement stage run on a logged true trajectory, without MuJoCo.

For the filter's consistency test: the stage of ``sensing.stage`` sees the same truth
records as in the closed loop (η, ν over ground, V_c, one row per control tick), and the
normalized estimation error squared

    NEES(k) = δxᵀ P⁻¹ δx,   δx = (p − p̂, v − v̂, Log(q̂⁻¹ ⊗ q), b_g − b̂_g, b_a − b̂_a, V_c − V̂_c)

is computed at each IMU tick (18 states; χ²(18) when the filter is consistent).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from odin_sim.common.frames import quat_error, quat_from_euler_into, rotation_matrix_into
from odin_sim.hydro.sensing.layout import (
    N_ERR,
    P_DEC_IMU,
    S_BIAS,
    S_COV,
    S_X,
    X_BA,
    X_BG,
    X_C,
    X_P,
    X_Q,
    X_V,
)
from odin_sim.hydro.sensing.stage import SensorNoise, sensed_measure


@njit(cache=True, _nrt=True)
def error_state(
    eta: np.ndarray, nu: np.ndarray, current: np.ndarray, R: np.ndarray, state: np.ndarray,
    dx: np.ndarray,
) -> None:  # fmt: skip
    """dx (18) = truth ⊖ estimate (module docstring), true biases from the sensor state.

    Parameters
    ----------
    eta, nu : ndarray, shape (6,)
        The true pose [m, rad] and body velocity over ground [m/s, rad/s].
    current : ndarray, shape (3,)
        The true water velocity V_c [m/s] in W.
    R : ndarray, shape (3, 3)
        The true rotation, body to W.
    state : ndarray
        The stage's state (its true biases and the filter's x̂).
    dx : ndarray, shape (18,)
        Receives δp [m], δv [m/s] in W, δθ [rad] (local), δb_g [rad/s], δb_a [m/s²],
        δV_c [m/s].
    """
    x = state[S_X:]
    q = np.empty(4)
    quat_from_euler_into(eta[3], eta[4], eta[5], q)
    th = np.empty(3)
    quat_error(x[X_Q : X_Q + 4], q, th)
    for i in range(3):
        dx[i] = eta[i] - x[X_P + i]
        dx[3 + i] = R[i, 0] * nu[0] + R[i, 1] * nu[1] + R[i, 2] * nu[2] - x[X_V + i]
        dx[6 + i] = th[i]
        dx[9 + i] = state[S_BIAS + i] - x[X_BG + i]
        dx[12 + i] = state[S_BIAS + 3 + i] - x[X_BA + i]
        dx[15 + i] = current[i] - x[X_C + i]


@njit(cache=True, _nrt=True)
def replay(
    eta: np.ndarray,
    nu: np.ndarray,
    current: np.ndarray,
    params: np.ndarray,
    state: np.ndarray,
    noise: SensorNoise,
    estimate: np.ndarray,
    errors: np.ndarray,
    nees: np.ndarray,
    variances: np.ndarray,
) -> None:
    """Run the stage over the rows of η (n, 6), ν (n, 6), V_c (n, 3).

    Parameters
    ----------
    eta, nu : ndarray, shape (n, 6)
        The true poses [m, rad] and body velocities over ground [m/s, rad/s], one row per
        control tick.
    current : ndarray, shape (n, 3)
        The true water velocity [m/s] in W.
    params : ndarray
        The stage's parameter vector (``sensing.stage.parameter_vector``).
    state : ndarray
        The stage's state, zero at the start; updated in place.
    noise : SensorNoise
        The run's noise (``sensing.stage.draw_noise``).
    estimate : ndarray, shape (n, 12)
        Receives η̂, ν̂.
    errors : ndarray, shape (n, 18)
        Receives δx (:func:`error_state`).
    nees : ndarray, shape (n,)
        Receives δxᵀ P⁻¹ δx [-] at IMU ticks (NaN elsewhere, and where P has a zero
        variance).
    variances : ndarray, shape (n, 18)
        Receives diag P, in δx's units squared.
    """
    R = np.empty((3, 3))
    truth = np.empty(12)
    dec = int(params[P_DEC_IMU])
    for k in range(eta.shape[0]):
        rotation_matrix_into(eta[k, 3], eta[k, 4], eta[k, 5], R)
        truth[0:6] = eta[k]
        truth[6:12] = nu[k]
        sensed_measure(truth, R, current[k], params, state, noise, estimate[k])
        error_state(eta[k], nu[k], current[k], R, state, errors[k])
        P = state[S_COV : S_COV + N_ERR * N_ERR].reshape((N_ERR, N_ERR))
        smallest = np.inf
        for i in range(N_ERR):
            variances[k, i] = P[i, i]
            smallest = min(smallest, P[i, i])
        if k % dec == 0 and smallest > 0.0:
            y = np.linalg.solve(P, errors[k])
            nees[k] = np.dot(errors[k], y)
        else:
            nees[k] = np.nan
