"""The points of a long time series that a line drawn in a few hundred pixel columns shows.

A figure's line of 13 500 samples (a 270 s run at the 50 Hz record rate) in an axis about
550 pixels wide puts some 25 samples in every pixel column; the rasterizer strokes every
segment, though the column shows only the line's vertical extent in it and where it enters
and leaves. :func:`envelope_indices` keeps, per column of equal width in x, the first and the
last sample and those of the least and the greatest value, in their order: the drawn line
keeps every spike and the full height of chattering, and the segments between columns are
the original's. Drawing only; the data (recordings, metrics) are untouched.
"""

from __future__ import annotations

import numpy as np


def envelope_indices(x: np.ndarray, y: np.ndarray, columns: int) -> np.ndarray:
    """Indices of the samples of ``y(x)`` that its line shows in ``columns`` columns.

    Parameters
    ----------
    x : numpy.ndarray
        (n,) non-decreasing abscissae (e.g. time [s]), finite.
    y : numpy.ndarray
        (n,) values, in any unit; NaN samples are kept as first or last of a column only.
    columns : int
        Columns of equal width spanning x[0] … x[-1] (the axis' pixel columns, or more).

    Returns
    -------
    numpy.ndarray
        Increasing indices into ``x`` and ``y``: per column, its first and last sample and the
        first samples of its least and its greatest value; every index when ``n`` is at most
        4 × ``columns`` (nothing to gain).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.shape[0]
    if columns < 1:
        raise ValueError(f"columns: expected an integer >= 1, got {columns}")
    if y.shape != (n,):
        raise ValueError(f"y: expected shape ({n},) like x, got {y.shape}")
    span = x[-1] - x[0] if n else 0.0
    if n <= 4 * columns or not span > 0.0:
        return np.arange(n)
    column = np.minimum(((x - x[0]) * (columns / span)).astype(np.intp), columns - 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
    counts = np.diff(np.r_[starts, n])
    kept = [starts, starts + counts - 1]
    for extreme in (np.fmin.reduceat, np.fmax.reduceat):
        at = np.flatnonzero(y == np.repeat(extreme(y, starts), counts))
        first_in_column = np.r_[True, column[at[1:]] != column[at[:-1]]]
        kept.append(at[first_in_column])
    return np.unique(np.concatenate(kept))
