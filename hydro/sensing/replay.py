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


@njit(cache=True)
def error_state(
    eta: np.ndarray, nu: np.ndarray, current: np.ndarray, R: np.ndarray, state: np.ndarray,
    dx: np.ndarray,
) -> None:  # fmt: skip
    """dx (18) = truth ⊖ estimate (module docstring), true biases from the sensor state."""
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


@njit(cache=True)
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

    Writes ``estimate`` (n, 12) = η̂, ν̂; ``errors`` (n, 18) = δx; ``nees`` (n,) at IMU ticks
    (NaN elsewhere, and where P has a zero variance); ``variances`` (n, 18) = diag P.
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
