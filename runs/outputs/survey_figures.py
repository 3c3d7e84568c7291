"""The survey mission's figure, ``figures/survey.png``, for a comparison on a lawnmower path.

Four panels (matplotlib's object API, no pyplot state):

- top view: the desired path and each controller's track (x, y in W), the start, and the
  tidal current's direction at the start and the end of the run;
- the current's hodograph: the tidal ellipse its tip runs on, the arc the run covers and
  the sense it turns (``hydro.currents.TidalCurrent``);
- RMS cross-track error per leg, per controller (log scale: the controllers differ by orders
  of magnitude), from the ``survey`` section of the metrics (``runs.metrics.survey``);
- energy per kilometre travelled per leg, per controller.

``odin-sim compare SCENARIO --figures`` writes it beside the other figures when the scenario's
path is a lawnmower; ``tools/survey_report.py`` copies it to ``docs/results/survey/``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.hydro.currents import TidalCurrent
from odin_sim.runs.outputs.figures import (  # the controller's label, as the other figures
    _title,
    write_png,
)
from odin_sim.runs.signals import RunSignals

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from odin_sim.runs.config.scenario import Scenario

SURVEY_FIGURE_NAME = "survey.png"
COLORS = ("tab:red", "tab:orange", "tab:blue", "tab:green", "tab:purple", "tab:brown")


def write_survey_figures(
    directory: Path,
    scenario: Scenario,
    runs: Mapping[str, tuple[RunSignals, Mapping[str, object]]],
) -> list[Path]:
    """Write ``survey.png`` into ``directory`` for a lawnmower scenario; [] for any other.

    The file is written whole or not at all (``common.atomic``).

    Parameters
    ----------
    directory : Path
        The folder (created if needed).
    scenario : Scenario
        The scenario (its lawnmower path).
    runs : Mapping[str, tuple[RunSignals, Mapping[str, object]]]
        Controller name → (its signals, at any rate; its metrics with the ``survey``
        section).

    Returns
    -------
    list[Path]
        [``directory/survey.png``], or [] (another path, or no runs).
    """
    if not isinstance(scenario.path, LawnmowerPath) or not runs:
        return []
    figure = survey_figure(scenario, runs)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / SURVEY_FIGURE_NAME
    write_png(figure, path)
    return [path]


def survey_figure(
    scenario: Scenario, runs: Mapping[str, tuple[RunSignals, Mapping[str, object]]]
) -> Figure:
    """The four panels described in the module docstring.

    Parameters
    ----------
    scenario : Scenario
        A scenario on a lawnmower path.
    runs : Mapping[str, tuple[RunSignals, Mapping[str, object]]]
        Controller name → (signals, metrics).

    Returns
    -------
    matplotlib.figure.Figure
        Top view, current hodograph, RMS cross-track error per leg [m], energy per km
        [kJ/km].
    """
    path = scenario.path
    assert isinstance(path, LawnmowerPath)
    from matplotlib.figure import Figure  # here, not at import: see runs.outputs.figures

    figure = Figure(figsize=(13.0, 9.0))
    grid = figure.add_gridspec(2, 2, width_ratios=(2.3, 1.0), height_ratios=(1.25, 1.0))
    top = figure.add_subplot(grid[0, 0])
    hodograph = figure.add_subplot(grid[0, 1])
    cross = figure.add_subplot(grid[1, 0])
    energy = figure.add_subplot(grid[1, 1])
    colors = dict(zip(runs, COLORS, strict=False))
    _top_view(top, scenario, runs, colors)
    _hodograph(hodograph, scenario)
    along = "leg (1, 3, 5, …: along the first leg's heading; 2, 4, …: against it)"
    _per_leg(cross, runs, colors, "cross_track_rms_m", "RMS cross-track error [m]", log=True,
             xlabel=along)  # fmt: skip
    _per_leg(energy, runs, colors, "energy_per_km_J", "energy per km travelled [kJ/km]", 1e-3)
    feedback = scenario.velocity_feedback
    figure.suptitle(
        f"{scenario.name}: {path.legs} legs of {path.leg_length_m:g} m, {path.spacing_m:g} m "
        f"apart, at {path.depth_m:g} m depth and {path.speed_mps:g} m/s "
        f"(velocity feedback: {feedback}; {scenario.duration_s:g} s)"
    )
    figure.tight_layout()
    return figure


def _label(name: str) -> str:
    return _title(name)


def _top_view(
    axis: Axes,
    scenario: Scenario,
    runs: Mapping[str, tuple[RunSignals, Mapping[str, object]]],
    colors: Mapping[str, str],
) -> None:
    path = scenario.path
    assert isinstance(path, LawnmowerPath)
    t = np.linspace(0.0, min(scenario.duration_s, path.end_s), 20_000)
    desired = path.sample(t)[0]
    axis.plot(desired[:, 0], desired[:, 1], color="0.3", linestyle="--", linewidth=1.6,
              label="desired", zorder=5)  # fmt: skip
    for name, (signals, _) in runs.items():
        track = signals.eta[:, :2]
        axis.plot(track[:, 0], track[:, 1], color=colors[name], linewidth=0.9,
                  label=_label(name), alpha=0.85)  # fmt: skip
    start = desired[0]
    axis.scatter([start[0]], [start[1]], color="k", s=25, zorder=6, label="start")
    current = scenario.current
    if isinstance(current, TidalCurrent):
        times = np.array([0.0, scenario.duration_s])
        velocity = current.at(times)[0][:, :2]
        low, high = desired[:, :2].min(axis=0), desired[:, :2].max(axis=0)
        span = high - low
        tail = np.array([low[0] + 0.02 * span[0], high[1] + 0.2 * max(span[1], 10.0)])
        scale = 0.1 * span[0] / max(current.major_mps, 1e-9)  # [m per m/s]
        for v, style in zip(velocity, ("-", ":"), strict=True):
            axis.annotate(
                "", xy=tail + scale * v, xytext=tail,
                arrowprops={"arrowstyle": "-|>", "color": "tab:cyan", "linestyle": style,
                            "linewidth": 2.0},
            )  # fmt: skip
        speeds = np.linalg.norm(velocity, axis=1)
        axis.text(
            tail[0] + 0.16 * span[0], tail[1],
            f"current V_c: {speeds[0]:.2f} m/s at t = 0 (solid),\n"
            f"{speeds[1]:.2f} m/s at t = {times[1]:g} s (dotted)",
            fontsize=7, color="tab:cyan", va="center",
        )  # fmt: skip
    axis.set_aspect("equal", adjustable="datalim")
    axis.set_xlabel("x [m]")
    axis.set_ylabel("y [m]")
    axis.set_title("top view: desired path and tracks", fontsize=10)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, loc="upper right", ncol=3)


def _hodograph(axis: Axes, scenario: Scenario) -> None:
    current = scenario.current
    axis.set_title("tidal current V_c (tip over one period)", fontsize=10)
    axis.set_xlabel("V_c,x [m/s]")
    axis.set_ylabel("V_c,y [m/s]")
    axis.grid(alpha=0.3)
    if not isinstance(current, TidalCurrent):
        axis.text(0.5, 0.5, f"current: {scenario.current_kind}", ha="center",
                  transform=axis.transAxes)  # fmt: skip
        return
    whole = current.at(np.linspace(0.0, current.period_s, 721))[0]
    run = current.at(np.linspace(0.0, scenario.duration_s, 200))[0]
    axis.plot(whole[:, 0], whole[:, 1], color="0.6", linewidth=1.0, label="M2 ellipse")
    axis.plot(run[:, 0], run[:, 1], color="tab:cyan", linewidth=3.0, label="during the run")
    for v, marker, label in ((run[0], "o", "t = 0"), (run[-1], "s", "end")):
        axis.plot([0.0, v[0]], [0.0, v[1]], color="tab:cyan", linewidth=1.0)
        axis.scatter([v[0]], [v[1]], color="tab:cyan", marker=marker, s=30, label=label)
    quarter = current.at(np.array([current.period_s / 8, current.period_s / 8 + 600.0]))[0]
    axis.annotate(
        "", xy=quarter[1, :2], xytext=quarter[0, :2],
        arrowprops={"arrowstyle": "-|>", "color": "0.4"},
    )  # fmt: skip
    sense = "counterclockwise" if current.counterclockwise else "clockwise"
    hours = current.period_s / 3600.0
    axis.text(0.02, 0.02, f"turns {sense}, period {hours:.2f} h", fontsize=7,
              transform=axis.transAxes)  # fmt: skip
    axis.scatter([0.0], [0.0], color="k", s=8)
    axis.set_aspect("equal", adjustable="datalim")
    axis.legend(fontsize=7, loc="upper right")


def _per_leg(
    axis: Axes,
    runs: Mapping[str, tuple[RunSignals, Mapping[str, object]]],
    colors: Mapping[str, str],
    key: str,
    ylabel: str,
    scale: float = 1.0,
    log: bool = False,
    xlabel: str = "leg",
) -> None:
    legs = np.arange(1, 2)
    for name, (_, metrics) in runs.items():
        survey = metrics.get("survey")
        if not isinstance(survey, Mapping):
            continue
        values = [math.nan if v is None else scale * float(v) for v in survey["per_leg"][key]]
        legs = np.arange(1, len(values) + 1)
        axis.plot(legs, values, marker="o", markersize=4, color=colors[name], label=_label(name))
    if log:
        axis.set_yscale("log")
    axis.set_xticks(legs)
    axis.set_xlabel(xlabel)
    axis.set_ylabel(ylabel)
    axis.grid(alpha=0.3, which="both")
    axis.legend(fontsize=7)
