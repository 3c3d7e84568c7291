"""Thruster allocation: a desired body wrench τ (6) to eight thrust commands u (8) [N].

u = W⁻¹ Bᵀ (B W⁻¹ Bᵀ)⁻¹ τ, the weighted least-norm solution of B u = τ (docs/formulation.md
§4). When a command exceeds its limit the whole vector is scaled down by the same factor, which
keeps the wrench's direction and reduces only its size; the wrench the thrusters then produce,
B·u after saturation and lag, is what the physics sees and what the metrics report.
"""

from __future__ import annotations

import numpy as np

from odin_sim.common import validation as check
from odin_sim.common.lean_kernel import lean_kernel


def allocation_matrix(B: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """W⁻¹ Bᵀ (B W⁻¹ Bᵀ)⁻¹ (8x6) for the configuration matrix B (6x8) and thruster weights W.

    Parameters
    ----------
    B : ndarray, shape (6, 8)
        Configuration matrix: column k is the body wrench [N, N m] per newton of thruster k
        [1, m].
    weights : ndarray, shape (8,), or None
        Thruster weights w_k > 0 [-], W = diag(w); None: all 1.

    Returns
    -------
    ndarray, shape (8, 6)
        The weighted right inverse: u = P τ [N] for a body wrench τ [N, N m], B P = I.

    Raises
    ------
    ValueError
        If B is not 6x8 of rank 6, or a weight is not positive.
    """
    B = np.asarray(B, dtype=float)
    if B.shape != (6, 8):
        raise ValueError(f"configuration matrix: expected shape (6, 8), got {B.shape}")
    if np.linalg.matrix_rank(B) < 6:
        raise ValueError(
            "configuration matrix: rank below 6, the thrusters cannot produce every wrench"
        )
    w = np.ones(8) if weights is None else check.vector("weights", weights, 8, gt=0.0)
    W_inv = np.diag(1.0 / w)
    return W_inv @ B.T @ np.linalg.inv(B @ W_inv @ B.T)


@lean_kernel
def allocate(tau: np.ndarray, pinv: np.ndarray, max_thrust: np.ndarray, out: np.ndarray) -> float:
    """Write the thrust commands for wrench ``tau`` into ``out``; return the scale applied (≤ 1).

    Parameters
    ----------
    tau : (6,) body wrench [N, N m]
    pinv : (8, 6) from ``allocation_matrix``
    max_thrust : (8,) limits [N]
    out : (8,) thrust commands [N]

    Returns
    -------
    float
        The factor [-] applied to the whole vector, in (0, 1]: 1 when every |u_k| is within
        its limit, else min_k max_thrust_k / |u_k|.
    """
    scale = 1.0
    for k in range(8):
        u = 0.0
        for j in range(6):
            u += pinv[k, j] * tau[j]
        out[k] = u
        if abs(u) > max_thrust[k]:
            scale = min(scale, max_thrust[k] / abs(u))
    if scale < 1.0:
        for k in range(8):
            out[k] *= scale
    return scale
