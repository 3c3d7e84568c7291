"""Static figures of a comparison, laid out like the paper's Fig. 4–6, as PNG files (matplotlib).

The Rerun recordings are the interactive view; these pictures are for README and papers:

- ``paths_3d.png``: the desired path and the four 3-D trajectories (Fig. 4);
- ``error.png``: the position-error norm of each controller against time, the perturbation
  window shaded and the region radius marked (Fig. 5);
- ``thrusters.png``: the eight thruster forces of each controller (Fig. 6).

The time series are drawn from their envelope per pixel column
(``runs.outputs.line_envelope``): the same picture, every spike and the chattering's height
kept, from about a third of the samples (the thruster figure's 32 lines of 13 500 samples
were most of its drawing time).

matplotlib is imported by the functions that draw (:func:`preload`), not with this module, so
that a process that only names the figures (``odin-sim compare``'s own, which hands the drawing
to its workers) never loads it.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from odin_sim.common.atomic import atomic_path
from odin_sim.control.interface import ControllerError
from odin_sim.control.registry import load_controller
from odin_sim.runs.outputs.line_envelope import envelope_indices
from odin_sim.runs.outputs.record_spool import RecordRows
from odin_sim.runs.signals import RunSignals

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Drawn = RunSignals | RecordRows
"""What a figure draws: a run's signals, or its recorded overview (``runs.outputs.record_spool``:
bounded, what ``odin-sim compare --figures`` passes)."""

FIGURE_NAMES = ("paths_3d.png", "error.png", "thrusters.png")
DRAWING_MODULES = (
    "matplotlib.figure", "mpl_toolkits.mplot3d", "matplotlib.backends.backend_agg",
)  # fmt: skip
"""What drawing a figure imports: matplotlib's object API (no pyplot state, no display
backend), its 3-D axes and the Agg renderer that writes the PNG."""
DPI = 110
"""Resolution of the PNG files [pixels per inch]."""
COLUMNS_PER_PIXEL = 2
"""Envelope columns per pixel of a time-series axis' width (``runs.outputs.line_envelope``):
our choice, two, so that a column stays narrower than a pixel however the layout widens the
axis."""


FIGURE_ROWS = {
    "paths_3d.png": ("eta", "position_desired"),
    "error.png": ("time_s", "position_error"),
    "thrusters.png": ("time_s", "thrust"),
}
"""The recorded arrays each of :data:`FIGURE_NAMES` draws (besides the region's radius and the
perturbation window)."""


def figure_rows(name: str, rows: RecordRows) -> RecordRows:
    """``rows`` with only the arrays figure ``name`` draws (:data:`FIGURE_ROWS`), the others
    emptied (no rows, the same columns): what ``odin-sim compare`` sends a worker to draw it,
    a quarter to a ninth of the whole overview's bytes to pickle and pass through a pipe.

    Parameters
    ----------
    name : str
        One of :data:`FIGURE_NAMES`.
    rows : RecordRows
        A run's recorded rows.

    Returns
    -------
    RecordRows
        The same rows, the arrays the figure does not draw of length 0.
    """
    keep = FIGURE_ROWS[name]
    emptied = {
        field: value[:0]
        for field, value in rows._asdict().items()
        if isinstance(value, np.ndarray) and field not in keep
    }
    return rows._replace(**emptied)


def preload() -> None:
    """Import :data:`DRAWING_MODULES` now (what the first figure would otherwise do)."""
    for module in DRAWING_MODULES:
        importlib.import_module(module)


def _new_figure(**options: object) -> Figure:
    from matplotlib.figure import Figure

    return Figure(**options)


def _title(name: str) -> str:
    """The controller's label (``Controller.label``), or its name if it has none."""
    try:
        return load_controller(name).label or name
    except ControllerError:  # a name from a results file, not loadable here
        return name


def write_comparison_figures(directory: Path, runs: Mapping[str, Drawn], title: str) -> list[Path]:
    """Write the three figures of ``runs`` (controller name → signals or overview) into
    ``directory`` (the rows as given: the caller bounds them).

    Each file is written to a temporary name and renamed, so a failure leaves no partial PNG.

    Parameters
    ----------
    directory : Path
        The folder (created if needed).
    runs : Mapping[str, Drawn]
        Controller name → its signals or recorded rows (times [s], positions and errors [m],
        thrusts [N]).
    title : str
        The figures' title (the scenario).

    Returns
    -------
    list[Path]
        ``paths_3d.png``, ``error.png``, ``thrusters.png`` in ``directory``.
    """
    return [write_comparison_figure(directory, name, runs, title) for name in FIGURE_NAMES]


def write_comparison_figure(
    directory: Path, name: str, runs: Mapping[str, Drawn], title: str
) -> Path:
    """Write the figure ``name`` (one of :data:`FIGURE_NAMES`) of ``runs`` into ``directory``:
    one of :func:`write_comparison_figures`' three, on its own (each can be drawn in another
    process: they share nothing).

    Parameters
    ----------
    directory : Path
        The folder (created if needed).
    name : str
        One of :data:`FIGURE_NAMES`.
    runs : Mapping[str, Drawn]
        Controller name → its signals or recorded rows; at least one.
    title : str
        The figure's title.

    Returns
    -------
    Path
        The PNG written (110 dpi).

    Raises
    ------
    ValueError
        For no runs.
    """
    if not runs:
        raise ValueError("runs: expected at least one controller's signals, got none")
    makers = dict(zip(FIGURE_NAMES, (_paths_figure, _error_figure, _thruster_figure), strict=True))
    figure = makers[name](runs, title)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / name
    write_png(figure, path)
    return path


def write_png(figure: Figure, path: Path) -> None:
    """Write ``figure``, laid out by ``tight_layout``, to ``path`` as a PNG at :data:`DPI`,
    atomically (``common.atomic``: complete or absent).

    ``Figure.tight_layout`` leaves a placeholder layout engine on the figure, and with any
    engine set, ``savefig`` lays the whole figure out once more before it draws (ticks, labels
    and legends: about 15 % of a comparison figure's time). The layout is already done, so
    the engine is dropped first: the PNG is the same to the byte.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure, its layout done.
    path : Path
        The PNG file; its folder must exist.
    """
    figure.set_layout_engine(None)
    with atomic_path(path) as partial:
        figure.savefig(partial, dpi=DPI, format="png")


def _grid(n: int) -> tuple[int, int]:
    columns = 2 if n > 1 else 1
    return math.ceil(n / columns), columns


def _shade_window(axis: Axes, signals: Drawn) -> None:
    start, end = signals.perturbation_window_s
    if math.isfinite(start) and math.isfinite(end):
        axis.axvspan(start, end, color="tab:orange", alpha=0.12, label="perturbation")


def _paths_figure(runs: Mapping[str, Drawn], title: str) -> Figure:
    rows, columns = _grid(len(runs))
    figure = _new_figure(figsize=(5.2 * columns, 4.4 * rows))
    for k, (name, signals) in enumerate(runs.items()):
        axis = figure.add_subplot(rows, columns, k + 1, projection="3d")
        desired = signals.position_desired
        actual = signals.eta[:, :3]
        axis.plot(*desired.T, color="0.4", linestyle="--", linewidth=1.0, label="desired")
        axis.plot(*actual.T, color="tab:blue", linewidth=1.2, label="vehicle")
        axis.scatter(*actual[0], color="tab:green", s=15, label="start")
        axis.set_xlabel("x [m]")
        axis.set_ylabel("y [m]")
        axis.set_zlabel("z [m]")
        axis.set_title(_title(name), fontsize=10)
        if k == 0:
            axis.legend(fontsize=8, loc="upper left")
    figure.suptitle(f"{title}: 3-D paths (cf. the paper's Fig. 4)")
    figure.tight_layout()
    return figure


def _time_series_figure(
    runs: Mapping[str, Drawn],
    suptitle: str,
    ylabel: str,
    draw: Callable[[Axes, Drawn], None],
    legend_columns: int,
) -> Figure:
    """One panel per controller against time [s], the perturbation window shaded."""
    rows, columns = _grid(len(runs))
    figure = _new_figure(figsize=(6.0 * columns, 3.2 * rows))
    axes = figure.subplots(rows, columns, squeeze=False)
    for axis, (name, signals) in zip(axes.flat, runs.items(), strict=False):
        draw(axis, signals)
        _shade_window(axis, signals)
        axis.set_title(_title(name), fontsize=10)
        axis.set_xlabel("time [s]")
        axis.set_ylabel(ylabel)
        axis.grid(alpha=0.3)
        axis.legend(
            fontsize=7 if legend_columns <= 3 else 6, ncol=legend_columns, loc="upper right"
        )
    for axis in list(axes.flat)[len(runs) :]:
        axis.set_visible(False)
    figure.suptitle(suptitle)
    figure.tight_layout()
    return figure


def _plot_series(axis: Axes, t: np.ndarray, y: np.ndarray, **style: object) -> None:
    """``axis.plot(t, y, **style)`` of the samples the axis' pixel columns show
    (``runs.outputs.line_envelope``: every spike and the chattering's full height kept)."""
    width_px = axis.get_position().width * axis.figure.get_figwidth() * DPI
    keep = envelope_indices(t, y, max(1, math.ceil(COLUMNS_PER_PIXEL * width_px)))
    axis.plot(t[keep], y[keep], **style)


def _draw_error(axis: Axes, signals: Drawn) -> None:
    t = signals.time_s
    for i, label in enumerate("xyz"):
        _plot_series(axis, t, signals.position_error[:, i], linewidth=0.9, label=f"e_{label}")
    norm = np.linalg.norm(signals.position_error, axis=1)
    _plot_series(axis, t, norm, color="k", linewidth=1.0, label="|e|")
    radius = signals.region_radius_m
    if math.isfinite(radius):
        axis.axhline(radius, color="tab:red", linestyle=":", label=f"r = {radius:g} m")


def _draw_thrust(axis: Axes, signals: Drawn) -> None:
    for k in range(signals.thrust.shape[1]):
        _plot_series(axis, signals.time_s, signals.thrust[:, k], linewidth=0.7, label=f"T{k + 1}")


def _error_figure(runs: Mapping[str, Drawn], title: str) -> Figure:
    suptitle = f"{title}: position error (cf. the paper's Fig. 5)"
    return _time_series_figure(runs, suptitle, "position error [m]", _draw_error, 3)


def _thruster_figure(runs: Mapping[str, Drawn], title: str) -> Figure:
    suptitle = f"{title}: thruster forces (cf. the paper's Fig. 6)"
    return _time_series_figure(runs, suptitle, "thrust [N]", _draw_thrust, 5)
