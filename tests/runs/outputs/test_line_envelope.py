"""The drawn envelope of a long series (runs.outputs.line_envelope): per column, the first and
last samples and the extremes, in order; short series whole."""

import numpy as np
import pytest

from odin_sim.runs.outputs.line_envelope import envelope_indices


def _columns(x: np.ndarray, columns: int) -> np.ndarray:
    return np.minimum(((x - x[0]) * (columns / (x[-1] - x[0]))).astype(int), columns - 1)


def test_each_column_keeps_its_ends_and_its_extremes_in_order() -> None:
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 270.0, 13_501)
    y = np.sin(x) + rng.normal(0.0, 0.5, x.size)
    y[7001] = 40.0  # a one-sample spike
    y[9000] = -35.0
    keep = envelope_indices(x, y, 500)
    assert np.all(np.diff(keep) > 0)
    assert 7001 in keep and 9000 in keep
    assert keep.size <= 4 * 500 and keep.size < x.size
    column, kept_column = _columns(x, 500), _columns(x, 500)[keep]
    for c in (0, 17, 259, 499):  # the drawn extent of a column is the data's
        inside = column == c
        assert y[keep][kept_column == c].max() == y[inside].max()
        assert y[keep][kept_column == c].min() == y[inside].min()
        rows = np.flatnonzero(inside)
        assert rows[0] in keep and rows[-1] in keep  # the segments between columns stay


def test_every_column_has_the_data_extremes() -> None:
    x = np.arange(10_000, dtype=float)
    y = np.cos(x * 0.37) * x
    keep = envelope_indices(x, y, 300)
    column = _columns(x, 300)
    expected = np.array([[y[column == c].min(), y[column == c].max()] for c in range(300)])
    drawn = np.array([[y[keep][column[keep] == c].min(), y[keep][column[keep] == c].max()]
                      for c in range(300)])  # fmt: skip
    np.testing.assert_array_equal(drawn, expected)


def test_a_short_series_or_a_single_instant_is_kept_whole() -> None:
    x = np.linspace(0.0, 1.0, 400)
    np.testing.assert_array_equal(envelope_indices(x, x**2, 100), np.arange(400))
    np.testing.assert_array_equal(envelope_indices(np.zeros(900), np.ones(900), 10), np.arange(900))


def test_nan_samples_do_not_hide_a_column_extreme() -> None:
    x = np.arange(2000, dtype=float)
    y = np.zeros(2000)
    y[100:110] = np.nan
    y[105] = np.nan
    y[120] = 5.0
    keep = envelope_indices(x, y, 20)
    assert 120 in keep


def test_bad_arguments_are_refused() -> None:
    x = np.arange(10.0)
    with pytest.raises(ValueError, match="columns: expected an integer >= 1"):
        envelope_indices(x, x, 0)
    with pytest.raises(ValueError, match=r"y: expected shape \(10,\)"):
        envelope_indices(x, x[:5], 3)
