"""The signals one closed-loop run produces, at the control rate: what metrics and recordings read.

Every array has one row per control step; rows are in time order. Frames follow
``docs/formulation.md`` §1: W is the world frame (z up), B the body frame.

A run is handed out in *chunks* (``runs.loop.closed_loop.run_streaming``): each chunk is a
:class:`RunSignals` of consecutive rows, ``first_row`` its first row's index in the run, and
the run's time grid (:class:`TimeGrid`) tells a consumer the whole run's length and rate
before the first chunk arrives. A consumer of chunks is a :class:`ChunkSink`; one that turns
them into metrics also has ``result()`` (:class:`MetricAccumulator`). The arrays of a chunk
are views of the loop's reused buffers, valid only during ``update``: a sink copies what it
keeps.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from odin_sim.control.regions import Region


@dataclass(frozen=True)
class RunSignals:
    """Full-rate time series of one run.

    Attributes
    ----------
    time_s : (N,) sample times [s]
    eta : (N, 6) pose [x, y, z (m, in W); phi, theta, psi (rad, ZYX Euler)]
    nu : (N, 6) body velocity [u, v, w (m/s); p, q, r (rad/s)], over ground, in B
    position_desired : (N, 3) desired position p_d [m] in W (the region's centre for the
        region controller)
    position_error : (N, 3) p - p_d [m] in W
    wrench_command : (N, 6) body wrench the controller asked for [N, N m] in B
    wrench_realized : (N, 6) body wrench the thrusters produced, B @ thrust [N, N m] in B
    thrust_command : (N, 8) thruster commands after allocation and saturation [N]
    thrust : (N, 8) realized (lagged) thruster forces [N]
    current : (N, 3) water velocity V_c [m/s] in W
    sliding : (N, 6) sliding variable s [m/s, rad/s]
    region_radius_m : bounding radius of the objective region [m] for the region controller
        (inf for a box with a free axis), NaN for point controllers; figures and recordings
        draw a sphere of it
    perturbation_window_s : (start, end) of the perturbation [s]; (nan, nan) when none
    eta_measured, nu_measured : (N, 6) the pose and body velocity the controller was given
        (the measurement stage's output; ``eta`` and ``nu`` are the truth); None when not
        recorded
    region : the objective region itself for the region controller (its inside test and
        distance give the metrics), None for point controllers; None with a finite
        ``region_radius_m`` means a sphere of that radius
    wrench_allocated : (N, 6) the wrench the allocator expected to realize [N, N m] in B (its
        own model of the thrusters: B·u for the blind allocator); None when not recorded
    allocation_attainable : (N,) 1 where the demanded wrench was attainable (blind: no
        scaling), else 0; None when not recorded
    fault_onset_s : onset of the first thruster fault [s]; nan without faults
    nu_measured_truth : (N, 6) the true value of what ``nu_measured`` measures: ν over ground,
        or relative to the water with ``velocity_feedback = "water"``; None when not recorded
    first_row : index in the run of row 0 (0 for a whole run; a chunk's first row)
    diagnostics : (N, ...) arrays by name: the diagnostic outputs of the loop's stages
        (``runs.loop.pipeline``: a stage's ``outputs``); empty for the shipped stage list
    """

    time_s: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    position_desired: np.ndarray
    position_error: np.ndarray
    wrench_command: np.ndarray
    wrench_realized: np.ndarray
    thrust_command: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    sliding: np.ndarray
    region_radius_m: float
    perturbation_window_s: tuple[float, float]
    eta_measured: np.ndarray | None = None
    nu_measured: np.ndarray | None = None
    region: Region | None = None
    wrench_allocated: np.ndarray | None = None
    allocation_attainable: np.ndarray | None = None
    fault_onset_s: float = float("nan")
    nu_measured_truth: np.ndarray | None = None
    first_row: int = 0
    diagnostics: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Number of rows."""
        return int(self.time_s.shape[0])

    @property
    def sample_rate_hz(self) -> float:
        """Rate of the rows [Hz] (uniform sampling is assumed)."""
        return float((self.n_samples - 1) / (self.time_s[-1] - self.time_s[0]))


@dataclass(frozen=True)
class TimeGrid:
    """A run's sample times t_k = k·dt, k = 0 … n − 1 [s], without holding them.

    Every value is the float the run's ``time_s`` array (``np.arange(n) * dt``) holds, so that
    what is computed from the grid equals what is computed from the array, bit for bit.

    Attributes
    ----------
    n_samples : number of rows n of the run
    dt_s : the sample period dt [s] (the control period)
    """

    n_samples: int
    dt_s: float

    def time(self, k: int) -> float:
        """t_k [s] (``np.arange(n)[k] * dt``: the same product).

        Parameters
        ----------
        k : int
            A row index (not checked against n).

        Returns
        -------
        float
            k · dt [s].
        """
        return float(k) * self.dt_s

    def times(self, first: int, count: int) -> np.ndarray:
        """t_first … t_{first + count − 1} [s] as an array.

        Parameters
        ----------
        first : int
            The first row.
        count : int
            Rows, >= 0.

        Returns
        -------
        numpy.ndarray
            (count,) times [s], the run's ``time_s`` floats at those rows.
        """
        return np.arange(first, first + count) * self.dt_s

    @property
    def t_last(self) -> float:
        """t_{n−1} [s]."""
        return self.time(self.n_samples - 1)

    @property
    def sample_rate_hz(self) -> float:
        """``RunSignals.sample_rate_hz`` of the whole run: (n − 1) / (t_{n−1} − t_0) [Hz]."""
        return float((self.n_samples - 1) / (self.t_last - self.time(0)))

    def searchsorted(self, value: float, side: str = "left") -> int:
        """``np.searchsorted(np.arange(n) * dt, value, side)``: the first k with t_k ≥ value
        ("left") or t_k > value ("right"); n if none.

        Parameters
        ----------
        value : float
            A time [s] (NaN sorts last: n).
        side : str
            ``"left"`` or ``"right"``.

        Returns
        -------
        int
            k in 0 … n.
        """
        n = self.n_samples
        if math.isnan(value):
            return n  # NumPy sorts NaN last

        def before(k: int) -> bool:  # t_k sorts before value
            return self.time(k) < value if side == "left" else self.time(k) <= value

        guess = value / self.dt_s
        k = 0 if not guess > 0 else n if guess >= n else math.ceil(guess)
        while k > 0 and not before(k - 1):
            k -= 1
        while k < n and before(k):
            k += 1
        return k


class ChunkSink(Protocol):
    """What a run hands its chunks to, in order (``runs.loop.closed_loop.run_streaming``)."""

    def update(self, chunk: RunSignals) -> None:
        """Take the next chunk (copy what is kept: its arrays are reused afterwards).

        Parameters
        ----------
        chunk : RunSignals
            The run's next rows (``first_row`` the first one's index in the run).
        """
        ...


class MetricAccumulator(ChunkSink, Protocol):
    """A sink that computes metrics as the run goes: ``result()`` once the last chunk is in."""

    def result(self) -> dict:
        """The metrics, JSON-ready (keys merged into the run's metrics).

        Returns
        -------
        dict
            Metric names to numbers (in the units their names say), None or nested dicts.
        """
        ...


class SignalCollector:
    """A sink that keeps every row: the whole run's :class:`RunSignals` (``run()``'s result).

    Its memory grows with the run (81 float64 columns of a closed loop: ≈ 0.65 kB per row).
    A chunk that is the whole run (``run()``'s default) is kept as it is, without a copy: the
    driver hands out no later chunk that could reuse its arrays.

    Parameters
    ----------
    grid : TimeGrid
        The run's time grid: its row count n sizes the arrays.
    """

    def __init__(self, grid: TimeGrid) -> None:
        self._n = grid.n_samples
        self._arrays: dict[str, np.ndarray | None] | None = None
        self._scalars: dict[str, object] = {}
        self._rows = 0
        self._whole: RunSignals | None = None
        self._diagnostics: dict[str, np.ndarray] = {}

    def update(self, chunk: RunSignals) -> None:
        """Copy the chunk's rows into the run's arrays (the whole run's chunk: keep it).

        Parameters
        ----------
        chunk : RunSignals
            The run's next rows; its ``first_row`` must follow the rows received.

        Raises
        ------
        ValueError
            When the chunk does not start at the next row.
        """
        if self._rows == 0 and chunk.first_row == 0 and chunk.n_samples == self._n:
            self._whole = chunk
            self._rows = self._n
            return
        if self._arrays is None:
            self._arrays = {}
            self._aliases: dict[str, str] = {}  # a field that is another's array (kept once)
            for f in fields(chunk):
                value = getattr(chunk, f.name)
                if f.name == "diagnostics":
                    self._diagnostics = {
                        name: np.zeros((self._n, *array.shape[1:]), array.dtype)
                        for name, array in value.items()
                    }
                    continue
                same = [n for n in self._arrays if getattr(chunk, n) is value]
                if isinstance(value, np.ndarray) and same:
                    self._aliases[f.name] = same[0]
                elif isinstance(value, np.ndarray):
                    self._arrays[f.name] = np.zeros((self._n, *value.shape[1:]), value.dtype)
                elif value is None and f.name in _ARRAY_FIELDS:
                    self._arrays[f.name] = None
                else:
                    self._scalars[f.name] = value
        first, count = chunk.first_row, chunk.n_samples
        if first != self._rows:
            raise ValueError(f"SignalCollector: chunk at row {first}, expected row {self._rows}")
        for name, array in self._arrays.items():
            if array is not None:
                array[first : first + count] = getattr(chunk, name)
        for name, array in self._diagnostics.items():
            array[first : first + count] = chunk.diagnostics[name]
        self._rows += count

    def signals(self) -> RunSignals:
        """The whole run (every row must have arrived).

        Returns
        -------
        RunSignals
            Every row, ``first_row`` 0.

        Raises
        ------
        ValueError
            When rows are missing.
        """
        if self._whole is not None:
            return self._whole
        if self._arrays is None or self._rows != self._n:
            raise ValueError(f"SignalCollector: {self._rows} of {self._n} rows received")
        aliased = {name: self._arrays[of] for name, of in self._aliases.items()}
        return RunSignals(  # type: ignore[arg-type]
            **self._arrays,
            **aliased,
            **{**self._scalars, "first_row": 0},
            diagnostics=self._diagnostics,
        )


_ARRAY_FIELDS = frozenset(
    {
        "eta_measured",
        "nu_measured",
        "wrench_allocated",
        "allocation_attainable",
        "nu_measured_truth",
    }
)
"""The optional array fields of RunSignals (None when not recorded)."""


def row_slice(signals: RunSignals, rows: slice) -> RunSignals:
    """The rows ``rows`` (a step-1 slice) of ``signals`` as a chunk (``first_row`` set).

    Parameters
    ----------
    signals : RunSignals
        A run's signals, or a chunk of them.
    rows : slice
        Rows relative to ``signals`` (a step other than 1 is ignored).

    Returns
    -------
    RunSignals
        Views of those rows; ``first_row`` = ``signals.first_row`` + the slice's start.
    """
    start, stop, _ = rows.indices(signals.n_samples)
    return RunSignals(
        **{
            f.name: value[start:stop] if isinstance(value, np.ndarray) else value
            for f in fields(signals)
            for value in (getattr(signals, f.name),)
            if f.name not in ("first_row", "diagnostics")
        },
        first_row=signals.first_row + start,
        diagnostics={name: a[start:stop] for name, a in signals.diagnostics.items()},
    )


def iter_chunks(signals: RunSignals, rows_per_chunk: int) -> Iterator[RunSignals]:
    """``signals`` as consecutive chunks of at most ``rows_per_chunk`` rows.

    Parameters
    ----------
    signals : RunSignals
        A run's signals.
    rows_per_chunk : int
        The most rows per chunk (below 1: 1).

    Yields
    ------
    RunSignals
        The next chunk (:func:`row_slice`).
    """
    step = max(1, int(rows_per_chunk))
    for start in range(0, signals.n_samples, step):
        yield row_slice(signals, slice(start, start + step))


def downsample_indices(signals: RunSignals, rate_hz: float) -> np.ndarray:
    """Row indices kept at ``rate_hz``: every k-th row from the first, k >= 1.

    k = round(sample rate / rate); all rows when the run is slower than that.

    Parameters
    ----------
    signals : RunSignals
        A run's signals (their ``sample_rate_hz``).
    rate_hz : float
        The rate to keep [Hz].

    Returns
    -------
    numpy.ndarray
        int row indices 0, k, 2k, … (all rows for fewer than two).
    """
    n = signals.n_samples
    if n < 2:
        return np.arange(n)
    stride = max(1, round(signals.sample_rate_hz / rate_hz))
    return np.arange(0, n, stride)


def downsampled(signals: RunSignals, rate_hz: float) -> RunSignals:
    """``signals`` with only the rows of ``downsample_indices(signals, rate_hz)``.

    Parameters
    ----------
    signals : RunSignals
        A run's signals.
    rate_hz : float
        The rate to keep [Hz].

    Returns
    -------
    RunSignals
        Copies of the kept rows; the scalars unchanged.
    """
    rows = downsample_indices(signals, rate_hz)
    return RunSignals(
        **{
            f.name: value[rows] if isinstance(value, np.ndarray) else value
            for f in fields(signals)
            for value in (getattr(signals, f.name),)
            if f.name != "diagnostics"
        },
        diagnostics={name: array[rows] for name, array in signals.diagnostics.items()},
    )
