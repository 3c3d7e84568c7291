"""``row_squares`` and ``row_norm`` (``runs.metrics.row_norms``) are NumPy's own reductions to
the bit: the metrics they feed must not move by an ulp (the committed results are compared)."""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.runs.metrics.row_norms import row_norm, row_squares


def _rows(width: int) -> np.ndarray:
    """Rows whose magnitudes span 16 decades (so that another order of the additions rounds
    differently), with NaN, ±inf, zeros and subnormals among them."""
    rng = np.random.default_rng(width)
    rows = rng.standard_normal((200_000, width)) * 10.0 ** rng.integers(-8, 8, (200_000, width))
    rows[:5, -1] = [np.nan, np.inf, -np.inf, 0.0, 5e-324]
    rows[5:10, 0] = [np.nan, np.inf, -0.0, 1e300, -1e-300]
    return rows


@pytest.mark.parametrize("width", [1, 2, 3, 6, 8])
@np.errstate(over="ignore", invalid="ignore")  # 1e300² is inf, in NumPy's as in ours
def test_the_row_sums_of_squares_and_norms_are_numpys_to_the_bit(width: int) -> None:
    rows = _rows(width)
    np.testing.assert_array_equal(row_squares(rows), np.sum(rows**2, axis=1), strict=True)
    np.testing.assert_array_equal(row_norm(rows), np.linalg.norm(rows, axis=1), strict=True)
    view = rows[::3]  # a strided view, as a chunk's column slice of a wrench is
    np.testing.assert_array_equal(row_norm(view), np.linalg.norm(view, axis=1), strict=True)


@np.errstate(over="ignore", invalid="ignore")
def test_another_order_of_the_additions_is_told_apart() -> None:
    """The data can see the order: x + (y + z) differs from NumPy's in some rows."""
    x, y, z = (_rows(3)[:, i] for i in range(3))
    assert not np.array_equal(x * x + (y * y + z * z), np.sum(_rows(3) ** 2, axis=1))
