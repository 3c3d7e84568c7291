"""Unit quaternions q = [w, x, y, z] (body → world, MuJoCo's convention) for the estimator.

Attitude errors are local (body-frame) rotation vectors: R = R̂ Exp(δθ), q = q̂ ⊗ Exp(δθ).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def quat_multiply(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a ⊗ b (Hamilton product); out may not alias a or b."""
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]


@njit(cache=True)
def quat_exp(x: float, y: float, z: float, out: np.ndarray) -> None:
    """out = Exp(θ) = [cos(|θ|/2), sin(|θ|/2) θ/|θ|] for the rotation vector θ [rad]."""
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        out[0], out[1], out[2], out[3] = 1.0, 0.5 * x, 0.5 * y, 0.5 * z
        return
    s = math.sin(0.5 * angle) / angle
    out[0], out[1], out[2], out[3] = math.cos(0.5 * angle), s * x, s * y, s * z


@njit(cache=True)
def quat_log(q: np.ndarray, out: np.ndarray) -> None:
    """out = Log(q), the rotation vector [rad] of q (shortest: w taken >= 0)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        out[0], out[1], out[2] = 2.0 * x, 2.0 * y, 2.0 * z
        return
    k = 2.0 * math.atan2(n, w) / n
    out[0], out[1], out[2] = k * x, k * y, k * z


@njit(cache=True)
def quat_error(q_hat: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """out = Log(q̂⁻¹ ⊗ q) [rad]: the local rotation taking q̂ to q."""
    conj = np.empty(4)
    conj[0], conj[1], conj[2], conj[3] = q_hat[0], -q_hat[1], -q_hat[2], -q_hat[3]
    d = np.empty(4)
    quat_multiply(conj, q, d)
    quat_log(d, out)


@njit(cache=True)
def quat_normalize(q: np.ndarray) -> None:
    """Scale q to unit norm in place."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n


@njit(cache=True)
def quat_from_euler(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """out = q of R = R_z(ψ) R_y(θ) R_x(φ) (ZYX Euler angles [rad])."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    out[0] = cr * cp * cy + sr * sp * sy
    out[1] = sr * cp * cy - cr * sp * sy
    out[2] = cr * sp * cy + sr * cp * sy
    out[3] = cr * cp * sy - sr * sp * cy
