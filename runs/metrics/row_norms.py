"""Sums of squares and Euclidean norms per row of an (N, d) array, as NumPy computes them and
faster for the short rows of a run's signals (positions, forces, moments, wrenches).

NumPy's ``np.sum(v**2, axis=1)`` and ``np.linalg.norm(v, axis=1)`` reduce along an axis of
three to six elements, for which its inner loop is slow; these give the same floats to the bit
(``tests/runs/metrics/test_row_norms.py``), so every metric that uses them stays as it was.
"""

from __future__ import annotations

import numpy as np


def row_squares(vectors: np.ndarray) -> np.ndarray:
    """Σ_j v_j² per row of a (N, d) float array: ``np.sum(v**2, axis=1)`` to the bit.

    For d < 8 (positions, forces, moments, wrenches) the columns' squares are added left to
    right, as NumPy's reduction of a row shorter than 8 adds them (``tests/runs/metrics``):
    1.4 to 6 times faster than NumPy's reduction along such a short axis, which was one of a
    streamed run's largest costs. Wider rows go to NumPy (it adds 8 and more pairwise).

    Parameters
    ----------
    vectors : numpy.ndarray
        (N, d) floats, in any unit u.

    Returns
    -------
    numpy.ndarray
        (N,) sums of squares [u²]; NaN where a row holds a NaN.
    """
    if vectors.ndim != 2 or not 1 <= vectors.shape[1] < 8:
        return np.sum(vectors**2, axis=1)
    total = vectors[:, 0] * vectors[:, 0]
    for j in range(1, vectors.shape[1]):
        total += vectors[:, j] * vectors[:, j]
    return total


def row_norm(vectors: np.ndarray) -> np.ndarray:
    """‖v‖ per row of a (N, d) float array: ``np.linalg.norm(v, axis=1)`` to the bit
    (√ of :func:`row_squares`, as NumPy computes it).

    Parameters
    ----------
    vectors : numpy.ndarray
        (N, d) floats, in any unit u.

    Returns
    -------
    numpy.ndarray
        (N,) Euclidean norms [u]; NaN where a row holds a NaN.
    """
    return np.sqrt(row_squares(vectors))
