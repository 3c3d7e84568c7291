"""Regenerate README's results: the paper's two comparisons under both velocity readings.

``python tools/report.py [DIR]`` runs ``odin-sim compare`` on ``paper-constant`` and
``paper-sine-noise`` with ``velocity_feedback`` = water and = ground (docs/formulation.md §7), keeps
each ``metrics.json`` and its figures in ``DIR/<scenario>-<feedback>/`` (default
``docs/results``; the recordings are left out, they are large and remade in seconds) and
prints the Markdown tables README quotes. It also runs the region controller with the printed
Eq. 21 (λ_p = 1, docs/formulation.md §8 item 3 undone) in the same four cases, kept in
``DIR/<scenario>-<feedback>-lam_p1/``.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.runs import cli
from odin_sim.runs.metrics.run_metrics import PAPER_TABLE

CASES = (
    ("paper-constant", "water"),
    ("paper-constant", "ground"),
    ("paper-sine-noise", "water"),
    ("paper-sine-noise", "ground"),
)


PRINTED_EQ21 = "controllers.region_stsmc.lam_p=1"
"""The printed Eq. 21 keeps −Δη in the position rows: λ_p = 1."""


def _fmt(value: object, digits: int) -> str:
    return "never" if value is None else f"{value:.{digits}f}"


def markdown_table(metrics_by_controller: dict) -> str:
    """One row per controller: the paper's Table 3 quantities and ours, over the window.

    The paper's maximum errors (0.3/0.4/0.02 m) are read from per-axis plots, so they stand
    beside ``max_axis_error_m``; ``max_error_m`` is the 3-D norm.
    """
    header = (
        "| controller | force 2-norm [N] (paper) | moment 2-norm [N m] (paper) | force RMS [N] "
        "| max error [m] | max axis error [m] (paper) | beyond region [m] | settling [s] "
        "| chattering [N/s] | effort [N s] | inside [-] |"
    )
    lines = [header, "|" + " --- |" * 11]
    for name, m in metrics_by_controller.items():
        paper = PAPER_TABLE[name.split(" ")[0]]
        lines.append(
            f"| {name} | {m['force_norm_N']:.1f} ({paper['force_norm_N']:.1f}) "
            f"| {m['moment_norm_Nm']:.2f} ({paper['moment_norm_Nm']:.2f}) "
            f"| {m['force_rms_N']:.2f} | {m['max_error_m']:.3f} "
            f"| {m['max_axis_error_m']:.3f} ({paper['max_error_m']:.2f}) "
            f"| {m['max_excess_m']:.3f} | {_fmt(m['settling_time_s'], 1)} "
            f"| {m['chattering']:.0f} | {m['thruster_effort']:.0f} "
            f"| {m['inside_region_fraction']:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the four comparisons and print their tables; returns the exit status."""
    args = sys.argv[1:] if argv is None else argv
    root = Path(args[0]) if args else Path("docs/results")
    for scenario, feedback in CASES:
        target = root / f"{scenario}-{feedback}"
        with tempfile.TemporaryDirectory() as scratch:
            out = Path(scratch) / "out"
            status = cli.main(
                ["compare", scenario, "--set", f"velocity_feedback={feedback}", "--out",
                 str(out), "--figures", "--quiet"]
            )  # fmt: skip
            if status != 0:
                return status
            shutil.rmtree(target, ignore_errors=True)
            (target / "figures").mkdir(parents=True)
            shutil.copy2(out / "metrics.json", target / "metrics.json")
            for png in (out / "figures").glob("*.png"):
                shutil.copy2(png, target / "figures" / png.name)
        runs = json.loads((target / "metrics.json").read_text())["runs"]
        print(f"\n#### {scenario}, velocity feedback: {feedback}\n")
        print(markdown_table({name: runs[name] for name in PAPER_CONTROLLERS}))
    printed = {}
    for scenario, feedback in CASES:
        target = root / f"{scenario}-{feedback}-lam_p1"
        target.mkdir(parents=True, exist_ok=True)
        status = cli.main(
            ["run", scenario, "-c", "region_stsmc", "--set", f"velocity_feedback={feedback}",
             "--set", PRINTED_EQ21, "--out", str(target), "--quiet"]
        )  # fmt: skip
        if status != 0:
            return status
        (target / "region_stsmc.rrd").unlink()
        metrics = json.loads((target / "metrics.json").read_text())["runs"]["region_stsmc"]
        printed[f"region_stsmc (λ_p = 1), {scenario}, {feedback}"] = metrics
    print("\n#### region_stsmc with the printed Eq. 21 (λ_p = 1)\n")
    print(markdown_table(printed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
