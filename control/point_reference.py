"""The point controllers' shared front end: desired pose, ν_r and s from Eq. 35–37."""

from __future__ import annotations

import numpy as np
from numba import njit

from odin_sim.control.reference import point_reference_velocity_into


@njit(cache=True, _nrt=True)
def point_sliding(
    eta: np.ndarray,
    nu: np.ndarray,
    p_d: np.ndarray,
    v_d: np.ndarray,
    lam: float,
    nu_r: np.ndarray,
    s: np.ndarray,
) -> None:
    """ν_r = J⁻¹(η)(η̇_d − λΔη) and s = ν − ν_r for a desired position and level attitude.

    Parameters
    ----------
    eta : (6,) pose [m, rad]
    nu : (6,) measured body velocity [m/s, rad/s]
    p_d, v_d : (3,) desired position [m] and velocity [m/s] in W
    lam : λ [1/s]
    nu_r, s : (6,) outputs [m/s, rad/s]
    """
    # η_d, η̇_d and the 6 × 6 work matrix are views of one array: one allocation a control
    # tick, not three
    work = np.zeros(2 * 6 + 36)
    eta_d = work[0:6]
    eta_d_dot = work[6:12]
    for i in range(3):
        eta_d[i] = p_d[i]
        eta_d_dot[i] = v_d[i]
    point_reference_velocity_into(eta, eta_d, eta_d_dot, lam, work[12:48].reshape((6, 6)), nu_r)
    for i in range(6):
        s[i] = nu[i] - nu_r[i]


@njit(cache=True, _nrt=True)
def sign(x: float) -> float:
    """sgn(x): −1, 0 or 1 (the paper's definition, Section 3.1).

    Parameters
    ----------
    x : float
        Any number (a NaN gives 0).

    Returns
    -------
    float
        1.0 for x > 0, −1.0 for x < 0, 0.0 otherwise.
    """
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0
