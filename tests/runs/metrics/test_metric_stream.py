"""Streaming metrics (runs.metrics.stream) equal compute_metrics on the whole signals.

Synthetic runs (no simulation) fed in chunks of many sizes, with window edges, threshold
crossings, jumps of the thrust and the fault onset falling on and around chunk boundaries.
Every figure that is a max, a count, a crossing time or a row index must be bit for bit the
whole-run one; sums (means, RMS, two-norms, trapezoid integrals, total variations) agree to
rounding, within 1e-12 relative (they differ by a few ulps). The closed-loop cases (paper
scenarios, faults, a 2-hour run) are in tests/results/test_paper_results.py and test_long_run.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.control.regions import BoxRegion, EllipsoidRegion, RegionSet, SphereRegion
from odin_sim.runs.metrics.run_metrics import MetricSettings, compute_metrics
from odin_sim.runs.metrics.stream import RunMetrics, RunningSum
from odin_sim.runs.signals import RunSignals, TimeGrid, iter_chunks
from tests.support.metric_differences import metric_differences

NAN = float("nan")


def streamed(signals: RunSignals, grid: TimeGrid, rows: int, settings=None) -> dict:
    metrics = RunMetrics(grid, settings)
    for chunk in iter_chunks(signals, rows):
        metrics.update(chunk)
    return metrics.result()


def synthetic(n: int = 2001, dt: float = 0.01, seed: int = 3, **fields) -> RunSignals:
    """A run of n rows at dt with jumps, noise, a NaN-free error crossing thresholds often."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    error = 0.05 * np.column_stack([np.sin(0.7 * t), np.cos(1.3 * t), np.sin(0.2 * t + 1)])
    error += 0.01 * rng.standard_normal((n, 3))
    thrust = np.where(np.sin(7.0 * t)[:, None] > 0, 10.0, -10.0) * np.arange(1, 9)
    thrust = thrust + rng.standard_normal((n, 8))
    wrench = rng.standard_normal((n, 6)) * 5.0
    eta = rng.standard_normal((n, 6)) * 0.1
    base = dict(
        time_s=t, eta=eta, nu=rng.standard_normal((n, 6)), position_desired=np.zeros((n, 3)),
        position_error=error, wrench_command=wrench + rng.standard_normal((n, 6)),
        wrench_realized=wrench, thrust_command=thrust + 0.5 * rng.standard_normal((n, 8)),
        thrust=thrust, current=np.zeros((n, 3)), sliding=np.zeros((n, 6)),
        region_radius_m=NAN, perturbation_window_s=(4.0, 13.37),
        eta_measured=eta + 0.01 * rng.standard_normal((n, 6)),
        nu_measured=rng.standard_normal((n, 6)),
        wrench_allocated=wrench + 0.1 * rng.standard_normal((n, 6)),
        allocation_attainable=(rng.random(n) > 0.2).astype(float),
        nu_measured_truth=rng.standard_normal((n, 6)),
    )  # fmt: skip
    base.update(fields)
    return RunSignals(**base)


SIZES = [1, 2, 3, 7, 64, 333, 400, 1000, 1999, 2000, 2001, 5000]


@pytest.mark.parametrize("rows", SIZES)
def test_point_controller_in_chunks_equals_the_whole_run(rows: int) -> None:
    signals = synthetic()
    grid = TimeGrid(signals.n_samples, 0.01)
    whole = compute_metrics(signals)
    assert not metric_differences(whole, streamed(signals, grid, rows))


REGIONS = {
    "sphere": (SphereRegion(0.04), 0.04),
    "box": (BoxRegion(np.array([0.03, 0.05, np.inf])), np.inf),
    "ellipsoid": (EllipsoidRegion(np.array([0.03, 0.05, 0.02])), 0.05),
    "set": (RegionSet((SphereRegion(0.05), BoxRegion(np.array([0.02, 0.06, 0.04])))), 0.05),
}


@pytest.mark.parametrize("name", list(REGIONS))
@pytest.mark.parametrize("rows", [1, 17, 400, 2001])
def test_region_controller_in_chunks_equals_the_whole_run(name: str, rows: int) -> None:
    region, radius = REGIONS[name]
    signals = synthetic(region=region, region_radius_m=radius, fault_onset_s=7.0)
    grid = TimeGrid(signals.n_samples, 0.01)
    settings = MetricSettings(norm_sample_rate_hz=3.0, region_tolerance_m=0.005)
    whole = compute_metrics(signals, settings)
    assert whole["fault_recovery_time_s"] is not None or whole["fault_deviation_max_m"]
    assert not metric_differences(whole, streamed(signals, grid, rows, settings))


@pytest.mark.parametrize(
    ("window", "onset"),
    [((NAN, NAN), NAN), ((0.0, 20.0), 0.0), ((3.995, 4.015), 19.99), ((19.0, 20.0), 25.0),
     ((4.0, 4.01), 4.0)],
)  # fmt: skip
@pytest.mark.parametrize("rows", [1, 400, 401])
def test_windows_and_onsets_at_the_edges(window, onset, rows: int) -> None:
    signals = synthetic(perturbation_window_s=window, fault_onset_s=onset)
    grid = TimeGrid(signals.n_samples, 0.01)
    whole = compute_metrics(signals)
    assert not metric_differences(whole, streamed(signals, grid, rows))


def test_nan_errors_and_missing_estimates_are_handled_like_the_whole_run() -> None:
    signals = synthetic(eta_measured=None, nu_measured=None, wrench_allocated=None,
                        allocation_attainable=None)  # fmt: skip
    error = signals.position_error.copy()
    error[1500, 1] = NAN
    signals = synthetic(position_error=error, eta_measured=None, nu_measured=None,
                        wrench_allocated=None, allocation_attainable=None)  # fmt: skip
    grid = TimeGrid(signals.n_samples, 0.01)
    whole = compute_metrics(signals)
    assert whole["whole_run"]["max_error_m"] is None and whole["estimation_error_rms_m"] is None
    for rows in (1, 333, 2001):
        assert not metric_differences(whole, streamed(signals, grid, rows))


def test_boundary_terms_are_what_the_chunks_add() -> None:
    """A thrust that jumps only across a chunk boundary: the jump is counted once, in both the
    total variation and the effort's trapezoid; leaving out the boundary interval would lose
    it (the mutation this test catches)."""
    n, dt = 1001, 0.01
    thrust = np.zeros((n, 8))
    thrust[500:, 0] = 4.0  # the jump between rows 499 and 500
    signals = synthetic(n=n, thrust=thrust, thrust_command=thrust, perturbation_window_s=(NAN, NAN))
    stream = streamed(signals, TimeGrid(n, dt), 500)  # rows 0-499, then 500-999, then 1000
    # one jump of 4 N over T = 10 s; ∫|u| dt = 4 N × 5 s + the boundary interval (0 + 4)/2 × dt
    assert stream["chattering"] == pytest.approx(0.4, rel=1e-14)
    assert stream["chattering_command"] == pytest.approx(0.4, rel=1e-14)
    assert stream["thruster_effort"] == pytest.approx(20.0 + 2.0 * dt, rel=1e-14)
    assert stream["thruster_effort_sq"] == pytest.approx(16.0 * 5.0 + 8.0 * dt, rel=1e-14)
    assert not metric_differences(compute_metrics(signals), stream)


def test_chunks_out_of_order_or_missing_are_refused() -> None:
    signals = synthetic()
    grid = TimeGrid(signals.n_samples, 0.01)
    metrics = RunMetrics(grid)
    chunks = list(iter_chunks(signals, 500))
    metrics.update(chunks[0])
    with pytest.raises(ValueError, match="expected row 500"):
        metrics.update(chunks[2])
    metrics.update(chunks[1])
    with pytest.raises(ValueError, match="rows received"):
        metrics.result()


def test_running_sum_is_exactly_rounded() -> None:
    rng = np.random.default_rng(0)
    values = rng.standard_normal(10_000) * 10.0 ** rng.integers(-8, 8, 10_000)
    total = RunningSum()
    for v in values:
        total.add(v)
    assert total.value == math.fsum(values)
    total.add(math.inf)
    assert total.value == math.inf


@pytest.mark.parametrize("n", [1, 2, 3, 1000, 270_001])
@pytest.mark.parametrize("dt", [0.001, 0.01, 0.005, 1.0 / 3.0, 0.1])
def test_time_grid_searchsorted_is_numpys_on_the_time_array(n: int, dt: float) -> None:
    grid = TimeGrid(n, dt)
    t = np.arange(n) * dt
    assert grid.t_last == t[-1] and grid.times(0, n).tobytes() == t.tobytes()
    if n > 1:
        assert (
            grid.sample_rate_hz
            == RunSignals(
                t,
                *([np.zeros((n, 1))] * 10),
                NAN,
                (NAN, NAN),  # type: ignore[arg-type]
            ).sample_rate_hz
        )
    rng = np.random.default_rng(n)
    picks = t[rng.integers(0, n, 50)]
    values = np.concatenate([
        picks, np.nextafter(picks, -np.inf), np.nextafter(picks, np.inf),
        rng.uniform(-1.0, t[-1] + 1.0, 50), [-np.inf, np.inf, 0.0, -0.0, t[-1] + 1e-6],
    ])  # fmt: skip
    for value in values:
        for side in ("left", "right"):
            assert grid.searchsorted(float(value), side) == np.searchsorted(t, value, side)


def test_settings_and_windows_the_definition_refuses_are_refused_alike() -> None:
    signals = synthetic()
    grid = TimeGrid(signals.n_samples, 0.01)
    too_fast = MetricSettings(norm_sample_rate_hz=500.0)
    one_sample = synthetic(perturbation_window_s=(4.001, 4.002))
    for bad_signals, settings, message in ((signals, too_fast, "exceeds the signal rate"),
                                           (one_sample, None, "at least 2")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            compute_metrics(bad_signals, settings)
        with pytest.raises(ValueError, match=message):
            streamed(bad_signals, grid, 100, settings)
