"""A run's recorded rows, written to a file as the run goes and read back in chunks.

The recordings (``runs.outputs.recording``) and figures (``runs.outputs.figures``) show a run at its
``record_rate_hz``: every s-th row of the full-rate signals, s = round(f_s / record_rate_hz)
(``runs.signals.downsample_indices``, rows 0, s, 2s, … of the run). :class:`RecordSpool` is
the sink that keeps those rows of each chunk (``runs.loop.closed_loop.run_streaming``): it appends
the columns the recording shows (:data:`SPOOL_FIELDS`, float64, :data:`SPOOL_BYTES_PER_ROW`
bytes per row) to a raw file, so that a worker process holds one chunk at a time and the
parent reads the run back in chunks (:meth:`RecordedRun.chunks`) to write the ``.rrd`` files.
It also keeps an *overview* in memory, the rows at a coarser stride chosen so that the whole
run gives at most :data:`OVERVIEW_ROWS` rows (every recorded row for runs up to 400 s at
50 Hz, the paper's included): the static 3-D paths of the recording and the figures are drawn
from it, in memory that does not grow with the run.

The spool file is scratch: it lives in the command's staging folder (``common.atomic``) and
is removed with it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from odin_sim.runs.signals import RunSignals, TimeGrid, downsample_indices

if TYPE_CHECKING:
    from odin_sim.control.regions import Region

SPOOL_FIELDS: tuple[tuple[str, int], ...] = (
    ("time_s", 1),
    ("eta", 6),
    ("position_desired", 3),
    ("position_error", 3),
    ("wrench_realized", 6),
    ("thrust", 8),
    ("current", 3),
    ("sliding", 6),
    ("eta_measured", 6),
)
"""The recorded columns, in file order: what ``runs.outputs.recording`` logs and
``runs.outputs.figures`` draw."""
SPOOL_COLUMNS = sum(width for _, width in SPOOL_FIELDS)
SPOOL_BYTES_PER_ROW = 8 * SPOOL_COLUMNS
"""Bytes per recorded row in the spool file (336)."""
OVERVIEW_ROWS = 20_000
"""Most rows of a run's overview (static paths, figures): our choice, ≈ 7 MB per run."""
READ_ROWS = 3000
"""Recorded rows per chunk read back (60 s at 50 Hz)."""


class RecordRows(NamedTuple):
    """Recorded rows of one run (or of a chunk of it): the fields of RunSignals a recording
    and the figures read, same names and units (``runs.signals.RunSignals``).

    Attributes
    ----------
    time_s : numpy.ndarray
        (n,) sample times [s].
    eta : numpy.ndarray
        (n, 6) true pose: x, y, z [m] in W; φ, θ, ψ [rad] (ZYX Euler).
    position_desired : numpy.ndarray
        (n, 3) desired position p_d [m] in W.
    position_error : numpy.ndarray
        (n, 3) p − p_d [m] in W.
    wrench_realized : numpy.ndarray
        (n, 6) body wrench the thrusters produced [N, N m] in B.
    thrust : numpy.ndarray
        (n, 8) realized thruster forces [N].
    current : numpy.ndarray
        (n, 3) water velocity V_c [m/s] in W.
    sliding : numpy.ndarray
        (n, 6) sliding variable s [m/s, rad/s].
    eta_measured : numpy.ndarray or None
        (n, 6) the pose the controller was given [m, rad]; None when the run did not record it.
    region_radius_m : float
        Bounding radius of the objective region [m]; NaN for a point controller.
    perturbation_window_s : tuple[float, float]
        (start, end) of the perturbation [s]; (nan, nan) when none.
    region : Region or None
        The objective region; None for a point controller (or a sphere of
        ``region_radius_m``).
    """

    time_s: np.ndarray
    eta: np.ndarray
    position_desired: np.ndarray
    position_error: np.ndarray
    wrench_realized: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    sliding: np.ndarray
    eta_measured: np.ndarray | None
    region_radius_m: float
    perturbation_window_s: tuple[float, float]
    region: Region | None

    @property
    def n_samples(self) -> int:
        """n, the number of rows."""
        return int(self.time_s.shape[0])


def record_rows(signals: RunSignals, rows: np.ndarray | slice) -> RecordRows:
    """The rows ``rows`` of ``signals`` as RecordRows (copies).

    Parameters
    ----------
    signals : RunSignals
        A run's signals, or a chunk of them.
    rows : numpy.ndarray or slice
        Row indices (relative to ``signals``).

    Returns
    -------
    RecordRows
        The recorded fields at those rows, in the signals' units.
    """
    return RecordRows(
        *(np.array(getattr(signals, name)[rows]) for name, _ in SPOOL_FIELDS[:-1]),
        None if signals.eta_measured is None else np.array(signals.eta_measured[rows]),
        float(signals.region_radius_m),
        tuple(signals.perturbation_window_s),  # type: ignore[arg-type]
        signals.region,
    )


def record_stride(grid: TimeGrid, rate_hz: float) -> int:
    """``downsample_indices``' stride: round(f_s / rate), at least 1 (all rows of short runs).

    Parameters
    ----------
    grid : TimeGrid
        The run's time grid (f_s: its sample rate [Hz]).
    rate_hz : float
        The record rate [Hz].

    Returns
    -------
    int
        Rows of the run per recorded row.
    """
    if grid.n_samples < 2:
        return 1
    return max(1, round(grid.sample_rate_hz / rate_hz))


class RecordSource:
    """What a recording is written from: its rows at the record rate in chunks, and an overview.

    Implemented by :class:`RecordedRun` (a spool file) and :class:`InMemoryRecord` (whole
    signals); ``runs.outputs.recording`` reads either.

    Attributes
    ----------
    region_radius_m : float
        Bounding radius of the run's objective region [m]; NaN for a point controller.
    region : Region or None
        The run's objective region; None for a point controller (or a sphere of
        ``region_radius_m``).
    """

    region_radius_m: float
    region: Region | None

    def chunks(self, rows_per_chunk: int = READ_ROWS) -> Iterator[RecordRows]:  # pragma: no cover
        """The recorded rows in time order, at most ``rows_per_chunk`` at a time.

        Parameters
        ----------
        rows_per_chunk : int
            The most rows per chunk (a value below 1 is taken as 1).

        Yields
        ------
        RecordRows
            The next chunk of recorded rows.
        """
        raise NotImplementedError

    def overview(self) -> RecordRows:  # pragma: no cover
        """At most :data:`OVERVIEW_ROWS` rows spread over the run (the recorded rows when
        fewer): for static paths and figures.

        Returns
        -------
        RecordRows
            Every k-th recorded row, k the smallest stride that keeps them within the limit.
        """
        raise NotImplementedError


class InMemoryRecord(RecordSource):
    """A whole run's signals as a record source, at ``rate_hz``.

    Parameters
    ----------
    signals : RunSignals
        The whole run's signals (kept, not copied).
    rate_hz : float
        The record rate [Hz]: every round(f_s / rate_hz)-th row (``downsample_indices``).
    """

    def __init__(self, signals: RunSignals, rate_hz: float) -> None:
        self._signals = signals
        self._rows = downsample_indices(signals, rate_hz)
        self.region_radius_m = float(signals.region_radius_m)
        self.region = signals.region

    def chunks(self, rows_per_chunk: int = READ_ROWS) -> Iterator[RecordRows]:
        """The recorded rows in time order, copied from the signals a chunk at a time.

        Parameters
        ----------
        rows_per_chunk : int
            The most rows per chunk (a value below 1 is taken as 1).

        Yields
        ------
        RecordRows
            The next chunk of recorded rows.
        """
        step = max(1, rows_per_chunk)
        for start in range(0, self._rows.size, step):
            yield record_rows(self._signals, self._rows[start : start + step])

    def overview(self) -> RecordRows:
        """At most :data:`OVERVIEW_ROWS` of the recorded rows, evenly strided.

        Returns
        -------
        RecordRows
            Every ⌈n_recorded / OVERVIEW_ROWS⌉-th recorded row, from the first.
        """
        stride = max(1, math.ceil(self._rows.size / OVERVIEW_ROWS))
        return record_rows(self._signals, self._rows[::stride])


@dataclass(frozen=True)
class RecordedRun(RecordSource):
    """A finished spool: its file, its recorded row count, the overview and the run's scalars.

    Small and picklable (a worker process hands it to its parent); the rows stay in the file.

    Attributes
    ----------
    path : Path
        The spool file: ``n_rows`` rows of :data:`SPOOL_COLUMNS` float64 (native byte order).
    n_rows : int
        Recorded rows in the file.
    has_estimate : bool
        Whether the run recorded ``eta_measured`` (its columns are zeros otherwise).
    overview_rows : RecordRows
        The overview (:meth:`overview`), kept in memory.
    region_radius_m : float
        Bounding radius of the run's objective region [m]; NaN for a point controller.
    perturbation_window_s : tuple[float, float]
        (start, end) of the perturbation [s]; (nan, nan) when none.
    region : Region or None
        The run's objective region; None for a point controller (or a sphere of
        ``region_radius_m``).
    """

    path: Path
    n_rows: int
    has_estimate: bool
    overview_rows: RecordRows
    region_radius_m: float
    perturbation_window_s: tuple[float, float]
    region: Region | None

    def chunks(self, rows_per_chunk: int = READ_ROWS) -> Iterator[RecordRows]:
        """The recorded rows in time order, read from the file a chunk at a time.

        Parameters
        ----------
        rows_per_chunk : int
            The most rows per chunk (a value below 1 is taken as 1).

        Yields
        ------
        RecordRows
            The next chunk of recorded rows (``eta_measured`` None without an estimate).

        Raises
        ------
        OSError
            When the file holds fewer than ``n_rows`` rows.
        """
        step = max(1, rows_per_chunk)
        with open(self.path, "rb") as file:
            for start in range(0, self.n_rows, step):
                count = min(step, self.n_rows - start)
                block = np.fromfile(file, dtype=np.float64, count=count * SPOOL_COLUMNS)
                if block.size != count * SPOOL_COLUMNS:
                    raise OSError(f"{self.path}: the spool ends after {start} rows")
                yield self._rows_of(block.reshape(count, SPOOL_COLUMNS))

    def overview(self) -> RecordRows:
        """The overview the spool kept while it was written.

        Returns
        -------
        RecordRows
            ``overview_rows``.
        """
        return self.overview_rows

    def _rows_of(self, block: np.ndarray) -> RecordRows:
        columns, at = [], 0
        for name, width in SPOOL_FIELDS:
            part = block[:, at : at + width]
            columns.append(part[:, 0].copy() if name == "time_s" else part.copy())
            at += width
        if not self.has_estimate:
            columns[-1] = None
        return RecordRows(*columns, self.region_radius_m, self.perturbation_window_s, self.region)

    def remove(self) -> None:
        """Delete the spool file."""
        self.path.unlink(missing_ok=True)


class RecordSpool:
    """The sink that writes a run's recorded rows to ``path`` (module docstring).

    Hand it to ``run_streaming(..., sinks=[spool])``; each chunk's rows at the record rate go
    to the file (:data:`SPOOL_BYTES_PER_ROW` bytes per row), a coarser overview stays in
    memory, and :meth:`close` returns the :class:`RecordedRun` a recording is written from.

    Parameters
    ----------
    path : Path
        The spool file (created, replaced if it exists).
    grid : TimeGrid
        The run's time grid (``runs.loop.closed_loop.time_grid(scenario)``): its sample rate
        [Hz] and row count.
    rate_hz : float
        The record rate [Hz] (a scenario's ``record_rate_hz``); every
        round(f_s / rate_hz)-th row of the run is kept.
    """

    def __init__(self, path: Path, grid: TimeGrid, rate_hz: float) -> None:
        self.path = Path(path)
        self._stride = record_stride(grid, rate_hz)
        recorded = -(-grid.n_samples // self._stride)
        self._overview_stride = self._stride * max(1, math.ceil(recorded / OVERVIEW_ROWS))
        self._file = open(self.path, "wb")  # closed by close() or discard()
        self._rows = 0
        self._overview: list[RecordRows] = []
        self._first: RunSignals | None = None

    def update(self, chunk: RunSignals) -> None:
        """Append the recorded rows of the next chunk of the run.

        Parameters
        ----------
        chunk : RunSignals
            Consecutive rows of the run (``chunk.first_row`` its first row's index), in
            order; read here and not kept.
        """
        first, n = chunk.first_row, chunk.n_samples
        if self._first is None:
            self._first = chunk
        rows = np.arange(-(-first // self._stride) * self._stride, first + n, self._stride) - first
        if rows.size:
            block = np.empty((rows.size, SPOOL_COLUMNS))
            at = 0
            for name, width in SPOOL_FIELDS:
                value = getattr(chunk, name)
                part = block[:, at : at + width]
                if value is None:
                    part[:] = 0.0
                elif name == "time_s":
                    part[:, 0] = value[rows]
                else:
                    part[:] = value[rows]
                at += width
            block.tofile(self._file)
            self._rows += rows.size
        step = self._overview_stride
        coarse = np.arange(-(-first // step) * step, first + n, step) - first
        if coarse.size:
            self._overview.append(record_rows(chunk, coarse))

    def close(self) -> RecordedRun:
        """Finish the file; the recorded run (the file stays until ``RecordedRun.remove``).

        Returns
        -------
        RecordedRun
            The file, its row count and the overview: what ``write_run_recording`` reads.

        Raises
        ------
        ValueError
            When no chunk was recorded.
        """
        self._file.close()
        first = self._first
        if first is None:
            raise ValueError(f"{self.path}: no chunk was recorded")
        parts = self._overview
        overview = RecordRows(
            *(np.concatenate([getattr(p, name) for p in parts]) for name, _ in SPOOL_FIELDS[:-1]),
            None if first.eta_measured is None else np.concatenate([p.eta_measured for p in parts]),
            float(first.region_radius_m),
            tuple(first.perturbation_window_s),  # type: ignore[arg-type]
            first.region,
        )
        return RecordedRun(
            self.path, self._rows, first.eta_measured is not None, overview,
            float(first.region_radius_m), tuple(first.perturbation_window_s),  # type: ignore[arg-type]
            first.region,
        )  # fmt: skip

    def discard(self) -> None:
        """Close and delete the file (a failed run)."""
        self._file.close()
        self.path.unlink(missing_ok=True)
