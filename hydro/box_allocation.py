"""Box-constrained allocation: a deterministic, bounded active-set solver for small A u = b.

The problem, for A (6, n) (n ≤ 8 thrusters; the columns of the usable thrusters, scaled by a
known efficiency or sign), b (6,) [N, N m], weights w > 0 (n,) and box limits lo ≤ u ≤ hi [N]
(lo = hi = 0 removes a thruster):

* **Stage 1**, bounded least squares:  r* = min ‖A u − b‖₂  subject to  lo ≤ u ≤ hi.
  The wrench b is *attainable* when r* ≤ ``tolerance`` (1e-9 (1 + ‖b‖∞)).
* **Stage 2**, only when attainable:  min ½ Σ_k w_k u_k²  subject to  A u = b,  lo ≤ u ≤ hi,
  i.e. the weighted least-norm command among those that realize b exactly.

When b is not attainable the answer is stage 1's minimizer (the least-squares wrench error;
among equal errors, the one the active set reaches, which is the weighted least-norm
solution of its free set).

Both stages are primal active-set methods (Nocedal & Wright, *Numerical Optimization*,
Alg. 16.3) on the same sub-problem: with the variables of the working set F held at their
bounds, the free variables S take the weighted least-norm least-squares solution

    u_S = W_S^{-1/2} (A_S W_S^{-1/2})⁺ (b − A_F u_F),

a full step if it stays in the box, else a step to the first bound it crosses, which joins F.
When the step is zero the bound multipliers decide: stage 1's gradient g = Aᵀ(A u − b),
stage 2's μ = W u − Aᵀλ with λ = ((A_S W_S^{-1/2})⁺)ᵀ W_S^{1/2} u_S; a variable held at its
upper (lower) bound whose multiplier is positive (negative) is released, the worst first.
Each iteration is one SVD of a 6 × |S| matrix; at most ``MAX_ITERATIONS`` per stage (the
count is returned, so a caller can see a run that hit it).
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_ITERATIONS = 40
"""Iterations per stage [-]: each adds or releases one bound; 8 variables need far fewer."""

FREE = 0
AT_LOWER = -1
AT_UPPER = 1
FIXED = 2  # lo == hi: never free (a removed thruster)


@njit(cache=True, _nrt=True)
def least_norm_matrix(A: np.ndarray, w: np.ndarray) -> np.ndarray:
    """W^{-1/2} (A W^{-1/2})⁺ (n, 6): u = P b is the weighted least-norm least-squares solution.

    A column of zeros (a removed thruster) gets a zero row.

    Parameters
    ----------
    A : ndarray, shape (6, n)
        The usable thrusters' columns [N, N m per N].
    w : ndarray, shape (n,)
        Weights w_k > 0 [-].

    Returns
    -------
    ndarray, shape (n, 6)
        P [N per N, N m]: u = P b [N] for a wrench b [N, N m].
    """
    n = A.shape[1]
    scaled = np.empty((A.shape[0], n))
    for k in range(n):
        s = 1.0 / np.sqrt(w[k])
        for i in range(A.shape[0]):
            scaled[i, k] = A[i, k] * s
    P = np.linalg.pinv(scaled)
    for k in range(n):
        s = 1.0 / np.sqrt(w[k])
        zero = True
        for i in range(A.shape[0]):
            zero = zero and A[i, k] == 0.0
        for i in range(A.shape[0]):
            P[k, i] = 0.0 if zero else P[k, i] * s  # exactly 0, not the SVD's 1e-17
    return P


@njit(cache=True, _nrt=True)
def _free_solution(
    A: np.ndarray, b: np.ndarray, w: np.ndarray, status: np.ndarray, u: np.ndarray,
    candidate: np.ndarray, multiplier_basis: np.ndarray,
) -> int:  # fmt: skip
    """Sub-problem on the free set: ``candidate`` = u with u_S replaced by its solution.

    ``multiplier_basis`` (6,) receives λ = P_Sᵀ W_S^{1/2} u_S of the candidate (stage 2's
    equality multipliers). Returns |S|.
    """
    rows, n = A.shape
    m = 0
    for k in range(n):
        if status[k] == FREE:
            m += 1
    residual = b.copy()
    for k in range(n):
        candidate[k] = u[k]
        if status[k] != FREE:
            for i in range(rows):
                residual[i] -= A[i, k] * u[k]
    for i in range(rows):
        multiplier_basis[i] = 0.0
    if m == 0:
        return 0
    scaled = np.empty((rows, m))
    j = 0
    for k in range(n):
        if status[k] == FREE:
            s = 1.0 / np.sqrt(w[k])
            for i in range(rows):
                scaled[i, j] = A[i, k] * s
            j += 1
    P = np.linalg.pinv(scaled)  # (m, rows)
    j = 0
    for k in range(n):
        if status[k] == FREE:
            y = 0.0
            for i in range(rows):
                y += P[j, i] * residual[i]
            candidate[k] = y / np.sqrt(w[k])
            j += 1
    j = 0
    for k in range(n):
        if status[k] == FREE:
            scaled_u = np.sqrt(w[k]) * candidate[k]
            for i in range(rows):
                multiplier_basis[i] += P[j, i] * scaled_u
            j += 1
    return m


@njit(cache=True, _nrt=True)
def _active_set(
    A: np.ndarray, b: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray,
    u: np.ndarray, status: np.ndarray, stage: int, tolerance: float,
) -> int:  # fmt: skip
    """One stage's primal active-set iterations from the feasible ``u``; returns the count."""
    rows, n = A.shape
    candidate = np.empty(n)
    lam = np.empty(rows)
    scale = 1.0
    for k in range(n):
        scale = max(scale, abs(hi[k]), abs(lo[k]))
    for iteration in range(1, MAX_ITERATIONS + 1):
        _free_solution(A, b, w, status, u, candidate, lam)
        step = 0.0
        for k in range(n):
            step = max(step, abs(candidate[k] - u[k]))
        if step <= 1e-13 * scale:
            for k in range(n):
                u[k] = min(hi[k], max(lo[k], candidate[k]))
            worst, release = 0.0, -1
            for k in range(n):
                if status[k] != AT_LOWER and status[k] != AT_UPPER:
                    continue
                if stage == 1:  # g_k = (Aᵀ(A u − b))_k
                    mu = 0.0
                    for i in range(rows):
                        r = -b[i]
                        for q in range(n):
                            r += A[i, q] * u[q]
                        mu += A[i, k] * r
                else:  # μ_k = w_k u_k − (Aᵀ λ)_k
                    mu = w[k] * u[k]
                    for i in range(rows):
                        mu -= A[i, k] * lam[i]
                violation = mu if status[k] == AT_UPPER else -mu
                if violation > worst:
                    worst, release = violation, k
            if release < 0 or worst <= tolerance:
                return iteration
            status[release] = FREE
            continue
        alpha, block = 1.0, -1
        for k in range(n):
            if status[k] != FREE:
                continue
            p = candidate[k] - u[k]
            if p > 0.0 and candidate[k] > hi[k]:
                a = (hi[k] - u[k]) / p
            elif p < 0.0 and candidate[k] < lo[k]:
                a = (lo[k] - u[k]) / p
            else:
                continue
            if a < alpha:
                alpha, block = a, k
        for k in range(n):
            if status[k] == FREE:  # clamped: ties with the blocking bound round either way
                u[k] = min(hi[k], max(lo[k], u[k] + alpha * (candidate[k] - u[k])))
        if block >= 0:
            if candidate[block] > hi[block]:
                u[block], status[block] = hi[block], AT_UPPER
            else:
                u[block], status[block] = lo[block], AT_LOWER
    return MAX_ITERATIONS


@njit(cache=True, _nrt=True)
def box_allocate(
    A: np.ndarray, b: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, u: np.ndarray
) -> tuple[bool, int]:
    """Solve stage 1, then stage 2 if b is attainable (module docstring); u (n,) is written.

    lo ≤ 0 ≤ hi is required (u = 0 starts stage 1 inside the box).

    Parameters
    ----------
    A : ndarray, shape (6, n)
        The thrusters' columns [N, N m per N].
    b : ndarray, shape (6,)
        The wrench to realize [N, N m].
    w : ndarray, shape (n,)
        Weights w_k > 0 [-].
    lo, hi : ndarray, shape (n,)
        Box limits [N], lo ≤ 0 ≤ hi; lo = hi fixes that thruster (0: removed).
    u : ndarray, shape (n,)
        Overwritten with the command [N].

    Returns
    -------
    tuple[bool, int]
        Whether b is attainable (max_i |A u − b|_i ≤ 1e-9 (1 + ‖b‖∞)), and the iterations of
        both stages (at most ``MAX_ITERATIONS`` each).
    """
    rows, n = A.shape
    status = np.empty(n, dtype=np.int64)
    for k in range(n):
        u[k] = 0.0
        status[k] = FIXED if lo[k] == hi[k] else FREE
        if lo[k] == hi[k]:
            u[k] = lo[k]
    size = 0.0
    for i in range(rows):
        size = max(size, abs(b[i]))
    tolerance = 1e-9 * (1.0 + size)
    iterations = _active_set(A, b, w, lo, hi, u, status, 1, 1e-12 * (1.0 + size))
    error = 0.0
    for i in range(rows):
        r = -b[i]
        for k in range(n):
            r += A[i, k] * u[k]
        error = max(error, abs(r))
    attainable = error <= tolerance
    if not attainable:
        return False, iterations
    bounded = False
    for k in range(n):
        if status[k] == AT_LOWER or status[k] == AT_UPPER:
            bounded = True
    if bounded:  # else stage 1 ended at the unconstrained least-norm solution: optimal
        wscale = 0.0
        for k in range(n):
            wscale = max(wscale, w[k] * max(abs(lo[k]), abs(hi[k])))
        iterations += _active_set(A, b, w, lo, hi, u, status, 2, 1e-12 * (1.0 + wscale))
    return True, iterations
