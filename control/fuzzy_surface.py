"""The fuzzy SMC's gain surface K_f(s, ṡ) as a table, and the compiled kernel that reads it.

The table is built from the Mamdani system in ``control.fuzzy_gain`` and kept on disk
(``control.fuzzy_surface_cache``); this module holds only what the closed loop needs at run
time (no scikit-fuzzy, so a process that runs from the stored table never loads it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True, _nrt=True)
def _cell(grid: np.ndarray, x: float) -> int:
    """Index i of the cell grid[i] <= x <= grid[i + 1] (x already clipped), by bisection."""
    lo = 0
    hi = grid.size - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if grid[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, _nrt=True)
def fuzzy_gain(
    s: float, s_dot: float, s_grid: np.ndarray, s_dot_grid: np.ndarray, table: np.ndarray
) -> float:
    """K_f(s, ṡ) by bilinear interpolation of a tabulated surface.

    Parameters
    ----------
    s : sliding variable [m/s or rad/s]; clipped to [s_grid[0], s_grid[-1]]
    s_dot : its rate [m/s² or rad/s²]; clipped to [s_dot_grid[0], s_dot_grid[-1]]
    s_grid : (m,) increasing nodes in s
    s_dot_grid : (n,) increasing nodes in ṡ
    table : (m, n) K_f at the nodes [N or N·m]

    Returns
    -------
    K_f [N or N·m]; NaN if s or s_dot is NaN
    """
    if s != s or s_dot != s_dot:
        return np.nan
    x = min(max(s, s_grid[0]), s_grid[-1])
    y = min(max(s_dot, s_dot_grid[0]), s_dot_grid[-1])
    i = _cell(s_grid, x)
    j = _cell(s_dot_grid, y)
    tx = (x - s_grid[i]) / (s_grid[i + 1] - s_grid[i])
    ty = (y - s_dot_grid[j]) / (s_dot_grid[j + 1] - s_dot_grid[j])
    low = table[i, j] + tx * (table[i + 1, j] - table[i, j])
    high = table[i, j + 1] + tx * (table[i + 1, j + 1] - table[i, j + 1])
    return low + ty * (high - low)


@njit(cache=True, _nrt=True)
def _fuzzy_gain_many(
    s: np.ndarray, s_dot: np.ndarray, s_grid: np.ndarray, s_dot_grid: np.ndarray, table: np.ndarray
) -> np.ndarray:
    out = np.empty(s.size)
    for k in range(s.size):
        out[k] = fuzzy_gain(s[k], s_dot[k], s_grid, s_dot_grid, table)
    return out


def check_grid(name: str, grid: np.ndarray) -> None:
    """ValueError naming ``name`` unless ``grid`` is 1-D, strictly increasing, >= 2 nodes.

    Parameters
    ----------
    name : str
        The grid's name in the message (``s_grid``, ``s_dot_grid``).
    grid : ndarray
        The nodes, in s [m/s or rad/s] or ṡ [m/s² or rad/s²].

    Raises
    ------
    ValueError
        When it is not 1-D, has fewer than 2 nodes, or is not strictly increasing (a NaN
        fails the test).
    """
    if grid.ndim != 1 or grid.size < 2 or not np.all(np.diff(grid) > 0):
        raise ValueError(f"{name} must be 1-D, strictly increasing and finite, with >= 2 nodes")


@dataclass(frozen=True)
class FuzzyGainSurface:
    """K_f tabulated on a tensor grid; call it like the kernel :func:`fuzzy_gain`.

    Attributes
    ----------
    s_grid : (m,) increasing nodes in s [m/s or rad/s], read-only
    s_dot_grid : (n,) increasing nodes in ṡ [m/s² or rad/s²], read-only
    table : (m, n) K_f at the nodes [N or N·m], read-only
    """

    s_grid: np.ndarray
    s_dot_grid: np.ndarray
    table: np.ndarray

    def __post_init__(self) -> None:
        check_grid("FuzzyGainSurface.s_grid", self.s_grid)
        check_grid("FuzzyGainSurface.s_dot_grid", self.s_dot_grid)
        if self.table.shape != (self.s_grid.size, self.s_dot_grid.size):
            raise ValueError(
                f"FuzzyGainSurface.table has shape {self.table.shape}, expected "
                f"{(self.s_grid.size, self.s_dot_grid.size)}"
            )

    def __call__(self, s: float | np.ndarray, s_dot: float | np.ndarray) -> float | np.ndarray:
        """K_f [N or N·m] at (s, s_dot), scalars or broadcastable arrays."""
        if np.ndim(s) == 0 and np.ndim(s_dot) == 0:
            return fuzzy_gain(float(s), float(s_dot), self.s_grid, self.s_dot_grid, self.table)
        a, b = np.broadcast_arrays(np.asarray(s, dtype=np.float64), np.asarray(s_dot, np.float64))
        flat = _fuzzy_gain_many(
            np.ascontiguousarray(a).ravel(),
            np.ascontiguousarray(b).ravel(),
            self.s_grid,
            self.s_dot_grid,
            self.table,
        )
        return flat.reshape(a.shape)
