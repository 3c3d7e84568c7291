"""The survey mission's results: the survey comparison, its figure and tables.

``python tools/survey_report.py [DIR] [--jobs N]`` runs ``odin-sim compare survey --figures``
(the four controllers over the whole 4760 s mission), keeps ``metrics.json`` and
``figures/survey.png`` in ``DIR`` (default ``docs/results/missions/survey``; the recordings
and the other three figures are left out) and prints the Markdown tables. ``--tables``
prints them from an existing ``DIR/metrics.json`` without running anything; ``BLOCKS`` renders
them into the results pages (``tools/pages.py``).

The folder is two levels under ``docs/results`` on purpose: ``tests/results/test_paper_results.py``
reruns every ``docs/results/*/metrics.json`` (paper-length runs), and
``tests/results/test_survey_results.py`` reruns this one (4760 s per controller, streamed: about
20 s of CPU and 350 MB each).
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from odin_sim.runs import cli

DEFAULT_DIR = Path("docs/results/missions/survey")
KILO = ("energy_J", "energy_per_km_J", "energy_per_path_km_J", "effort_sq_per_km_N2s")
"""Survey figures printed in thousands (kJ, kJ/km, kN² s/km)."""


def _f(value: object, digits: int) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def summary_table(runs: Mapping[str, Mapping]) -> str:
    """One row per controller: the survey section's whole-mission figures."""
    header = (
        "| controller | cross-track RMS [m] | cross-track max [m] | per-leg RMS, min–max [m] "
        "| along-track RMS [m] | turn error max [m] | distance travelled [m] "
        "| energy [kJ] | energy per km travelled [kJ/km] | energy per km of path [kJ/km] "
        "| mean power [W] | ∫ΣT² dt per km [kN² s/km] |"
    )
    lines = [header, "|" + " --- |" * 12]
    for name, metrics in runs.items():
        s = metrics["survey"]
        per_leg = [v for v in s["per_leg"]["cross_track_rms_m"] if v is not None]
        spread = f"{min(per_leg):.4f}–{max(per_leg):.4f}" if per_leg else "n/a"
        kilo = {k: None if s[k] is None else s[k] / 1000.0 for k in KILO}
        lines.append(
            f"| {name} | {_f(s['cross_track_rms_m'], 4)} | {_f(s['cross_track_max_m'], 4)} "
            f"| {spread} | {_f(s['along_track_rms_m'], 3)} | {_f(s['turn_error_max_m'], 3)} "
            f"| {_f(s['distance_m'], 0)} | {_f(kilo['energy_J'], 1)} "
            f"| {_f(kilo['energy_per_km_J'], 1)} | {_f(kilo['energy_per_path_km_J'], 1)} "
            f"| {_f(s['mean_power_W'], 1)} | {_f(kilo['effort_sq_per_km_N2s'], 0)} |"
        )
    return "\n".join(lines)


def per_leg_table(runs: Mapping[str, Mapping], key: str, digits: int, scale: float = 1.0) -> str:
    """Legs as rows, controllers as columns: one per-leg figure of the survey section."""
    names = list(runs)
    lines = ["| leg | " + " | ".join(names) + " |", "|" + " --- |" * (len(names) + 1)]
    legs = len(next(iter(runs.values()))["survey"]["per_leg"][key])
    for i in range(legs):
        cells = []
        for name in names:
            value = runs[name]["survey"]["per_leg"][key][i]
            cells.append(_f(None if value is None else scale * value, digits))
        lines.append(f"| {i + 1} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def thrust_check() -> str:
    """Can the vehicle hold the legs' speed against the tide? Drag along each leg direction
    against the largest force the thrusters give along it (the shipped scenario's numbers)."""
    from odin_sim.hydro.model import build_model
    from odin_sim.runs.config.scenario import load_scenario

    scenario = load_scenario("survey")
    path, current, hydro = scenario.path, scenario.current, scenario.hydro
    vehicle = build_model(hydro, scenario.thrusters, scenario.timestep_s)
    B, limit = vehicle.configuration_matrix, vehicle.max_thrust
    lines = [
        "| leg direction | t [s] | V_c [m/s] | water-relative speed [m/s] | drag [N] "
        "| thrust available along the leg [N] |",
        "|" + " --- |" * 6,
    ]
    d_lin, d_quad = hydro.damping_linear[0], hydro.damping_quadratic[0]
    for sign, name in ((1.0, "along the heading (1, 3, …)"), (-1.0, "against it (2, 4, …)")):
        direction = np.zeros(3)
        direction[:2] = sign * path.along
        # the largest force along ``direction`` with no other wrench component: each thruster
        # at its limit with the sign of its component along it (exact for ODIN's symmetric
        # ring, checked by the residual)
        u = limit * np.sign(direction @ B[:3])
        wrench = B @ u
        assert np.allclose(wrench[:3] - (direction @ wrench[:3]) * direction, 0, atol=1e-9)
        assert np.allclose(wrench[3:], 0, atol=1e-9)
        for t in (0.0, scenario.duration_s):
            v_c = current.at(np.array([t]))[0][0]
            v_r = path.speed_mps * direction - v_c
            speed = float(np.linalg.norm(v_r))
            drag = (d_lin + d_quad * speed) * speed  # isotropic: along v_r
            lines.append(
                f"| {name} | {t:g} | {np.linalg.norm(v_c):.3f} | {speed:.3f} | {drag:.1f} "
                f"| {direction @ wrench[:3]:.1f} |"
            )
    return "\n".join(lines)


SURVEY = "missions/survey/metrics.json"


def _survey_runs(context) -> dict:
    return json.loads((context.results / SURVEY).read_text())["runs"]


def per_leg_block(context, key: str, digits: str, scale: str = "1") -> str:
    """One per-leg figure of the committed survey, legs as rows (``per_leg_table``)."""
    return per_leg_table(_survey_runs(context), key, int(digits), float(scale))


BLOCKS = {
    "survey-summary": lambda context: summary_table(_survey_runs(context)),
    "survey-per-leg": per_leg_block,
    "survey-thrust-check": lambda context: thrust_check(),
}
"""The generated blocks of the results pages (``tools/pages.py``); the thrust check is a
closed form of the shipped scenario, and runs no simulation."""


def print_tables(metrics_file: Path) -> None:
    data = json.loads(metrics_file.read_text())
    runs = data["runs"]
    meta = data["meta"]
    print(f"\n#### {data['scenario']}: {meta['duration_s']:g} s, velocity feedback "
          f"{meta['velocity_feedback']} (from {metrics_file})\n")  # fmt: skip
    print(summary_table(runs))
    print("\n#### RMS cross-track error per leg [m]\n")
    print(per_leg_table(runs, "cross_track_rms_m", 4))
    print("\n#### Mean cross-track error per leg [m] (+: left of the direction of travel)\n")
    print(per_leg_table(runs, "cross_track_mean_m", 4))
    print("\n#### RMS along-track error per leg [m] (the desired point's lead or lag)\n")
    print(per_leg_table(runs, "along_track_rms_m", 3))
    print("\n#### Energy per km travelled, per leg [kJ/km]\n")
    print(per_leg_table(runs, "energy_per_km_J", 1, 1e-3))
    print("\n#### Drag on the legs against the thrust available (closed form, isotropic drag)\n")
    print(thrust_check())
    print("\n#### Wall time per controller [s]\n")
    print(", ".join(f"{n} {c['wall_time_s']:.1f}" for n, c in meta["controllers"].items()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", nargs="?", type=Path, default=DEFAULT_DIR)
    parser.add_argument("--jobs", default="2", help="runs at a time (about 350 MB each)")
    parser.add_argument("--tables", action="store_true", help="print from DIR/metrics.json")
    args = parser.parse_args(argv)
    target: Path = args.dir
    if not args.tables:
        with tempfile.TemporaryDirectory() as scratch:
            out = Path(scratch) / "out"
            argv_compare = ["compare", "survey", "--figures", "--jobs", args.jobs, "--out",
                            str(out), "--quiet"]  # fmt: skip
            status = cli.main(argv_compare)
            if status != 0:
                return status
            shutil.rmtree(target, ignore_errors=True)
            (target / "figures").mkdir(parents=True)
            shutil.copy2(out / "metrics.json", target / "metrics.json")
            shutil.copy2(out / "figures" / "survey.png", target / "figures" / "survey.png")
    print_tables(target / "metrics.json")
    return 0


if __name__ == "__main__":
    status = main()
    if status == 0:  # the results pages from the new data (tools/pages.py, beside this file)
        import pages

        status = pages.main([])
    raise SystemExit(status)
