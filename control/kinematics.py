"""Rigid-body kinematics of the vehicle: rotations, Euler-angle rates and the 6-DOF Jacobian.

Frames follow ``docs/formulation.md`` §1: the world frame W has z up, the body
frame B has x forward, y left, z up, and the attitude is the ZYX Euler triple
:math:`\\eta_2 = [\\phi, \\theta, \\psi]` (roll, pitch, yaw). The pose kinematics are

.. math::

    \\dot\\eta = J(\\eta)\\,\\nu, \\qquad J = \\operatorname{blockdiag}(R(\\eta_2), T(\\eta_2)),

with :math:`R = R_z(\\psi) R_y(\\theta) R_x(\\phi)` body to world and :math:`T` mapping body
rates to Euler-angle rates (Fossen 2011, Eq. 2.40 and 2.41). The paper writes the inverse map,
:math:`\\nu = J^{-1}(\\eta)\\,\\dot\\eta` (Eq. 2), and calls ``R`` its ":math:`J_1^{-1}`".

:math:`T` is singular at :math:`\\theta = \\pm 90°`. Every function that needs ``T`` or its
inverse raises ``ValueError`` when :math:`|\\cos\\theta| < \\cos(89°)` (or θ is not finite),
so a closed loop fails loudly instead of propagating NaN. :func:`rotation_matrix` and the
quaternion conversions are defined everywhere and never raise for that reason.

All numerical functions are numba ``@njit(cache=True, _nrt=True)`` kernels on float64 scalars
and arrays, so a closed-loop kernel can call them. The ``*_into`` variants write into a caller's
array and allocate nothing. The attitude conversions (:func:`rotation_matrix`,
:func:`rotation_matrix_into`, :func:`euler_from_quat_wxyz`, :func:`quat_wxyz_from_euler`) are
``common.frames``' (the one module of every rotation, quaternion and Euler conversion),
re-exported here for controllers and plug-ins. MuJoCo quaternions are w-x-y-z.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from odin_sim.common.frames import (
    euler_from_quat_wxyz,
    quat_wxyz_from_euler,
    rotation_matrix,
    rotation_matrix_into,
)

__all__ = [
    "COS_PITCH_MIN",
    "PITCH_LIMIT_RAD",
    "euler_from_quat_wxyz",
    "euler_rate_matrix",
    "euler_rate_matrix_into",
    "euler_rate_matrix_inv",
    "euler_rate_matrix_inv_into",
    "jacobian",
    "jacobian_into",
    "jacobian_inv",
    "jacobian_inv_dot",
    "jacobian_inv_dot_into",
    "jacobian_inv_into",
    "quat_wxyz_from_euler",
    "rotation_matrix",
    "rotation_matrix_into",
    "wrap_angle",
]

PITCH_LIMIT_RAD: float = math.radians(89.0)
"""Largest pitch magnitude [rad] (89°) at which the Euler-rate map is still evaluated."""

COS_PITCH_MIN: float = math.cos(PITCH_LIMIT_RAD)
"""Smallest admissible :math:`|\\cos\\theta|` [-]; below it the kernels raise ``ValueError``."""

_TWO_PI = 2.0 * math.pi


@njit(cache=True, _nrt=True)
def _check_pitch(theta: float) -> float:
    """Return cos(theta) [-], raising ``ValueError`` near the Euler singularity or on NaN."""
    c = math.cos(theta)
    # Written as "not (>=)" so that a NaN pitch raises too.
    if not (abs(c) >= COS_PITCH_MIN):
        raise ValueError(
            "Euler-angle singularity: pitch theta is within 1 deg of +/-90 deg "
            "(|cos(theta)| < cos(89 deg)) or is not finite; the ZYX Euler-rate map T is undefined"
        )
    return c


@njit(cache=True, _nrt=True)
def euler_rate_matrix_into(phi: float, theta: float, out: np.ndarray) -> np.ndarray:
    """Write the Euler-rate matrix :math:`T(\\phi, \\theta)` into out (see
    :func:`euler_rate_matrix`).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].
    out : ndarray, shape (3, 3)
        Overwritten with T (a view of a larger array will do).

    Returns
    -------
    ndarray, shape (3, 3)
        ``out``: maps body angular velocity [rad/s] to ZYX Euler-angle rates [rad/s].

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    c_t = _check_pitch(theta)
    t_t = math.sin(theta) / c_t
    cf, sf = math.cos(phi), math.sin(phi)
    out[0, 0] = 1.0
    out[0, 1] = sf * t_t
    out[0, 2] = cf * t_t
    out[1, 0] = 0.0
    out[1, 1] = cf
    out[1, 2] = -sf
    out[2, 0] = 0.0
    out[2, 1] = sf / c_t
    out[2, 2] = cf / c_t
    return out


@njit(cache=True, _nrt=True)
def euler_rate_matrix(phi: float, theta: float) -> np.ndarray:
    """Matrix :math:`T` with :math:`\\dot\\eta_2 = T(\\phi, \\theta)\\,\\omega_{body}`.

    .. math::

        T = \\begin{bmatrix} 1 & s_\\phi t_\\theta & c_\\phi t_\\theta \\\\
            0 & c_\\phi & -s_\\phi \\\\ 0 & s_\\phi / c_\\theta & c_\\phi / c_\\theta
            \\end{bmatrix}

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        Maps body angular velocity [rad/s] to ZYX Euler-angle rates [rad/s].

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    return euler_rate_matrix_into(phi, theta, np.empty((3, 3)))


@njit(cache=True, _nrt=True)
def euler_rate_matrix_inv_into(phi: float, theta: float, out: np.ndarray) -> np.ndarray:
    """Write :math:`T^{-1}(\\phi, \\theta)` into out (see :func:`euler_rate_matrix_inv`).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].
    out : ndarray, shape (3, 3)
        Overwritten with T⁻¹.

    Returns
    -------
    ndarray, shape (3, 3)
        ``out``: maps Euler-angle rates [rad/s] to body angular velocity [rad/s].

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    c_t = _check_pitch(theta)
    s_t = math.sin(theta)
    cf, sf = math.cos(phi), math.sin(phi)
    out[0, 0] = 1.0
    out[0, 1] = 0.0
    out[0, 2] = -s_t
    out[1, 0] = 0.0
    out[1, 1] = cf
    out[1, 2] = c_t * sf
    out[2, 0] = 0.0
    out[2, 1] = -sf
    out[2, 2] = c_t * cf
    return out


@njit(cache=True, _nrt=True)
def euler_rate_matrix_inv(phi: float, theta: float) -> np.ndarray:
    """Inverse Euler-rate matrix, :math:`\\omega_{body} = T^{-1}(\\phi, \\theta)\\,\\dot\\eta_2`.

    .. math::

        T^{-1} = \\begin{bmatrix} 1 & 0 & -s_\\theta \\\\ 0 & c_\\phi & c_\\theta s_\\phi \\\\
            0 & -s_\\phi & c_\\theta c_\\phi \\end{bmatrix}

    (the paper's :math:`J_2^{-1}` in Eq. 2, which prints the (1, 3) entry as :math:`+s_\\theta`;
    Fossen's sign, used here, is the one consistent with :math:`R`).

    Parameters
    ----------
    phi, theta : float
        Roll and pitch [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        Maps Euler-angle rates [rad/s] to body angular velocity [rad/s].

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite (the matrix itself is finite there, but the
        Euler representation it belongs to is not).
    """
    return euler_rate_matrix_inv_into(phi, theta, np.empty((3, 3)))


@njit(cache=True, _nrt=True)
def jacobian_into(eta: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write :math:`J(\\eta)` into out (see :func:`jacobian`).

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [x, y, z (m); φ, θ, ψ (rad)]; only the angles are used.
    out : ndarray, shape (6, 6)
        Overwritten with J = blockdiag(R, T), zeros off the blocks.

    Returns
    -------
    ndarray, shape (6, 6)
        ``out``: η̇ = J ν, ν [m/s, rad/s] in B, η̇ [m/s in W, rad/s].

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    out[:, :] = 0.0
    rotation_matrix_into(eta[3], eta[4], eta[5], out[0:3, 0:3])
    euler_rate_matrix_into(eta[3], eta[4], out[3:6, 3:6])
    return out


@njit(cache=True, _nrt=True)
def jacobian(eta: np.ndarray) -> np.ndarray:
    """Pose Jacobian :math:`J(\\eta) = \\operatorname{blockdiag}(R, T)`, :math:`\\dot\\eta = J\\nu`.

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [x, y, z (m); φ, θ, ψ (rad)]; only the angles are used.

    Returns
    -------
    ndarray, shape (6, 6)

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    return jacobian_into(eta, np.empty((6, 6)))


@njit(cache=True, _nrt=True)
def jacobian_inv_into(eta: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write :math:`J^{-1}(\\eta)` into out (see :func:`jacobian_inv`).

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [x, y, z (m); φ, θ, ψ (rad)]; only the angles are used.
    out : ndarray, shape (6, 6)
        Overwritten with J⁻¹ = blockdiag(Rᵀ, T⁻¹), zeros off the blocks.

    Returns
    -------
    ndarray, shape (6, 6)
        ``out``: ν = J⁻¹ η̇.

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    out[:, :] = 0.0
    phi, theta, psi = eta[3], eta[4], eta[5]
    # R^T: write R transposed through a transposed view.
    rotation_matrix_into(phi, theta, psi, out[0:3, 0:3].T)
    euler_rate_matrix_inv_into(phi, theta, out[3:6, 3:6])
    return out


@njit(cache=True, _nrt=True)
def jacobian_inv(eta: np.ndarray) -> np.ndarray:
    """Inverse pose Jacobian :math:`J^{-1} = \\operatorname{blockdiag}(R^T, T^{-1})` (Eq. 2).

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [x, y, z (m); φ, θ, ψ (rad)]; only the angles are used.

    Returns
    -------
    ndarray, shape (6, 6)
        :math:`\\nu = J^{-1}(\\eta)\\,\\dot\\eta`.

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    return jacobian_inv_into(eta, np.empty((6, 6)))


@njit(cache=True, _nrt=True)
def jacobian_inv_dot_into(eta: np.ndarray, eta_dot: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write :math:`\\tfrac{d}{dt} J^{-1}(\\eta)` into out (see :func:`jacobian_inv_dot`).

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [m, rad]; only the angles are used.
    eta_dot : ndarray, shape (6,)
        Pose rate [m/s, rad/s]; only the Euler-angle rates are used.
    out : ndarray, shape (6, 6)
        Overwritten with d/dt J⁻¹ (its lower-left block is used as scratch and left zero).

    Returns
    -------
    ndarray, shape (6, 6)
        ``out`` [1/s]: the rate of each entry of J⁻¹.

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    phi, theta, psi = eta[3], eta[4], eta[5]
    c_t = _check_pitch(theta)
    s_t = math.sin(theta)
    cf, sf = math.cos(phi), math.sin(phi)
    dphi, dtheta, dpsi = eta_dot[3], eta_dot[4], eta_dot[5]
    # Body angular velocity omega = T^{-1} eta2_dot.
    wx = dphi - s_t * dpsi
    wy = cf * dtheta + c_t * sf * dpsi
    wz = -sf * dtheta + c_t * cf * dpsi
    out[:, :] = 0.0
    # d/dt R^T = (R S(omega))^T = -S(omega) R^T, with S(w) v = w x v.
    rt = out[3:6, 0:3]  # scratch: R^T, overwritten below by zeros
    rotation_matrix_into(phi, theta, psi, rt.T)
    for j in range(3):
        r0, r1, r2 = rt[0, j], rt[1, j], rt[2, j]
        # -(w x r) = r x w
        out[0, j] = r1 * wz - r2 * wy
        out[1, j] = r2 * wx - r0 * wz
        out[2, j] = r0 * wy - r1 * wx
    rt[:, :] = 0.0
    # d/dt T^{-1}, entry by entry.
    out[3, 5] = -c_t * dtheta
    out[4, 4] = -sf * dphi
    out[4, 5] = -s_t * sf * dtheta + c_t * cf * dphi
    out[5, 4] = -cf * dphi
    out[5, 5] = -s_t * cf * dtheta - c_t * sf * dphi
    return out


@njit(cache=True, _nrt=True)
def jacobian_inv_dot(eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
    """Time derivative of the inverse Jacobian, :math:`\\tfrac{d}{dt} J^{-1}(\\eta)`, analytic.

    Needed by the second-order reference of Eq. 22. The rotation block is
    :math:`\\dot R^T = -S(\\omega) R^T` with :math:`\\omega = T^{-1}\\dot\\eta_2`; the attitude
    block differentiates :math:`T^{-1}` entry by entry.

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose [m, rad].
    eta_dot : ndarray, shape (6,)
        Pose rate [m/s, rad/s]; only the Euler-angle rates are used.

    Returns
    -------
    ndarray, shape (6, 6)
        Units [1/s] (times those of ``J^{-1}``).

    Raises
    ------
    ValueError
        If θ is within 1° of ±90° or not finite.
    """
    return jacobian_inv_dot_into(eta, eta_dot, np.empty((6, 6)))


@njit(cache=True, _nrt=True)
def wrap_angle(a: float) -> float:
    """Wrap an angle to the half-open interval (-π, π].

    Parameters
    ----------
    a : float
        Angle [rad].

    Returns
    -------
    float
        ``a`` plus a multiple of 2π, in (-π, π] [rad]; NaN stays NaN.
    """
    x = math.pi - a
    m = x - _TWO_PI * math.floor(x / _TWO_PI)  # in [0, 2π] up to rounding
    if m >= _TWO_PI:
        m -= _TWO_PI
    return math.pi - m
