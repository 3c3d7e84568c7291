"""The realistic-sensing results' tables: ideal against realistic sensing, and over seeds.

Nothing here runs a simulation: the data is committed. ``odin-sim compare
paper-constant-sensed`` and ``paper-sine-noise-sensed`` (each also with ``--set
velocity_feedback=ground``) wrote ``docs/results/paper-*-sensed-*/metrics.json`` beside the
ideal cases of ``tools/report.py``; ``tools/sensing_seeds.py`` wrote
``docs/results/sensed-seeds.json``. ``BLOCKS`` renders their tables into the results pages
(``tools/pages.py``); ``python tools/sensing_report.py`` prints them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from scipy.stats import t as student_t

from odin_sim.control.registry import PAPER_CONTROLLERS

REPO = Path(__file__).resolve().parents[1]
COMPARED = (  # metric, header, digits
    ("force_norm_N", "force 2-norm [N]", 1),
    ("moment_norm_Nm", "moment 2-norm [N m]", 2),
    ("max_error_m", "max error [m]", 3),
    ("chattering", "chattering [N/s]", 0),
    ("thruster_effort", "effort [N s]", 0),
    ("inside_region_fraction", "inside [-]", 2),
)
ESTIMATION = (("estimation_error_rms_m", 3), ("estimation_error_rms_mps", 4),
              ("estimation_error_rms_deg", 3))  # fmt: skip
SEEDS = (  # metric, header, digits (mean ± the 95 % Student-t half-width)
    ("force_norm_N", "force 2-norm [N]", 1),
    ("moment_norm_Nm", "moment 2-norm [N m]", 2),
    ("max_error_m", "max error [m]", 3),
    ("chattering", "chattering [N/s]", 1),
    ("thruster_effort", "effort [N s]", 0),
    ("inside_region_fraction", "inside [-]", 3),
    ("estimation_error_rms_m", "estimation error RMS [m]", 3),
)


def _runs(results: Path, folder: str) -> dict:
    return json.loads((results / folder / "metrics.json").read_text())["runs"]


def ideal_vs_realistic(results: Path, scenario: str, feedback: str) -> str:
    """One case, ideal → realistic sensing, per controller (window figures); the estimation
    errors of the realistic run (RMS over the window [m, m/s, deg]).

    Parameters
    ----------
    results : Path
        The results folder, with ``<scenario>-<feedback>`` and ``<scenario>-sensed-<feedback>``.
    scenario : str
        ``paper-constant`` or ``paper-sine-noise``.
    feedback : str
        ``water`` or ``ground``.

    Returns
    -------
    str
        The Markdown table.
    """
    ideal = _runs(results, f"{scenario}-{feedback}")
    sensed = _runs(results, f"{scenario}-sensed-{feedback}")
    lines = [
        "| controller | "
        + " | ".join(h for _, h, _ in COMPARED)
        + " | estimation error RMS [m, m/s, deg] |",
        "|" + " --- |" * (len(COMPARED) + 2),
    ]
    for c in PAPER_CONTROLLERS:
        cells = [f"{ideal[c][k]:.{d}f} → {sensed[c][k]:.{d}f}" for k, _, d in COMPARED]
        cells.append(", ".join(f"{sensed[c][k]:.{d}f}" for k, d in ESTIMATION))
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _interval(values: list[float]) -> tuple[float, float]:
    """(mean, half-width of its 95 % Student-t interval), as tools/sensing_seeds.py."""
    n = len(values)
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    return mean, float(student_t.ppf(0.975, n - 1)) * std / math.sqrt(n)


def over_seeds(results: Path, case: str) -> str:
    """One sensed case over the committed noise seeds: mean ± 95 % half-width per metric.

    Parameters
    ----------
    results : Path
        The results folder, with ``sensed-seeds.json``.
    case : str
        ``paper-constant-sensed`` or ``paper-sine-noise-sensed``.

    Returns
    -------
    str
        The Markdown table.
    """
    data = json.loads((results / "sensed-seeds.json").read_text())["runs"][case]
    lines = [
        "| controller | " + " | ".join(h for _, h, _ in SEEDS) + " |",
        "|" + " --- |" * (len(SEEDS) + 1),
    ]
    for c in PAPER_CONTROLLERS:
        cells = []
        for key, _, digits in SEEDS:
            mean, half = _interval(data[c][key])
            cells.append(f"{mean:.{digits}f} ± {half:.{digits}f}")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


BLOCKS = {
    "sensing-ideal-vs-realistic": lambda context, scenario, feedback: ideal_vs_realistic(
        context.results, scenario, feedback
    ),
    "sensing-seeds": lambda context, case: over_seeds(context.results, case),
}
"""The generated blocks of the results pages (``tools/pages.py``)."""


def main(argv: list[str]) -> int:
    """Print every table from the committed data; the exit status."""
    results = Path(argv[0]) if argv else REPO / "docs" / "results"
    for scenario in ("paper-constant", "paper-sine-noise"):
        for feedback in ("water", "ground"):
            print(f"\n#### {scenario}, velocity feedback {feedback}: ideal → realistic\n")
            print(ideal_vs_realistic(results, scenario, feedback))
    for case in ("paper-constant-sensed", "paper-sine-noise-sensed"):
        print(f"\n#### {case}, over seeds\n")
        print(over_seeds(results, case))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
