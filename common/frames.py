"""Every rotation, quaternion and Euler-angle conversion of the vehicle's attitude, once.

Frames follow ``docs/formulation.md`` §1: the world frame W has z up, the body frame B has
x forward, y left, z up; the attitude is the ZYX Euler triple :math:`[\\phi, \\theta,
\\psi]` (roll, pitch, yaw) with :math:`R = R_z(\\psi) R_y(\\theta) R_x(\\phi)` body to
world, or the unit quaternion q = [w, x, y, z] (MuJoCo's order, scalar first) of the same
rotation. Attitude errors are local (body-frame) rotation vectors: R = R̂ Exp(δθ),
q = q̂ ⊗ Exp(δθ).

- Euler → rotation: :func:`euler_rotation_entries` (the formula), :func:`rotation_matrix_into`,
  :func:`rotation_matrix` (kernels), :func:`rotation_matrices` (n triples, NumPy);
- Euler → quaternion: :func:`euler_quat_entries` (the formula), :func:`quat_from_euler_into`,
  :func:`quat_wxyz_from_euler` (kernels), :func:`quat_xyzw_from_euler` (n triples, NumPy,
  scalar last for Rerun);
- quaternion → Euler: :func:`euler_from_quat_wxyz`; quaternion → rotation:
  :func:`quat_rotation_entries`, :func:`quat_to_rotation`;
- rotation vector ↔ quaternion and the estimator's algebra: :func:`quat_exp`,
  :func:`quat_log`, :func:`quat_multiply`, :func:`quat_error`, :func:`quat_normalize`.

The kernels are numba ``@njit(cache=True, _nrt=True)`` (``@lean_kernel`` where the loop calls
them at every tick: no allocation, no reference counting) on float64 scalars and arrays; the
NumPy variants run the kernels' own formula (its ``py_func``) on arrays, with the same
operations in the same order. This module is infrastructure: it imports no other odin_sim layer.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from odin_sim.common.lean_kernel import lean_kernel


@njit(cache=True, _nrt=True)
def euler_rotation_entries(
    cf: float, sf: float, ct: float, st: float, cp: float, sp: float
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """The entries of :math:`R = R_z(\\psi) R_y(\\theta) R_x(\\phi)`, row by row, from the
    cosines and sines of roll (``cf``, ``sf``), pitch (``ct``, ``st``) and yaw (``cp``, ``sp``).

    The one formula of the Euler-to-rotation conversion: the kernels call it on floats, and its
    ``py_func`` runs on arrays (:func:`rotation_matrices`), with the same operations in the
    same order.

    Parameters
    ----------
    cf, sf : float or ndarray
        cos φ and sin φ of the roll [-].
    ct, st : float or ndarray
        cos θ and sin θ of the pitch [-].
    cp, sp : float or ndarray
        cos ψ and sin ψ of the yaw [-].

    Returns
    -------
    tuple of 9 float (or ndarray)
        R_00, R_01, R_02, R_10, …, R_22 [-], body to world (arrays for array arguments).
    """
    return (
        cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
        sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf,
        -st, ct * sf, ct * cf,
    )  # fmt: skip


@njit(cache=True, _nrt=True)
def rotation_matrix_into(phi: float, theta: float, psi: float, out: np.ndarray) -> np.ndarray:
    """Write the body-to-world rotation :math:`R = R_z(\\psi) R_y(\\theta) R_x(\\phi)` into out.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw [rad].
    out : ndarray, shape (3, 3)
        Destination, float64.

    Returns
    -------
    ndarray, shape (3, 3)
        ``out``; ``v_world = out @ v_body``.
    """
    (
        out[0, 0], out[0, 1], out[0, 2], out[1, 0], out[1, 1], out[1, 2], out[2, 0], out[2, 1],
        out[2, 2],
    ) = euler_rotation_entries(
        math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi),
        math.sin(psi),
    )  # fmt: skip
    return out


@njit(cache=True, _nrt=True)
def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-world rotation :math:`R = R_z(\\psi) R_y(\\theta) R_x(\\phi)`.

    This is the matrix the paper prints as :math:`J_1^{-1}` in Eq. 2 (Fossen's :math:`R_b^n`).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        Proper orthogonal matrix with ``v_world = R @ v_body``.
    """
    return rotation_matrix_into(phi, theta, psi, np.empty((3, 3)))


def rotation_matrices(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """(n, 3, 3) R = R_z(ψ) R_y(θ) R_x(φ) (body → W) of n ZYX Euler triples [rad]
    (:func:`euler_rotation_entries` on arrays).

    Parameters
    ----------
    phi, theta, psi : ndarray, shape (n,)
        Roll, pitch and yaw [rad].

    Returns
    -------
    ndarray, shape (n, 3, 3)
        R [-] of each triple, ``v_world = R[k] @ v_body``; bit-identical to
        :func:`rotation_matrix`'s.
    """
    entries = euler_rotation_entries.py_func(
        np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    )
    R = np.empty((np.shape(phi)[0], 3, 3))
    for k, entry in enumerate(entries):
        R[:, k // 3, k % 3] = entry
    return R


@lean_kernel
def quat_rotation_entries(
    q: np.ndarray,
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """The rotation matrix (body to world) of a unit quaternion q = [w, x, y, z], row by row
    as nine floats (no array: the hydrodynamic force keeps it in registers).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion [w, x, y, z] (not normalized here: a non-unit q gives a matrix that
        is not orthogonal).

    Returns
    -------
    tuple of 9 float
        R_00, R_01, R_02, R_10, …, R_22 [-].
    """
    w, x, y, z = q[0], q[1], q[2], q[3]
    return (
        1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y),
        2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x),
        2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y),
    )  # fmt: skip


@lean_kernel
def quat_to_rotation(q: np.ndarray, R: np.ndarray) -> None:
    """Rotation matrix R (body to world) of a unit quaternion q = [w, x, y, z], written in R.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion [w, x, y, z].
    R : ndarray, shape (3, 3)
        Overwritten with R [-], ``v_world = R @ v_body``.
    """
    (
        R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2]
    ) = quat_rotation_entries(q)  # fmt: skip


@lean_kernel
def euler_from_quat_wxyz(q: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles of a body-to-world unit quaternion in MuJoCo's w-x-y-z order.

    The quaternion is normalized first. At exactly θ = ±90° roll and yaw are not unique; the
    returned pair is still a valid decomposition.

    Parameters
    ----------
    q : ndarray, shape (4,)
        Quaternion [w, x, y, z] (any nonzero norm).

    Returns
    -------
    tuple of float
        (φ, θ, ψ) [rad], φ, ψ in (-π, π], θ in [-π/2, π/2].

    Raises
    ------
    ValueError
        If the norm of ``q`` is zero or not finite.
    """
    n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    if not (n2 > 0.0 and n2 < math.inf):
        raise ValueError("quaternion has zero or non-finite norm")
    inv = 1.0 / math.sqrt(n2)
    w, x, y, z = q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    s = min(1.0, max(-1.0, s))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


@njit(cache=True, _nrt=True)
def euler_quat_entries(
    cr: float, sr: float, cp: float, sp: float, cy: float, sy: float
) -> tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) of :math:`R_z(\\psi) R_y(\\theta) R_x(\\phi)` from the
    cosines and sines of the half angles: roll (``cr``, ``sr``), pitch (``cp``, ``sp``) and yaw
    (``cy``, ``sy``); :math:`q = q_z(\\psi) \\otimes q_y(\\theta) \\otimes q_x(\\phi)`
    (Fossen 2021, Eqs. 2.18 and 2.83).

    The one formula of the Euler-to-quaternion conversion: the kernels call it on floats, and
    its ``py_func`` runs on arrays (:func:`quat_xyzw_from_euler`), with the same operations in
    the same order.

    Parameters
    ----------
    cr, sr : float or ndarray
        cos(φ/2) and sin(φ/2) of the roll [-].
    cp, sp : float or ndarray
        cos(θ/2) and sin(θ/2) of the pitch [-].
    cy, sy : float or ndarray
        cos(ψ/2) and sin(ψ/2) of the yaw [-].

    Returns
    -------
    tuple of 4 float (or ndarray)
        w, x, y, z of the unit quaternion (arrays for array arguments).
    """
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


@njit(cache=True, _nrt=True)
def quat_from_euler_into(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """out = q of R = R_z(ψ) R_y(θ) R_x(φ) (ZYX Euler angles [rad]).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw [rad].
    out : ndarray, shape (4,)
        Overwritten with the unit quaternion [w, x, y, z], body to world.
    """
    out[0], out[1], out[2], out[3] = euler_quat_entries(
        math.cos(0.5 * phi), math.sin(0.5 * phi), math.cos(0.5 * theta), math.sin(0.5 * theta),
        math.cos(0.5 * psi), math.sin(0.5 * psi),
    )  # fmt: skip


@njit(cache=True, _nrt=True)
def quat_wxyz_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of :math:`R_z(\\psi) R_y(\\theta) R_x(\\phi)` (body to world).

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw [rad].

    Returns
    -------
    ndarray, shape (4,)
        MuJoCo-ordered quaternion (scalar first).
    """
    q = np.empty(4)
    quat_from_euler_into(phi, theta, psi, q)
    return q


def quat_xyzw_from_euler(euler: np.ndarray) -> np.ndarray:
    """Quaternions of ZYX Euler angles, scalar last (Rerun's order)
    (:func:`euler_quat_entries` on arrays).

    Parameters
    ----------
    euler : (N, 3) or (3,) angles [phi, theta, psi] [rad]

    Returns
    -------
    (N, 4) or (4,) unit quaternions [x, y, z, w] rotating B into W.
    """
    half = 0.5 * np.asarray(euler, dtype=np.float64)
    c, s = np.cos(half), np.sin(half)
    w, x, y, z = euler_quat_entries.py_func(
        c[..., 0], s[..., 0], c[..., 1], s[..., 1], c[..., 2], s[..., 2]
    )
    return np.stack([x, y, z, w], axis=-1)


@njit(cache=True, _nrt=True)
def quat_multiply(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a ⊗ b (Hamilton product); out may not alias a or b.

    Parameters
    ----------
    a, b : ndarray, shape (4,)
        Quaternions [w, x, y, z].
    out : ndarray, shape (4,)
        Overwritten with a ⊗ b.
    """
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]


@njit(cache=True, _nrt=True)
def quat_exp(x: float, y: float, z: float, out: np.ndarray) -> None:
    """out = Exp(θ) = [cos(|θ|/2), sin(|θ|/2) θ/|θ|] for the rotation vector θ [rad].

    Parameters
    ----------
    x, y, z : float
        The rotation vector θ's components [rad] (|θ| < 1e-12 rad: the first-order
        [1, θ/2], not normalized).
    out : ndarray, shape (4,)
        Overwritten with the quaternion [w, x, y, z].
    """
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        out[0], out[1], out[2], out[3] = 1.0, 0.5 * x, 0.5 * y, 0.5 * z
        return
    s = math.sin(0.5 * angle) / angle
    out[0], out[1], out[2], out[3] = math.cos(0.5 * angle), s * x, s * y, s * z


@njit(cache=True, _nrt=True)
def quat_log(q: np.ndarray, out: np.ndarray) -> None:
    """out = Log(q), the rotation vector [rad] of q (shortest: w taken >= 0).

    Parameters
    ----------
    q : ndarray, shape (4,)
        Unit quaternion [w, x, y, z].
    out : ndarray, shape (3,)
        Overwritten with the rotation vector [rad], |out| <= π.
    """
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        out[0], out[1], out[2] = 2.0 * x, 2.0 * y, 2.0 * z
        return
    k = 2.0 * math.atan2(n, w) / n
    out[0], out[1], out[2] = k * x, k * y, k * z


@njit(cache=True, _nrt=True)
def quat_error(q_hat: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """out = Log(q̂⁻¹ ⊗ q) [rad]: the local rotation taking q̂ to q.

    Parameters
    ----------
    q_hat, q : ndarray, shape (4,)
        Unit quaternions [w, x, y, z]: the estimate and the truth.
    out : ndarray, shape (3,)
        Overwritten with the rotation vector [rad], in q̂'s body frame.
    """
    conj = np.empty(4)
    conj[0], conj[1], conj[2], conj[3] = q_hat[0], -q_hat[1], -q_hat[2], -q_hat[3]
    d = np.empty(4)
    quat_multiply(conj, q, d)
    quat_log(d, out)


@njit(cache=True, _nrt=True)
def quat_normalize(q: np.ndarray) -> None:
    """Scale q to unit norm in place.

    Parameters
    ----------
    q : ndarray, shape (4,)
        A quaternion of nonzero norm (a zero one raises ZeroDivisionError).
    """
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n
