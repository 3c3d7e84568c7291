"""The "Thruster faults" results: two fault scenarios, four controllers, two allocators.

``python tools/fault_report.py [DIR] [--tables-only]`` runs ``odin-sim compare`` on
``paper-constant-fault`` and ``station-keeping-stuck`` with ``thrusters.allocator`` =
``pseudo_inverse`` (blind) and = ``box_qp`` (fault-tolerant), keeps each ``metrics.json`` in
``DIR/<scenario>-<allocator>/`` (default ``docs/results/faults``), draws the region
controller's thrusts through the fault (``DIR/region_thrusts.png``) and prints the Markdown
tables: the comparison, and each single fault's rank and attainable-wrench margin
(``hydro.thruster_faults.single_fault_capability``). ``--tables-only`` prints the tables from
the kept files and runs nothing; ``BLOCKS`` renders them into the results pages
(``tools/pages.py``).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.hydro.simulator import Simulator
from odin_sim.hydro.thruster_faults import single_fault_capability
from odin_sim.runs import cli
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run

SCENARIOS = ("paper-constant-fault", "station-keeping-stuck")
ALLOCATORS = {"pseudo_inverse": "blind", "box_qp": "fault-tolerant"}
FIGURE_WINDOW_S = (145.0, 170.0)


def _fmt(value: object, digits: int) -> str:
    return "never" if value is None else f"{value:.{digits}f}"


def comparison_table(results: dict[tuple[str, str], dict]) -> str:
    """One row per controller and allocator (window figures; recovery from the fault)."""
    lines = [
        "| controller | allocator | max error [m] | inside [-] | force 2-norm [N] "
        "| force RMS [N] | effort [N s] | deviation by the fault [mm] | recovery [s] "
        "| unattainable [-] |",
        "|" + " --- |" * 10,
    ]
    for controller in PAPER_CONTROLLERS:
        for allocator, label in ALLOCATORS.items():
            m = results[(allocator, controller)]
            lines.append(
                f"| {controller} | {label} | {m['max_error_m']:.3f} "
                f"| {m['inside_region_fraction']:.2f} | {m['force_norm_N']:.1f} "
                f"| {m['force_rms_N']:.2f} | {m['thruster_effort']:.0f} "
                f"| {1e3 * m['fault_deviation_max_m']:.3f} | {_fmt(m['fault_recovery_time_s'], 1)} "
                f"| {m['unattainable_fraction']:.4f} |"
            )
    return "\n".join(lines)


def capability_table() -> str:
    """Rank and margins of B with each thruster removed (limit: the MJCF's 50 N)."""
    vehicle = Simulator().vehicle
    B, limit = vehicle.configuration_matrix, vehicle.max_thrust
    lines = [
        "| removed thruster | rank | force margin [N] (min over ±x, ±y, ±z) "
        "| moment margin [N m] (min over ±roll, ±pitch, ±yaw) | max F_x, F_y, F_z [N] "
        "| max M_x, M_y, M_z [N m] |",
        "|" + " --- |" * 6,
    ]
    for removed in (None, *range(8)):
        c = single_fault_capability(B, limit, removed)
        margins = c["margins"].min(axis=1)
        lines.append(
            f"| {'none' if removed is None else removed + 1} | {c['rank']} "
            f"| {c['force_margin_N']:.1f} | {c['moment_margin_Nm']:.2f} "
            f"| {', '.join(f'{x:.1f}' for x in margins[:3])} "
            f"| {', '.join(f'{x:.2f}' for x in margins[3:])} |"
        )
    return "\n".join(lines)


def thrust_figure(path: Path) -> None:
    """The region controller's eight realized thrusts around the fault, blind vs fault-tolerant."""
    figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, sharey=True)
    for axis, (allocator, label) in zip(axes, ALLOCATORS.items(), strict=True):
        scenario = load_scenario("paper-constant-fault", [f"thrusters.allocator={allocator}"])
        s = run(scenario, "region_stsmc").signals
        rows = (s.time_s >= FIGURE_WINDOW_S[0]) & (s.time_s <= FIGURE_WINDOW_S[1])
        for k in range(8):
            axis.plot(s.time_s[rows], s.thrust[rows, k], lw=1.0, label=f"thruster {k + 1}")
        fault = scenario.faults.faults[0]
        axis.axvline(fault.at_s, color="k", ls="--", lw=0.8)
        axis.axvline(fault.known_at_s, color="k", ls=":", lw=0.8)
        axis.set_title(f"region_stsmc, {label} allocator ({allocator})", fontsize=10)
        axis.set_ylabel("thrust [N]")
        axis.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=7, loc="upper left")
    axes[-1].set_xlabel("time [s] (dashed: thruster 1 dies; dotted: the allocator knows)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def comparison_block(context, scenario: str) -> str:
    """One fault scenario's comparison from ``docs/results/faults/<scenario>-<allocator>/``."""
    results = {}
    for allocator in ALLOCATORS:
        path = context.results / "faults" / f"{scenario}-{allocator}" / "metrics.json"
        runs = json.loads(path.read_text())["runs"]
        for controller in PAPER_CONTROLLERS:
            results[(allocator, controller)] = runs[controller]
    return comparison_table(results)


BLOCKS = {
    "fault-comparison": comparison_block,
    "fault-capability": lambda context: capability_table(),
}
"""The generated blocks of the results pages (``tools/pages.py``); the capability table is
computed from the vehicle's configuration matrix, which is cheap and runs no simulation."""


def main(argv: list[str] | None = None) -> int:
    """Run the eight comparisons, write the figure and print the tables; the exit status."""
    args = sys.argv[1:] if argv is None else argv
    tables_only = "--tables-only" in args  # print from the kept metrics.json, run nothing
    args = [a for a in args if a != "--tables-only"]
    root = Path(args[0]) if args else Path("docs/results/faults")
    root.mkdir(parents=True, exist_ok=True)
    for scenario in SCENARIOS:
        results = {}
        for allocator in ALLOCATORS:
            target = root / f"{scenario}-{allocator}"
            with tempfile.TemporaryDirectory() as scratch:
                out = Path(scratch) / "out"
                status = 0 if tables_only else cli.main(
                    ["compare", scenario, "--set", f"thrusters.allocator={allocator}", "--out",
                     str(out), "--quiet"]
                )  # fmt: skip
                if status != 0:
                    return status
                if not tables_only:
                    shutil.rmtree(target, ignore_errors=True)
                    target.mkdir(parents=True)
                    shutil.copy2(out / "metrics.json", target / "metrics.json")
            runs = json.loads((target / "metrics.json").read_text())["runs"]
            for controller in PAPER_CONTROLLERS:
                m = dict(runs[controller])
                results[(allocator, controller)] = m
        print(f"\n#### {scenario}\n")
        print(comparison_table(results))
    print("\n#### single faults: rank and attainable-wrench margin\n")
    print(capability_table())
    if not tables_only:
        thrust_figure(root / "region_thrusts.png")
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=4, suppress=True)
    status = main()
    if status == 0:  # the results pages from the new data (tools/pages.py, beside this file)
        import pages

        status = pages.main([])
    raise SystemExit(status)
