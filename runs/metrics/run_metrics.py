"""Run metrics: what the paper measures (docs/formulation.md §6), computed from one run's signals.

Pure NumPy functions on arrays, one entry point :func:`compute_metrics` that turns a
:class:`~runs.signals.RunSignals` into a JSON-ready dict, and :func:`comparison_table`, which
sets the measured figures beside the paper's (:data:`PAPER_TABLE`). ``compute_metrics`` on a
whole run's signals is the definition; ``runs.metrics.stream.RunMetrics`` computes the same
dict from the run's chunks as it goes (what ``odin-sim`` reports), with the per-row terms
defined here (:class:`Target`, :func:`error_norm`, :func:`decimation_range`, :func:`window_rows`).

Notation
--------
Samples k have times t_k at the signal rate f_s = ``signals.sample_rate_hz`` (uniform).
The *window* is the set K of samples with t_start − ε ≤ t_k ≤ t_end + ε (inclusive, ε = 10⁻⁶/f_s),
for ``perturbation_window_s = (t_start, t_end)`` clipped to the run; n = |K| ≥ 2 is required.
T = t_last − t_first is the window duration [s] over the samples in K (t_first, t_last: its first
and last sample). When the perturbation window is (nan, nan) the "perturbation" section is
computed over the whole run and equals "whole_run". Integrals ∫ · dt are trapezoidal over K.
e_k = ‖p_k − p_d,k‖ is the position-error norm [m] (``position_error``); e_k,i its component on
axis i ∈ {x, y, z}.

Inside test and excess [m]: for the region controller, d_k = dist(Δp_k, R) is the Euclidean
distance from the error Δp_k = p_k − p_d,k to the objective region R (``signals.region``, a
:class:`~control.regions.Region`; a sphere of ``signals.region_radius_m`` when only the radius
is given), 0 inside: sphere max(‖Δp‖ − r, 0), box ‖max(|Δp_i| − r_i, 0)‖ (a free axis adds
nothing), ellipsoid the exact point-to-ellipsoid distance (a 1-D root find, not the algebraic
f), a set of regions (their intersection) max_j d_j, a lower bound on the distance to the
intersection that is 0 exactly when every f_j ≤ 0. For point controllers (r = NaN) d_k = e_k.
A sample is *inside* when d_k ≤ τ, τ = ``region_tolerance_m`` (region) or
``convergence_tolerance_m`` (point): within τ of the region, resp. of p_d (a NaN error counts
as outside). For a sphere this is e_k ≤ r + τ. Per axis i the threshold is
ρ_i = h_i + τ with h_i the region's half-extent on that axis (``Region.half_extent_m``:
r for a sphere, r_i for a box, inf on a free axis, a_i for an ellipsoid, the members' smallest
for a set), ρ_i = τ for point controllers.

Definitions (per section)
-------------------------
max_error_m
    max_{k∈K} e_k [m].
max_axis_error_m
    max_{k∈K, i} |e_k,i| [m]: the largest per-axis error, what the paper's per-axis error plots
    show (for an error of equal components it is max_error_m / √3). ``max_error_axis_m`` =
    {"x", "y", "z"}: max_{k∈K} |e_k,i| per axis.
max_excess_m
    max_{k∈K} d_k [m]: how far the vehicle left the region (the paper's 0.02 m for its region
    controller may mean this, it does not say); equal to max_error_m for point controllers.
mean_error_m, rms_error_m
    (1/n) Σ_K e_k and √((1/n) Σ_K e_k²) [m].
convergence_time_s
    t_j − t_first [s], j the first sample of the final run of inside samples that lasts to
    t_last: the error enters the threshold at t_j and stays within it until the window end.
    0 if every sample is inside (it never leaves); None if t_last itself is outside (it never
    settles). ``convergence_time_axis_s`` = {"x", "y", "z"}: the same with |e_k,i| ≤ ρ_i.
settling_time_s, recovery_time_s (top level only, when there is a perturbation window)
    The same rule applied from the window start, resp. the window end, to the end of the run:
    how long after the perturbation starts (ends) the error settles for good. A controller that
    cannot hold the error within ρ while the current acts (a point controller fed the
    water-relative velocity, docs/formulation.md §7) has no ``convergence_time_s`` but a finite
    ``settling_time_s`` longer than the window.
force_norm_N, moment_norm_Nm
    The paper's "two-norm over the perturbed period" (Table 3): √(Σ_{m} ‖F_{k_m}‖²) [N], with F
    = ``wrench_realized[:, :3]`` (moment: ``[:, 3:]`` [N m]), over the decimated samples k_m =
    first + round(m f_s / f_n), m = 0 … ⌊T f_n⌋, f_n = ``norm_sample_rate_hz``: the full-rate
    sample nearest each time t_first + m/f_n (an exact stride of f_s/f_n samples when f_n divides
    f_s). A constant ‖F‖ over T gives ‖F‖ √(⌊T f_n⌋ + 1). f_n > f_s is an error. The count is
    ``norm_sample_count``. The value scales with √f_n, the paper gives no rate: compare by ratio.
force_rms_N, moment_rms_Nm
    √((1/n) Σ_K ‖F_k‖²) [N], [N m], at the full rate: rate-free.
force_integral_Ns, moment_integral_Nms
    ∫_K ‖F‖ dt [N s], [N m s].
chattering, chattering_command
    Total-variation rate of the thruster signals, Σ_{k,k+1∈K} Σ_j |u_j[k+1] − u_j[k]| / T [N/s],
    u = ``thrust`` (realized) or ``thrust_command`` (what the SMC switches). A square wave
    between ±A at frequency f gives 4 A f per signal (two jumps of 2A per period), so
    8 × 4 A f for eight such thrusters; a smooth signal gives its net swings over T (a ramp
    from 0 to U: U/T). For broadband noise the value grows with f_s: it is stated at the
    control rate.
thruster_effort, thruster_effort_sq
    ∫_K Σ_j |u_j| dt [N s] and ∫_K Σ_j u_j² dt [N² s], u = ``thrust``. Under a quadratic power
    model P = c Σ_j u_j² the electrical energy is c · thruster_effort_sq.
inside_region_fraction
    (1/n) |{k ∈ K : d_k ≤ τ}| [-] (for point controllers: e_k ≤ convergence_tolerance_m).

Output of :func:`compute_metrics`: the "perturbation" section's keys at top level (the paper's
figures), the sections "perturbation" and "whole_run" (each with ``norm_sample_rate_hz``), and
``signal_rate_hz``, ``convergence_threshold_m`` (τ, the tolerance on d_k), ``distance_to``
("region" or "set point": what d_k is measured to), ``region_radius_m``
(the bounding radius; None for point controllers or an unbounded box),
``convergence_threshold_axis_m`` (ρ_i, None where infinite), ``perturbation_window_s`` (None
when none), ``perturbation_is_whole_run`` and
``settings``. Floats only, None where undefined, never NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Protocol

import numpy as np

from odin_sim.control.regions import Region, SphereRegion
from odin_sim.control.registry import CONTROLLER_NAMES
from odin_sim.runs.metrics.estimation import estimation_errors
from odin_sim.runs.metrics.faults import fault_metrics
from odin_sim.runs.metrics.row_norms import row_norm, row_squares
from odin_sim.runs.signals import RunSignals

AXES = ("x", "y", "z")
REFERENCE_CONTROLLER = "region_stsmc"
"""The proposed controller, the one the comparison table gives ratios to."""

# Putranti & Ismail, Table 3 (two-norms of force and moment over the perturbed period) and
# Section 4 (maximum error; convergence after the perturbation). Convergence: SMC 180 s on x, y
# and 15 s on z (the sentence follows the fuzzy SMC's start-up times; docs/formulation.md §6 reads
# it as SMC's), STSMC 30 s on all axes, proposed 5 s; fuzzy SMC's is not stated (None).
PAPER_TABLE: dict[str, dict[str, float | None]] = {
    "smc": {
        "force_norm_N": 442.45,
        "moment_norm_Nm": 449.58,
        "max_error_m": 0.3,
        "convergence_time_s": 180.0,
        "convergence_time_z_s": 15.0,
    },
    "fuzzy_smc": {
        "force_norm_N": 440.13,
        "moment_norm_Nm": 463.97,
        "max_error_m": 0.3,
        "convergence_time_s": None,
        "convergence_time_z_s": None,
    },
    "stsmc": {
        "force_norm_N": 463.45,
        "moment_norm_Nm": 172.27,
        "max_error_m": 0.4,
        "convergence_time_s": 30.0,
        "convergence_time_z_s": 30.0,
    },
    "region_stsmc": {
        "force_norm_N": 356.72,
        "moment_norm_Nm": 65.02,
        "max_error_m": 0.02,
        "convergence_time_s": 5.0,
        "convergence_time_z_s": None,
    },
}


@dataclass(frozen=True)
class MetricSettings:
    """How the metrics are taken.

    Attributes
    ----------
    norm_sample_rate_hz : rate f_n at which the force and moment two-norms are sampled [Hz]
        (our choice, the paper gives none)
    convergence_tolerance_m : point controllers: inside when ‖error‖ ≤ this [m]
    region_tolerance_m : region controller: inside when the distance from the error to the
        region is ≤ this [m] (a sphere: ‖error‖ ≤ r + this)
    """

    norm_sample_rate_hz: float = 10.0
    convergence_tolerance_m: float = 0.02
    region_tolerance_m: float = 0.01

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not (ok and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"MetricSettings.{field.name} must be a positive finite number, got {value!r}"
                )


# ---------------------------------------------------------------------------------------------
# Pure functions on arrays


def error_norm(position_error: np.ndarray) -> np.ndarray:
    """‖p − p_d‖ per row [m] of a (N, 3) error array.

    Parameters
    ----------
    position_error : numpy.ndarray
        (N, 3) errors p − p_d [m] in W (any array-like of floats).

    Returns
    -------
    numpy.ndarray
        (N,) Euclidean norms [m]; NaN where a row holds a NaN.
    """
    return row_norm(np.asarray(position_error, dtype=float))


def convergence_time(time_s: np.ndarray, error: np.ndarray, threshold: float) -> float | None:
    """Time [s] from ``time_s[0]`` until ``error`` enters ``threshold`` and stays until the end.

    Parameters
    ----------
    time_s : (n,) sample times [s]
    error : (n,) non-negative error magnitudes [m]; NaN counts as outside
    threshold : inside when error ≤ threshold [m]

    Returns
    -------
    0.0 if never outside, None if the last sample is outside, else t_j − t_0 with j the first
    sample of the final inside stretch.
    """
    outside = ~(np.asarray(error, dtype=float) <= threshold)
    if not outside.any():
        return 0.0
    last_out = int(np.flatnonzero(outside)[-1])
    if last_out == outside.size - 1:
        return None
    return float(time_s[last_out + 1] - time_s[0])


def decimation_indices(n_samples: int, signal_rate_hz: float, rate_hz: float) -> np.ndarray:
    """Indices into n uniform samples at f_s nearest the times m / f_n, m = 0 … ⌊(n−1) f_n/f_s⌋.

    An exact stride of f_s/f_n when f_n divides f_s.

    Parameters
    ----------
    n_samples : int
        n, the number of samples (>= 1).
    signal_rate_hz : float
        f_s, the samples' rate [Hz].
    rate_hz : float
        f_n, the decimated rate [Hz], <= f_s.

    Returns
    -------
    numpy.ndarray
        (⌊(n−1) f_n/f_s⌋ + 1,) int sample indices, increasing, each <= n − 1.

    Raises
    ------
    ValueError
        When f_n > f_s (beyond a relative 1e-9).
    """
    ratio, m_max = decimation_plan(n_samples, signal_rate_hz, rate_hz)
    return decimation_range(n_samples, ratio, 0, m_max + 1)


def decimation_plan(n_samples: int, signal_rate_hz: float, rate_hz: float) -> tuple[float, int]:
    """(f_s / f_n, m_max) of :func:`decimation_indices`.

    Parameters
    ----------
    n_samples : int
        n, the number of samples (>= 1).
    signal_rate_hz : float
        f_s, the samples' rate [Hz].
    rate_hz : float
        f_n, the decimated rate [Hz], <= f_s.

    Returns
    -------
    tuple[float, int]
        The ratio f_s / f_n [-] (samples per decimated sample) and m_max = ⌊(n−1) f_n/f_s⌋,
        the last decimated index.

    Raises
    ------
    ValueError
        When f_n > f_s (beyond a relative 1e-9).
    """
    if rate_hz > signal_rate_hz * (1.0 + 1e-9):
        raise ValueError(
            f"norm_sample_rate_hz = {rate_hz} Hz exceeds the signal rate {signal_rate_hz:.6g} Hz"
        )
    ratio = signal_rate_hz / rate_hz
    return ratio, math.floor((n_samples - 1) / ratio + 1e-9)


def decimation_range(n_samples: int, ratio: float, m_first: int, m_stop: int) -> np.ndarray:
    """Entries m_first … m_stop − 1 of :func:`decimation_indices` (the same integers).

    Parameters
    ----------
    n_samples : int
        n, the number of samples: indices are clipped to n − 1.
    ratio : float
        f_s / f_n [-] (:func:`decimation_plan`).
    m_first, m_stop : int
        The decimated indices m to take, m_first <= m < m_stop.

    Returns
    -------
    numpy.ndarray
        (m_stop − m_first,) int sample indices rint(m · ratio).
    """
    idx = np.rint(np.arange(m_first, m_stop) * ratio).astype(int)
    return np.minimum(idx, n_samples - 1)


def sampled_two_norm(vectors: np.ndarray, indices: np.ndarray) -> float:
    """√(Σ_m ‖v_{k_m}‖²) over the rows ``indices`` of a (n, d) array.

    Parameters
    ----------
    vectors : numpy.ndarray
        (n, d) vectors, e.g. the force [N] or moment [N m] of the realized wrench.
    indices : numpy.ndarray
        Row indices k_m (:func:`decimation_indices`).

    Returns
    -------
    float
        The two-norm, in the vectors' unit.
    """
    picked = np.asarray(vectors, dtype=float)[indices]
    return float(np.sqrt(np.sum(picked**2)))


def rms_norm(vectors: np.ndarray) -> float:
    """√(mean_k ‖v_k‖²) of a (n, d) array.

    Parameters
    ----------
    vectors : numpy.ndarray
        (n, d) vectors, n >= 1.

    Returns
    -------
    float
        The RMS norm, in the vectors' unit.
    """
    v = np.asarray(vectors, dtype=float)
    return float(np.sqrt(np.mean(row_squares(v))))


def norm_integral(vectors: np.ndarray, time_s: np.ndarray) -> float:
    """∫ ‖v‖ dt (trapezoidal) of a (n, d) array over ``time_s``.

    Parameters
    ----------
    vectors : numpy.ndarray
        (n, d) vectors.
    time_s : numpy.ndarray
        (n,) their times [s].

    Returns
    -------
    float
        The integral, in the vectors' unit times seconds (e.g. [N s]).
    """
    return float(np.trapezoid(row_norm(np.asarray(vectors, dtype=float)), time_s))


def total_variation_rate(signals: np.ndarray, time_s: np.ndarray) -> float:
    """Σ_k Σ_j |u_j[k+1] − u_j[k]| / (t_last − t_first) of a (n, m) array [unit/s].

    A square wave between ±A at frequency f gives 4 A f per column.

    Parameters
    ----------
    signals : numpy.ndarray
        (n, m) signals u, e.g. thrusts [N].
    time_s : numpy.ndarray
        (n,) their times [s]; t_last > t_first.

    Returns
    -------
    float
        The summed total variation per second, in the signals' unit per second (e.g. [N/s]).
    """
    u = np.asarray(signals, dtype=float)
    return float(np.sum(np.abs(np.diff(u, axis=0))) / (time_s[-1] - time_s[0]))


def effort(thrust: np.ndarray, time_s: np.ndarray) -> tuple[float, float]:
    """(∫ Σ_j |u_j| dt [N s], ∫ Σ_j u_j² dt [N² s]) of a (n, m) thrust array.

    Parameters
    ----------
    thrust : numpy.ndarray
        (n, m) thrusts u_j [N] of the m thrusters.
    time_s : numpy.ndarray
        (n,) their times [s]; the integrals are trapezoidal.

    Returns
    -------
    tuple[float, float]
        ∫ Σ_j |u_j| dt [N s] and ∫ Σ_j u_j² dt [N² s].
    """
    u = np.asarray(thrust, dtype=float)
    return (
        float(np.trapezoid(np.sum(np.abs(u), axis=1), time_s)),
        float(np.trapezoid(np.sum(u**2, axis=1), time_s)),
    )


def inside_fraction(error: np.ndarray, threshold: float) -> float:
    """Fraction of samples with error ≤ threshold (NaN counts as outside).

    Parameters
    ----------
    error : numpy.ndarray
        (n,) error magnitudes, e.g. d_k [m].
    threshold : float
        Inside when error ≤ threshold, in the error's unit (e.g. [m]).

    Returns
    -------
    float
        The fraction in [0, 1] [-] (NaN for n = 0).
    """
    e = np.asarray(error, dtype=float)
    return float(np.mean(e <= threshold))


class SampleTimes(Protocol):
    """The run's sample times, as an array or as a grid (``runs.signals.TimeGrid``).

    Attributes
    ----------
    n_samples : int
        The number of samples N.
    """

    n_samples: int

    def time(self, k: int) -> float:
        """The time of sample ``k``.

        Parameters
        ----------
        k : int
            A sample index, 0 <= k < N.

        Returns
        -------
        float
            t_k [s].
        """
        ...

    def searchsorted(self, value: float, side: str = "left") -> int:
        """Where ``value`` would be inserted among the times, as ``numpy.searchsorted``.

        Parameters
        ----------
        value : float
            A time [s].
        side : str
            ``"left"``: the first k with t_k >= value; ``"right"``: the first with t_k > value.

        Returns
        -------
        int
            The index k, 0 <= k <= N.
        """
        ...


@dataclass(frozen=True)
class ArrayTimes:
    """:class:`SampleTimes` of a ``time_s`` array.

    Attributes
    ----------
    time_s : numpy.ndarray
        (N,) sample times [s], increasing.
    """

    time_s: np.ndarray

    @property
    def n_samples(self) -> int:
        """N, the length of ``time_s``."""
        return int(self.time_s.shape[0])

    def time(self, k: int) -> float:
        """``time_s[k]``.

        Parameters
        ----------
        k : int
            A sample index, 0 <= k < N.

        Returns
        -------
        float
            t_k [s].
        """
        return float(self.time_s[k])

    def searchsorted(self, value: float, side: str = "left") -> int:
        """``numpy.searchsorted(time_s, value, side)``.

        Parameters
        ----------
        value : float
            A time [s].
        side : str
            ``"left"`` or ``"right"``, as NumPy's.

        Returns
        -------
        int
            The insertion index k, 0 <= k <= N.
        """
        return int(np.searchsorted(self.time_s, value, side=side))  # type: ignore[call-overload]


def window_slice(time_s: np.ndarray, window_s: tuple[float, float]) -> slice:
    """Rows of ``time_s`` inside ``window_s`` = (start, end) [s], inclusive; whole run if NaN.

    Parameters
    ----------
    time_s : numpy.ndarray
        (N,) sample times [s], increasing.
    window_s : tuple[float, float]
        (start, end) [s], start <= end; (nan, nan) for the whole run. Inclusive within
        ε = 10⁻⁶ of the mean sample interval.

    Returns
    -------
    slice
        The rows K of the window (at least two).

    Raises
    ------
    ValueError
        On a half-NaN window, start > end, or fewer than two samples inside.
    """
    return window_rows(ArrayTimes(np.asarray(time_s)), window_s)


def window_rows(times: SampleTimes, window_s: tuple[float, float]) -> slice:
    """:func:`window_slice` of the run's times as an array or a grid (the same rows).

    Parameters
    ----------
    times : SampleTimes
        The run's N sample times [s] (:class:`ArrayTimes`, or a ``runs.signals.TimeGrid``).
    window_s : tuple[float, float]
        (start, end) [s], start <= end; (nan, nan) for the whole run.

    Returns
    -------
    slice
        The rows K of the window (at least two).

    Raises
    ------
    ValueError
        On a half-NaN window, start > end, or fewer than two samples inside.
    """
    start, end = (float(w) for w in window_s)
    n = times.n_samples
    if math.isnan(start) and math.isnan(end):
        return slice(0, n)
    if math.isnan(start) or math.isnan(end) or start > end:
        raise ValueError(
            f"perturbation_window_s must be (start, end) with start ≤ end or (nan, nan), "
            f"got {window_s!r}"
        )
    t_first, t_last = times.time(0), times.time(n - 1)
    eps = 1e-6 * (t_last - t_first) / max(n - 1, 1)
    i0 = times.searchsorted(start - eps, side="left")
    i1 = times.searchsorted(end + eps, side="right")
    if i1 - i0 < 2:
        raise ValueError(
            f"perturbation_window_s = {window_s!r} holds {max(i1 - i0, 0)} samples of the run "
            f"[{t_first:.6g}, {t_last:.6g}] s; at least 2 are needed"
        )
    return slice(i0, i1)


# ---------------------------------------------------------------------------------------------
# Entry point


def _num(x: float | None) -> float | None:
    """A JSON-ready float: None for None or a non-finite value."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _check_signals(signals: RunSignals, min_rows: int = 2) -> None:
    t = np.asarray(signals.time_s)
    if t.ndim != 1 or t.shape[0] < min_rows:
        raise ValueError(
            f"RunSignals.time_s: expected shape (N,) with N ≥ {min_rows}, got {t.shape}"
        )
    n = t.shape[0]
    for name, width in (
        ("position_error", 3),
        ("wrench_realized", 6),
        ("thrust", None),
        ("thrust_command", None),
    ):
        shape = np.asarray(getattr(signals, name)).shape
        if len(shape) != 2 or shape[0] != n or (width is not None and shape[1] != width):
            expected = f"({n}, {width if width is not None else 'm'})"
            raise ValueError(f"RunSignals.{name}: expected shape {expected}, got {shape}")
    r = float(signals.region_radius_m)
    if not (math.isnan(r) or r >= 0):
        raise ValueError(f"RunSignals.region_radius_m must be ≥ 0, inf or NaN, got {r!r}")
    if signals.region is None and math.isinf(r):
        raise ValueError("RunSignals.region is needed for an unbounded region (radius inf)")


@dataclass(frozen=True)
class Target:
    """What the inside tests measure against: the region (or the set point) and τ, ρ_i.

    Attributes
    ----------
    region : Region or None
        The region d_k is the distance to; None: d_k = e_k (a point controller, or a region
        controller of radius 0).
    tolerance : float
        τ [m]: inside when d_k ≤ τ.
    axis_threshold : numpy.ndarray
        (3,) ρ_i [m]: inside on axis i when |e_k,i| ≤ ρ_i.
    is_region : bool
        Whether the run's controller tracks a region (a radius or a region was given).
    """

    region: Region | None
    tolerance: float
    axis_threshold: np.ndarray
    is_region: bool

    def distance(self, position_error: np.ndarray) -> np.ndarray:
        """(N,) d_k [m] of (N, 3) errors, row by row (NaN where the error is NaN).

        Parameters
        ----------
        position_error : numpy.ndarray
            (N, 3) errors Δp = p − p_d [m] in W.

        Returns
        -------
        numpy.ndarray
            (N,) distances d_k [m] to ``region`` (e_k when ``region`` is None).
        """
        err = np.asarray(position_error, dtype=float)
        if self.region is None:
            return error_norm(err)
        distance = np.asarray(self.region.distance(np.nan_to_num(err, nan=0.0)), dtype=float)
        return np.where(np.isnan(err).any(axis=1), np.nan, distance)


def target_of(signals: RunSignals, settings: MetricSettings) -> Target:
    """The run's :class:`Target` (its region, tolerance and axis thresholds).

    Parameters
    ----------
    signals : RunSignals
        The run's signals: ``region`` and ``region_radius_m`` [m] (NaN for a point
        controller) are read.
    settings : MetricSettings
        τ: ``region_tolerance_m`` [m] for a region controller, else
        ``convergence_tolerance_m`` [m].

    Returns
    -------
    Target
        ρ_i = h_i + τ [m] with h_i the region's half-extent, or τ for a point controller.
    """
    region = _region_of(signals)
    is_region = not math.isnan(float(signals.region_radius_m)) or signals.region is not None
    if region is None:
        tol = settings.region_tolerance_m if is_region else settings.convergence_tolerance_m
        return Target(None, tol, np.full(3, tol), is_region)
    tol = settings.region_tolerance_m
    return Target(region, tol, np.asarray(region.half_extent_m, dtype=float) + tol, True)


@dataclass(frozen=True)
class _Geometry:
    """Per-sample distance to the target and the thresholds of the inside tests."""

    distance: np.ndarray
    """(N,) d_k: distance [m] from the error to the region (point controllers: e_k)."""
    tolerance: float
    """τ [m]: inside when d_k ≤ τ."""
    axis_threshold: np.ndarray
    """(3,) ρ_i [m]: inside on axis i when |e_k,i| ≤ ρ_i."""
    is_region: bool


def _region_of(signals: RunSignals) -> Region | None:
    """The run's objective region: ``signals.region``, else a sphere of the radius, else None."""
    if signals.region is not None:
        return signals.region
    r = float(signals.region_radius_m)
    if math.isnan(r):
        return None
    return SphereRegion(r) if r > 0 else None


def _geometry(signals: RunSignals, settings: MetricSettings) -> _Geometry:
    target = target_of(signals, settings)
    distance = target.distance(signals.position_error)
    return _Geometry(distance, target.tolerance, target.axis_threshold, target.is_region)


def _section(signals: RunSignals, rows: slice, geometry: _Geometry, norm_rate_hz: float) -> dict:
    t = np.asarray(signals.time_s, dtype=float)[rows]
    err_vec = np.asarray(signals.position_error, dtype=float)[rows]
    wrench = np.asarray(signals.wrench_realized, dtype=float)[rows]
    thrust = np.asarray(signals.thrust, dtype=float)[rows]
    thrust_cmd = np.asarray(signals.thrust_command, dtype=float)[rows]
    e = error_norm(err_vec)
    d = geometry.distance[rows]
    tol = geometry.tolerance
    abs_err = np.abs(err_vec)
    idx = decimation_indices(t.shape[0], signals.sample_rate_hz, norm_rate_hz)
    force, moment = wrench[:, :3], wrench[:, 3:]
    eff, eff_sq = effort(thrust, t)
    return {
        "window_s": [_num(t[0]), _num(t[-1])],
        "duration_s": _num(t[-1] - t[0]),
        "n_samples": int(t.shape[0]),
        "max_error_m": _num(np.max(e)),
        "max_axis_error_m": _num(np.max(abs_err)),
        "max_error_axis_m": {axis: _num(np.max(abs_err[:, i])) for i, axis in enumerate(AXES)},
        "max_excess_m": _num(np.max(d)),
        "mean_error_m": _num(np.mean(e)),
        "rms_error_m": _num(np.sqrt(np.mean(e**2))),
        "convergence_time_s": _num(convergence_time(t, d, tol)),
        "convergence_time_axis_s": {
            axis: _num(convergence_time(t, abs_err[:, i], geometry.axis_threshold[i]))
            for i, axis in enumerate(AXES)
        },
        "force_norm_N": _num(sampled_two_norm(force, idx)),
        "moment_norm_Nm": _num(sampled_two_norm(moment, idx)),
        "norm_sample_rate_hz": float(norm_rate_hz),
        "norm_sample_count": int(idx.size),
        "force_rms_N": _num(rms_norm(force)),
        "moment_rms_Nm": _num(rms_norm(moment)),
        "force_integral_Ns": _num(norm_integral(force, t)),
        "moment_integral_Nms": _num(norm_integral(moment, t)),
        "chattering": _num(total_variation_rate(thrust, t)),
        "chattering_command": _num(total_variation_rate(thrust_cmd, t)),
        "thruster_effort": _num(eff),
        "thruster_effort_sq": _num(eff_sq),
        "inside_region_fraction": _num(inside_fraction(d, tol)),
    }


def _settling_after(
    time_s: np.ndarray, error: np.ndarray, since_s: float, threshold: float
) -> float | None:
    """Convergence time of ``error`` from ``since_s`` to the end of the run (None: too short)."""
    rows = slice(int(np.searchsorted(time_s, since_s, side="left")), time_s.shape[0])
    if rows.stop - rows.start < 2:
        return None
    return _num(convergence_time(time_s[rows], error[rows], threshold))


def compute_metrics(signals: RunSignals, settings: MetricSettings | None = None) -> dict:
    """Metrics of one run, JSON-ready (see the module docstring for every definition).

    Parameters
    ----------
    signals : the run's full-rate signals
    settings : tolerances and the two-norm rate; defaults to ``MetricSettings()``

    Returns
    -------
    dict with the perturbation-window figures at top level, sections "perturbation" and
    "whole_run" (same keys), and the rate, threshold, radius, window and settings used.
    """
    settings = MetricSettings() if settings is None else settings
    _check_signals(signals)
    t = np.asarray(signals.time_s, dtype=float)
    r = float(signals.region_radius_m)
    geometry = _geometry(signals, settings)
    window = tuple(float(w) for w in signals.perturbation_window_s)
    no_window = all(math.isnan(w) for w in window)

    rate = settings.norm_sample_rate_hz
    whole = _section(signals, slice(0, t.shape[0]), geometry, rate)
    rows = window_slice(t, window)
    perturbation = dict(whole) if no_window else _section(signals, rows, geometry, rate)
    settling = recovery = None
    if not no_window:
        d, tol = geometry.distance, geometry.tolerance
        settling = _settling_after(t, d, window[0], tol)
        recovery = _settling_after(t, d, window[1], tol)
    return {
        **perturbation,
        **estimation_errors(signals, slice(0, t.shape[0]) if no_window else rows),
        "settling_time_s": settling,
        "recovery_time_s": recovery,
        "signal_rate_hz": _num(signals.sample_rate_hz),
        "convergence_threshold_m": _num(geometry.tolerance),
        "distance_to": "region" if geometry.is_region else "set point",
        "convergence_threshold_axis_m": {
            axis: _num(geometry.axis_threshold[i]) for i, axis in enumerate(AXES)
        },
        "region_radius_m": _num(r) if geometry.is_region else None,
        "perturbation_window_s": None if no_window else [_num(w) for w in window],
        "perturbation_is_whole_run": no_window,
        "settings": asdict(settings),
        "perturbation": perturbation,
        "whole_run": whole,
        **fault_metrics(signals),
    }


# ---------------------------------------------------------------------------------------------
# Comparison with the paper


def _fmt(x: float | None, digits: int, none: str = "n/a") -> str:
    return none if x is None else f"{x:.{digits}f}"


def _ratio(x: float | None, ref: float | None) -> float | None:
    if x is None or ref is None or ref == 0:
        return None
    return x / ref


def _render(title: str, headers: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]

    def line(cells: list[str]) -> str:
        first = cells[0].ljust(widths[0])
        rest = (c.rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True))
        return "  ".join([first, *rest]).rstrip()

    rule = "-" * len(line(headers))
    return "\n".join([title, rule, line(headers), rule, *(line(r) for r in rows), rule])


@dataclass(frozen=True)
class _Figures:
    """What the comparison tables read: the measured and the paper's figures, by controller."""

    measured: Mapping[str, dict]
    paper: Mapping[str, dict]
    names: tuple[str, ...]  # the rows, in order
    ref: str = REFERENCE_CONTROLLER

    def sim(self, name: str, key: str, axis: str | None = None) -> float | None:
        """A measured figure (a per-axis one with ``axis``); None if missing."""
        m = self.measured.get(name)
        if m is None:
            return None
        value = m.get(key)
        if axis is not None:
            value = None if value is None else value.get(axis)
        return value

    def pap(self, name: str, key: str) -> float | None:
        """The paper's figure; None if it does not state one."""
        return self.paper.get(name, {}).get(key)

    def sim_ratio(self, name: str, key: str) -> float | None:
        """Measured figure / the reference controller's [-]."""
        return _ratio(self.sim(name, key), self.sim(self.ref, key))

    def pap_ratio(self, name: str, key: str) -> float | None:
        """The paper's figure / the paper's reference controller's [-]."""
        return _ratio(self.pap(name, key), self.pap(self.ref, key))


def _norm_block(f: _Figures, key: str, rms_key: str, unit: str, what: str, rate: str) -> str:
    """Force or moment two-norm (Table 3) and its RMS, measured beside the paper's."""
    rows = [
        [
            n,
            _fmt(f.sim(n, key), 2),
            _fmt(f.pap(n, key), 2),
            _fmt(f.sim_ratio(n, key), 2),
            _fmt(f.pap_ratio(n, key), 2),
            _fmt(f.sim(n, rms_key), 3),
            _fmt(f.sim_ratio(n, rms_key), 2),
        ]
        for n in f.names
    ]
    headers = [
        "controller",
        f"sim [{unit}]",
        f"paper [{unit}]",
        f"sim / {f.ref} [-]",
        f"paper / {f.ref} [-]",
        f"sim RMS [{unit}]",
        f"sim RMS / {f.ref} [-]",
    ]
    title = (
        f"{what} two-norm over the perturbation (Table 3); sim sampled at {rate} Hz, "
        "the paper's rate is not given"
    )
    return _render(title, headers, rows)


def _error_block(f: _Figures) -> str:
    """Maximum error [m] and the excess beyond the region."""
    key = "max_error_m"
    rows = [
        [
            n,
            _fmt(f.sim(n, key), 3),
            _fmt(f.pap(n, key), 3),
            _fmt(f.sim_ratio(n, key), 2),
            _fmt(f.pap_ratio(n, key), 2),
            _fmt(f.sim(n, "max_excess_m"), 3),
        ]
        for n in f.names
    ]
    headers = [
        "controller",
        "sim [m]",
        "paper [m]",
        f"sim / {f.ref} [-]",
        f"paper / {f.ref} [-]",
        "sim beyond r [m]",
    ]
    return _render("Maximum error ||p - p_d|| over the perturbation", headers, rows)


def _convergence_block(f: _Figures) -> str:
    """Convergence (overall and along z), settling and recovery times [s]."""
    key = "convergence_time_s"

    def sim_time(name: str, axis: str | None = None) -> str:
        if name not in f.measured:
            return "n/a"
        value = f.sim(name, "convergence_time_axis_s", axis) if axis else f.sim(name, key)
        return _fmt(value, 1, none="never")

    rows = [
        [
            n,
            sim_time(n),
            _fmt(f.pap(n, key), 1),
            _fmt(f.sim_ratio(n, key), 2),
            _fmt(f.pap_ratio(n, key), 2),
            sim_time(n, "z"),
            _fmt(f.pap(n, "convergence_time_z_s"), 1),
            _fmt(f.sim(n, "settling_time_s"), 1, none="never"),
            _fmt(f.sim(n, "recovery_time_s"), 1, none="never"),
        ]
        for n in f.names
    ]
    headers = [
        "controller",
        "sim [s]",
        "paper [s]",
        f"sim / {f.ref} [-]",
        f"paper / {f.ref} [-]",
        "sim z [s]",
        "paper z [s]",
        "sim settling [s]",
        "sim recovery [s]",
    ]
    title = (
        "Convergence time after the perturbation starts (within the window); settling: from "
        "the window start to the end of the run; recovery: after the window ends"
    )
    return _render(title, headers, rows)


def _simulation_block(f: _Figures) -> str:
    """Figures the paper does not give: chattering, effort, inside fraction."""
    rows = [
        [
            n,
            _fmt(f.sim(n, "chattering"), 2),
            _fmt(f.sim_ratio(n, "chattering"), 2),
            _fmt(f.sim(n, "chattering_command"), 2),
            _fmt(f.sim(n, "thruster_effort"), 2),
            _fmt(f.sim_ratio(n, "thruster_effort"), 2),
            _fmt(f.sim(n, "inside_region_fraction"), 3),
        ]
        for n in f.names
    ]
    headers = [
        "controller",
        "chattering [N/s]",
        f"/ {f.ref} [-]",
        "chattering cmd [N/s]",
        "effort [N s]",
        f"/ {f.ref} [-]",
        "inside fraction [-]",
    ]
    return _render("Simulation only, over the perturbation", headers, rows)


def comparison_table(
    metrics_by_controller: dict[str, dict], paper: dict[str, dict] | None = None
) -> str:
    """Plain-text tables of measured figures beside the paper's, with ratios to region_stsmc.

    Parameters
    ----------
    metrics_by_controller : controller name → :func:`compute_metrics` output
    paper : controller name → paper figures, keyed like :data:`PAPER_TABLE` (the default)

    Returns
    -------
    One block per quantity (force and moment two-norms, maximum error, convergence time) and one
    of simulation-only figures (chattering, effort, inside fraction); "n/a" where a value is
    missing or not stated, "never" for a measured convergence that did not happen.
    """
    paper = PAPER_TABLE if paper is None else paper
    names = [c for c in CONTROLLER_NAMES if c in metrics_by_controller or c in paper]
    names += sorted(c for c in metrics_by_controller if c not in names)
    figures = _Figures(metrics_by_controller, paper, tuple(names))
    rates = sorted({m.get("norm_sample_rate_hz") for m in metrics_by_controller.values()} - {None})
    rate = ", ".join(f"{r:g}" for r in rates) or "n/a"
    return (
        "\n\n".join(
            [
                _norm_block(figures, "force_norm_N", "force_rms_N", "N", "Force", rate),
                _norm_block(figures, "moment_norm_Nm", "moment_rms_Nm", "N m", "Moment", rate),
                _error_block(figures),
                _convergence_block(figures),
                _simulation_block(figures),
            ]
        )
        + "\n"
    )
