"""The text ``odin-sim run`` prints: a run's metrics with their units, and the files written."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only: the CLI's start-up imports no simulation
    from odin_sim.runs.comparison import RunOutcome
    from odin_sim.runs.config.scenario import Scenario


def _fmt(value: float | None, unit: str, digits: int = 3, none: str = "n/a") -> str:
    return none if value is None else f"{value:.{digits}f} {unit}"


def summary(scenario: Scenario, outcome: RunOutcome) -> str:
    """What ``odin-sim run`` prints of a run: its metrics with their units.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    outcome : RunOutcome
        The run's outcome (its metrics, wall time [s]).

    Returns
    -------
    str
        Lines of the window's figures (errors [m], times [s], norms [N, N m], chattering
        [N/s], effort [N s]) and, on a lawnmower path, the survey's.
    """
    m = outcome.metrics
    window = m.get("perturbation_window_s")
    over = (
        f"perturbation window {window[0]:g}-{window[1]:g} s"
        if window
        else "whole run (no perturbation window)"
    )
    axis = m.get("convergence_time_axis_s") or {}
    axes = ", ".join(f"{k} {_fmt(v, 's', 1, 'never')}" for k, v in axis.items())
    rate = m.get("norm_sample_rate_hz")
    threshold = m.get("convergence_threshold_m")
    target = m.get("distance_to", "set point")
    inside = m.get("inside_region_fraction")
    percent = None if inside is None else 100 * inside
    lines = [
        f"{outcome.controller} on {scenario.name}: {scenario.duration_s:g} s simulated in "
        f"{outcome.wall_time_s:.1f} s (velocity feedback: {scenario.velocity_feedback}, "
        f"seed {scenario.seed})",
        f"  over the {over}:",
        f"  max error            {_fmt(m.get('max_error_m'), 'm')}",
        f"  max axis error       {_fmt(m.get('max_axis_error_m'), 'm')}",
        f"  convergence time     {_fmt(m.get('convergence_time_s'), 's', 1, 'never')}"
        f"  ({axes}; within {_fmt(threshold, 'm')} of the {target})",
        f"  force two-norm       {_fmt(m.get('force_norm_N'), 'N', 2)}  (sampled at {rate:g} Hz)",
        f"  moment two-norm      {_fmt(m.get('moment_norm_Nm'), 'N m', 2)}",
        f"  force RMS            {_fmt(m.get('force_rms_N'), 'N')}",
        f"  moment RMS           {_fmt(m.get('moment_rms_Nm'), 'N m')}",
        f"  chattering           {_fmt(m.get('chattering'), 'N/s', 1)}",
        f"  thruster effort      {_fmt(m.get('thruster_effort'), 'N s', 1)}",
        f"  time within {_fmt(threshold, 'm')}  {_fmt(percent, '%', 1)} of the window",
    ]
    survey = m.get("survey")  # runs.metrics.survey, on a lawnmower path
    if survey:
        energy = survey["energy_per_km_J"]
        lines += [
            f"  cross-track RMS      {_fmt(survey['cross_track_rms_m'], 'm', 4)}, max "
            f"{_fmt(survey['cross_track_max_m'], 'm', 4)}  (on the survey legs flown)",
            f"  energy per km        {_fmt(None if energy is None else energy / 1e3, 'kJ/km', 1)}"
            f"  (ideal actuator disk; {_fmt(survey['distance_m'], 'm', 1)} travelled)",
        ]
    return "\n".join(lines)


def print_written(paths: Sequence[Path]) -> None:
    """Print ``wrote <path>`` per file written.

    Parameters
    ----------
    paths : Sequence[Path]
        The files, in order.
    """
    for path in paths:
        print(f"wrote {path}")
