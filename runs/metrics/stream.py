"""The run's metrics computed as it goes: ``runs.metrics.run_metrics.compute_metrics``, chunk
by chunk.

``compute_metrics(signals)`` on a whole run's signals is the definition (its docstring gives
every figure). :class:`RunMetrics` computes the same dict from the run's chunks
(``runs.signals``: consecutive rows, ``first_row`` the first one's index in the run) in memory
that does not depend on the run's duration, with the same per-row terms as the definition
(``Target.distance``, ``error_norm``, ``runs.metrics.estimation.squared_errors``,
``fault_metrics.allocation_gap``). Knowing the time grid up front (``TimeGrid``: n and dt), it
finds the window's rows, the settling and recovery starts and the fault horizon exactly as the
definition's ``searchsorted`` on the time array does. Across chunk boundaries:

- maxima, counts, the last sample outside a threshold (convergence, settling, recovery and
  fault-recovery times) and the first sample of the fault horizon are carried as they are:
  these figures equal the definition's bit for bit;
- sums (means, RMS, two-norms over the decimated samples, whose indices are the definition's
  own, taken from the section's first row) are carried as exact running sums of each chunk's
  NumPy sum (:class:`RunningSum`); trapezoid integrals and total variations carry the last row
  of the previous chunk, so the interval across each boundary is counted once. These equal
  the definition to rounding: the definition sums pairwise over the whole array, the stream
  per chunk, so they differ by a few ulps (≲ 1e-13 relative; tested at 1e-12).

Plugging in another accumulator (an object with ``update(chunk)`` and ``result() -> dict``,
``runs.signals.MetricAccumulator``): add its factory ``(scenario, grid) -> accumulator | None``
to :data:`METRIC_FACTORIES`; its result's keys are merged into the run's metrics after those
before it (None: it does not apply to this scenario).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict
from typing import TYPE_CHECKING

import numpy as np

from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.runs.metrics.estimation import KEYS as ESTIMATION_KEYS
from odin_sim.runs.metrics.estimation import squared_errors
from odin_sim.runs.metrics.faults import FAULT_TOLERANCE_M, allocation_gap, fault_horizon_s
from odin_sim.runs.metrics.row_norms import row_squares
from odin_sim.runs.metrics.run_metrics import (
    AXES,
    MetricSettings,
    Target,
    _num,
    decimation_plan,
    decimation_range,
    error_norm,
    target_of,
    window_rows,
)
from odin_sim.runs.metrics.survey import SurveyMetrics
from odin_sim.runs.signals import MetricAccumulator, RunSignals, TimeGrid

if TYPE_CHECKING:
    from odin_sim.runs.config.scenario import Scenario


class RunningSum:
    """An exactly rounded running sum of floats (Shewchuk's partials, as ``math.fsum``).

    Its memory is a handful of partials, whatever the number of terms; a non-finite term
    makes the sum that IEEE value (inf, −inf or NaN), as in NumPy.
    """

    def __init__(self) -> None:
        self._partials: list[float] = []
        self._special = 0.0

    def add(self, x: float) -> None:
        """Add one term.

        Parameters
        ----------
        x : float
            The term, in the sum's unit.
        """
        x = float(x)
        if not math.isfinite(x):
            self._special += x
            return
        kept = []
        for y in self._partials:
            if abs(x) < abs(y):
                x, y = y, x
            high = x + y
            low = y - (high - x)
            if low:
                kept.append(low)
            x = high
        kept.append(x)
        self._partials = kept

    @property
    def value(self) -> float:
        """The sum of the terms so far, correctly rounded (0.0 for none)."""
        return (
            self._special + math.fsum(self._partials)
            if self._special
            else math.fsum(self._partials)
        )


def _overlap(chunk: RunSignals, lo: int, hi: int) -> slice | None:
    """The chunk's local rows within the run's rows lo … hi − 1, or None."""
    first = chunk.first_row
    a, b = max(lo, first), min(hi, first + chunk.n_samples)
    return slice(a - first, b - first) if a < b else None


class _LastOutside:
    """The last row (run index) of rows lo … hi − 1 where a test failed, and the convergence
    time it gives (``runs.metrics.run_metrics.convergence_time``)."""

    def __init__(self, grid: TimeGrid, lo: int, hi: int) -> None:
        self._grid, self._lo, self._hi = grid, lo, hi
        self.last = -1

    def update(self, first_row: int, outside: np.ndarray) -> None:
        rows = np.flatnonzero(outside)
        if rows.size:
            self.last = first_row + int(rows[-1])

    def time(self) -> float | None:
        if self.last < 0:
            return 0.0
        if self.last == self._hi - 1:
            return None
        return self._grid.time(self.last + 1) - self._grid.time(self._lo)


class _Section:
    """``runs.metrics.run_metrics._section`` over the run's rows lo … hi − 1, chunk by chunk."""

    def __init__(
        self, grid: TimeGrid, lo: int, hi: int, target: Target, norm_rate_hz: float
    ) -> None:
        self._grid, self._lo, self._hi, self._target = grid, lo, hi, target
        self._rate = float(norm_rate_hz)
        n = hi - lo
        self._ratio, self._m_max = decimation_plan(n, grid.sample_rate_hz, norm_rate_hz)
        self._max_e = self._max_d = -math.inf
        self._max_axis = np.full(3, -math.inf)
        self._sums = {k: RunningSum() for k in (
            "e", "e2", "force_sampled", "moment_sampled", "force2", "moment2", "force_int",
            "moment_int", "tv", "tv_command", "effort", "effort_sq",
        )}  # fmt: skip
        self._inside = 0
        self._outside = _LastOutside(grid, lo, hi)
        self._outside_axis = [_LastOutside(grid, lo, hi) for _ in AXES]
        self._previous: dict[str, np.ndarray] | None = None  # the last row seen, for boundaries

    def update(self, chunk: RunSignals, rows: slice, d: np.ndarray) -> None:
        """Rows ``rows`` of ``chunk`` (within the section); ``d`` the chunk's distances."""
        first = chunk.first_row + rows.start
        t = chunk.time_s[rows]
        err = np.asarray(chunk.position_error, dtype=float)[rows]
        wrench = np.asarray(chunk.wrench_realized, dtype=float)[rows]
        thrust = np.asarray(chunk.thrust, dtype=float)[rows]
        command = np.asarray(chunk.thrust_command, dtype=float)[rows]
        e, dk, abs_err = error_norm(err), d[rows], np.abs(err)
        force, moment = wrench[:, :3], wrench[:, 3:]
        tol, sums = self._target.tolerance, self._sums

        self._max_e = np.maximum(self._max_e, np.max(e))
        self._max_d = np.maximum(self._max_d, np.max(dk))
        column_max = [np.max(abs_err[:, i]) for i in range(3)]  # exact, faster than axis=0
        self._max_axis = np.maximum(self._max_axis, column_max)
        sums["e"].add(np.sum(e))
        sums["e2"].add(np.sum(e**2))
        self._outside.update(first, ~(dk <= tol))
        for i, tracker in enumerate(self._outside_axis):
            tracker.update(first, ~(abs_err[:, i] <= self._target.axis_threshold[i]))
        self._inside += int(np.count_nonzero(dk <= tol))

        idx = self._decimated(first - self._lo, first - self._lo + t.shape[0]) - (first - self._lo)
        sums["force_sampled"].add(np.sum(force[idx] ** 2))
        sums["moment_sampled"].add(np.sum(moment[idx] ** 2))
        force_squares, moment_squares = row_squares(force), row_squares(moment)
        sums["force2"].add(np.sum(force_squares))
        sums["moment2"].add(np.sum(moment_squares))

        current = {
            "t": t,
            "force": np.sqrt(force_squares),  # row_norm, its squares reused
            "moment": np.sqrt(moment_squares),
            "effort": np.sum(np.abs(thrust), axis=1),
            "effort_sq": np.sum(thrust**2, axis=1),
            "thrust": thrust,
            "command": command,
        }
        joined = current
        if self._previous is not None:  # the interval across the boundary, counted once
            joined = {k: np.concatenate([self._previous[k], v]) for k, v in current.items()}
        tj = joined["t"]
        sums["force_int"].add(np.trapezoid(joined["force"], tj))
        sums["moment_int"].add(np.trapezoid(joined["moment"], tj))
        sums["effort"].add(np.trapezoid(joined["effort"], tj))
        sums["effort_sq"].add(np.trapezoid(joined["effort_sq"], tj))
        sums["tv"].add(np.sum(np.abs(np.diff(joined["thrust"], axis=0))))
        sums["tv_command"].add(np.sum(np.abs(np.diff(joined["command"], axis=0))))
        self._previous = {k: v[-1:].copy() for k, v in current.items()}

    def _decimated(self, lo: int, hi: int) -> np.ndarray:
        """The section-relative decimation indices within lo … hi − 1 (the definition's own)."""
        n, ratio = self._hi - self._lo, self._ratio
        m_first = max(0, math.floor(lo / ratio) - 2)
        m_stop = min(self._m_max + 1, math.ceil(hi / ratio) + 2)
        idx = decimation_range(n, ratio, m_first, max(m_first, m_stop))
        return idx[(idx >= lo) & (idx < hi)]

    def result(self) -> dict:
        grid, lo, hi, s = self._grid, self._lo, self._hi, self._sums
        n = hi - lo
        t0, t1 = grid.time(lo), grid.time(hi - 1)
        span = t1 - t0
        count = self._m_max + 1
        return {
            "window_s": [_num(t0), _num(t1)],
            "duration_s": _num(span),
            "n_samples": int(n),
            "max_error_m": _num(self._max_e),
            "max_axis_error_m": _num(np.max(self._max_axis)),
            "max_error_axis_m": {a: _num(self._max_axis[i]) for i, a in enumerate(AXES)},
            "max_excess_m": _num(self._max_d),
            "mean_error_m": _num(s["e"].value / n),
            "rms_error_m": _num(math.sqrt(s["e2"].value / n)),
            "convergence_time_s": _num(self._outside.time()),
            "convergence_time_axis_s": {
                a: _num(self._outside_axis[i].time()) for i, a in enumerate(AXES)
            },
            "force_norm_N": _num(math.sqrt(s["force_sampled"].value)),
            "moment_norm_Nm": _num(math.sqrt(s["moment_sampled"].value)),
            "norm_sample_rate_hz": self._rate,
            "norm_sample_count": int(count),
            "force_rms_N": _num(math.sqrt(s["force2"].value / n)),
            "moment_rms_Nm": _num(math.sqrt(s["moment2"].value / n)),
            "force_integral_Ns": _num(s["force_int"].value),
            "moment_integral_Nms": _num(s["moment_int"].value),
            "chattering": _num(s["tv"].value / span),
            "chattering_command": _num(s["tv_command"].value / span),
            "thruster_effort": _num(s["effort"].value),
            "thruster_effort_sq": _num(s["effort_sq"].value),
            "inside_region_fraction": _num(self._inside / n),
        }


class _Estimation:
    """``runs.metrics.estimation.estimation_errors`` over the run's rows lo … hi − 1."""

    def __init__(self, lo: int, hi: int) -> None:
        self._lo, self._hi = lo, hi
        self._sums = [RunningSum() for _ in ESTIMATION_KEYS]
        self._count = 0
        self._recorded = True

    def update(self, chunk: RunSignals) -> None:
        rows = _overlap(chunk, self._lo, self._hi)
        terms = None if rows is None else squared_errors(chunk, rows)
        if chunk.eta_measured is None or chunk.nu_measured is None:
            self._recorded = False
        if terms is None or not self._recorded:
            return
        for total, term in zip(self._sums, terms, strict=True):
            total.add(np.sum(term))
        self._count += rows.stop - rows.start

    def result(self) -> dict[str, float | None]:
        if not self._recorded or self._count == 0:
            return dict.fromkeys(ESTIMATION_KEYS)
        m2, v2, a2 = (total.value / self._count for total in self._sums)
        k_m, k_v, k_deg = ESTIMATION_KEYS
        return {k_m: math.sqrt(m2), k_v: math.sqrt(v2), k_deg: math.degrees(math.sqrt(a2))}


class _Faults:
    """``runs.metrics.faults.fault_metrics``, chunk by chunk."""

    def __init__(self, grid: TimeGrid) -> None:
        self._grid = grid
        self._recorded = True
        self._unattainable = 0
        self._gap_max = 0.0
        self._onset = math.nan
        self._rows: tuple[int, int] | None = None  # the horizon's rows
        self._e0 = math.nan
        self._deviation = -math.inf
        self._outside: _LastOutside | None = None

    def update(self, chunk: RunSignals) -> None:
        if chunk.allocation_attainable is None or chunk.wrench_allocated is None:
            self._recorded = False
        if not self._recorded:
            return
        if chunk.first_row == 0:
            self._start(float(chunk.fault_onset_s))
        self._unattainable += int(np.count_nonzero(chunk.allocation_attainable < 0.5))
        self._gap_max = max(self._gap_max, float(allocation_gap(chunk).max(initial=0.0)))
        if self._rows is None:
            return
        rows = _overlap(chunk, *self._rows)
        if rows is None:
            return
        e = np.linalg.norm(np.asarray(chunk.position_error, dtype=float)[rows], axis=1)
        if chunk.first_row + rows.start == self._rows[0]:
            self._e0 = e[0]
        d = np.abs(e - self._e0)
        self._deviation = max(self._deviation, float(d.max()))
        assert self._outside is not None
        self._outside.update(chunk.first_row + rows.start, d > FAULT_TOLERANCE_M)

    def _start(self, onset: float) -> None:
        self._onset = onset
        grid = self._grid
        if math.isfinite(onset) and not onset > grid.t_last:
            lo = grid.searchsorted(onset, side="left")
            hi = grid.searchsorted(fault_horizon_s(onset), side="right")
            self._rows = (lo, hi)
            self._outside = _LastOutside(grid, lo, hi)

    def result(self) -> dict[str, float | None]:
        if not self._recorded:
            return {}
        result: dict[str, float | None] = {
            "unattainable_fraction": float(self._unattainable / self._grid.n_samples),
            "allocation_error_max": float(self._gap_max),
            "fault_deviation_max_m": None,
            "fault_recovery_time_s": None,
        }
        if self._rows is None or self._outside is None:
            return result
        result["fault_deviation_max_m"] = float(self._deviation)
        last, hi = self._outside.last, self._rows[1]
        if last < 0:
            result["fault_recovery_time_s"] = 0.0
        elif last < hi - 1:
            result["fault_recovery_time_s"] = float(self._grid.time(last + 1) - self._onset)
        return result


class RunMetrics:
    """``compute_metrics`` of a run from its chunks (module docstring).

    Parameters
    ----------
    grid : the run's time grid (``runs.loop.closed_loop.time_grid``)
    settings : tolerances and the two-norm rate; defaults to ``MetricSettings()``
    """

    def __init__(self, grid: TimeGrid, settings: MetricSettings | None = None) -> None:
        if grid.n_samples < 2:
            raise ValueError(
                f"RunSignals.time_s: expected shape (N,) with N ≥ 2, got ({grid.n_samples},)"
            )
        self._grid = grid
        self._settings = MetricSettings() if settings is None else settings
        self._started = False
        self._faults = _Faults(grid)
        self._rows_seen = 0

    def _start(self, chunk: RunSignals) -> None:
        grid, settings = self._grid, self._settings
        self._target = target_of(chunk, settings)
        self._radius = float(chunk.region_radius_m)
        self._window = tuple(float(w) for w in chunk.perturbation_window_s)
        self._no_window = all(math.isnan(w) for w in self._window)
        n, rate = grid.n_samples, settings.norm_sample_rate_hz
        rows = window_rows(grid, self._window)  # type: ignore[arg-type]
        self._whole = _Section(grid, 0, n, self._target, rate)
        self._window_section = (
            None if self._no_window else _Section(grid, rows.start, rows.stop, self._target, rate)
        )
        self._estimation = _Estimation(rows.start, rows.stop)  # the whole run without a window
        self._settling = self._recovery = None
        if not self._no_window:
            self._settling = self._after(self._window[0])
            self._recovery = self._after(self._window[1])
        self._started = True

    def _after(self, since_s: float) -> _LastOutside | None:
        """``runs.metrics.run_metrics._settling_after``'s rows: from ``since_s`` to the end."""
        lo = self._grid.searchsorted(since_s, side="left")
        n = self._grid.n_samples
        return None if n - lo < 2 else _LastOutside(self._grid, lo, n)

    def update(self, chunk: RunSignals) -> None:
        """Take the run's next chunk into every section's running terms.

        Parameters
        ----------
        chunk : RunSignals
            The next rows; ``first_row`` must follow the rows seen.

        Raises
        ------
        ValueError
            When the chunk does not follow (or the window holds fewer than two samples, at
            the first chunk).
        """
        if chunk.first_row != self._rows_seen:
            raise ValueError(
                f"RunMetrics: chunk at row {chunk.first_row}, expected row {self._rows_seen}"
            )
        self._rows_seen += chunk.n_samples
        if not self._started:
            self._start(chunk)
        d = self._target.distance(chunk.position_error)
        whole = _overlap(chunk, 0, self._grid.n_samples)
        assert whole is not None
        self._whole.update(chunk, whole, d)
        if self._window_section is not None:
            rows = _overlap(chunk, self._window_section._lo, self._window_section._hi)
            if rows is not None:
                self._window_section.update(chunk, rows, d)
        self._estimation.update(chunk)
        outside = ~(d <= self._target.tolerance)
        for tracker in (self._settling, self._recovery):
            if tracker is not None:
                rows = _overlap(chunk, tracker._lo, tracker._hi)
                if rows is not None:
                    tracker.update(chunk.first_row + rows.start, outside[rows])
        self._faults.update(chunk)

    def result(self) -> dict:
        """The metrics of the whole run, as ``run_metrics.compute_metrics`` gives them.

        Returns
        -------
        dict
            The keys of ``compute_metrics`` (docs/concepts/metrics.md), JSON-ready, in SI
            units (the ``_m``, ``_s``, ``_N`` … suffixes).

        Raises
        ------
        ValueError
            When rows are missing.
        """
        if self._rows_seen != self._grid.n_samples:
            raise ValueError(
                f"RunMetrics: {self._rows_seen} of {self._grid.n_samples} rows received"
            )
        target = self._target
        whole = self._whole.result()
        section = self._window_section
        perturbation = dict(whole) if section is None else section.result()
        settling = None if self._settling is None else _num(self._settling.time())
        recovery = None if self._recovery is None else _num(self._recovery.time())
        return {
            **perturbation,
            **self._estimation.result(),
            "settling_time_s": settling,
            "recovery_time_s": recovery,
            "signal_rate_hz": _num(self._grid.sample_rate_hz),
            "convergence_threshold_m": _num(target.tolerance),
            "distance_to": "region" if target.is_region else "set point",
            "convergence_threshold_axis_m": {
                axis: _num(target.axis_threshold[i]) for i, axis in enumerate(AXES)
            },
            "region_radius_m": _num(self._radius) if target.is_region else None,
            "perturbation_window_s": None if self._no_window else [_num(w) for w in self._window],
            "perturbation_is_whole_run": self._no_window,
            "settings": asdict(self._settings),
            "perturbation": perturbation,
            "whole_run": whole,
            **self._faults.result(),
        }


class Keyed:
    """An accumulator whose result goes under one key of the metrics: {key: result()}.

    Parameters
    ----------
    key : str
        The key, e.g. ``"survey"``.
    accumulator : MetricAccumulator
        The accumulator it wraps.
    """

    def __init__(self, key: str, accumulator: MetricAccumulator) -> None:
        self.key, self._accumulator = key, accumulator

    def update(self, chunk: RunSignals) -> None:
        """Hand the chunk to the wrapped accumulator.

        Parameters
        ----------
        chunk : RunSignals
            The run's next rows.
        """
        self._accumulator.update(chunk)

    def result(self) -> dict:
        """The wrapped accumulator's result under ``key``.

        Returns
        -------
        dict
            ``{key: accumulator.result()}``.
        """
        return {self.key: self._accumulator.result()}


def _survey(scenario: Scenario, grid: TimeGrid) -> MetricAccumulator | None:
    """``runs.metrics.survey.SurveyMetrics`` under "survey", for a lawnmower path only."""
    if not isinstance(scenario.path, LawnmowerPath):
        return None
    return Keyed("survey", SurveyMetrics(scenario.path, scenario.hydro.water_density))


MetricFactory = Callable[["Scenario", TimeGrid], MetricAccumulator | None]

METRIC_FACTORIES: tuple[MetricFactory, ...] = (
    lambda scenario, grid: RunMetrics(grid, scenario.metrics),
    _survey,
)
"""The accumulators every run computes, in the order their results are merged."""


def metric_accumulators(scenario: Scenario, grid: TimeGrid) -> list[MetricAccumulator]:
    """Fresh accumulators of :data:`METRIC_FACTORIES` for one run (those that apply).

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (its metric settings, its path).
    grid : TimeGrid
        The run's time grid.

    Returns
    -------
    list[MetricAccumulator]
        ``RunMetrics``, and ``SurveyMetrics`` (under ``"survey"``) for a lawnmower path.
    """
    made = (factory(scenario, grid) for factory in METRIC_FACTORIES)
    return [accumulator for accumulator in made if accumulator is not None]


def merged_results(accumulators: Sequence[MetricAccumulator]) -> dict:
    """The accumulators' results merged into one dict, in order.

    Parameters
    ----------
    accumulators : Sequence[MetricAccumulator]
        Accumulators that have seen every chunk of the run.

    Returns
    -------
    dict
        Their results; a later key replaces an earlier one.
    """
    merged: dict = {}
    for accumulator in accumulators:
        merged.update(accumulator.result())
    return merged
