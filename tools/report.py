"""The paper's two comparisons under both velocity readings: the data, and its pages' tables.

``python tools/report.py [DIR]`` runs ``odin-sim compare`` on ``paper-constant`` and
``paper-sine-noise`` with ``velocity_feedback`` = water and = ground (docs/formulation.md §7), keeps
each ``metrics.json`` and its figures in ``DIR/<scenario>-<feedback>/`` (default
``docs/results``; the recordings are left out, they are large and remade in seconds) and
prints their Markdown tables. It also runs the region controller with the printed Eq. 21
(λ_p = 1, docs/formulation.md §8 item 3 undone) in the same four cases, kept in
``DIR/<scenario>-<feedback>-lam_p1/``.

``BLOCKS`` renders the results pages' tables and figure links from that data
(``tools/pages.py``, which runs nothing): the four comparisons, the printed Eq. 21 and the
paper's claims, single runs beside the 50-seed campaign (README's one results table).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import pyarrow.parquet as pq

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


FIGURES = (
    ("paths_3d.png", "3-D paths"),
    ("error.png", "position error"),
    ("thrusters.png", "thruster forces"),
)
"""The figures ``compare --figures`` draws for a case, and their captions."""
REGION = "region_stsmc"
CAMPAIGN = "campaigns/paper-monte-carlo/runs.parquet"
"""The 50-seed campaign over the same four cases (``runs/campaigns/paper-monte-carlo.toml``)."""
CLAIMS = (  # (the paper's claim, the metric it is about, what the paper reports)
    ("least force", "force_norm_N", "1.23–1.30× below the others (Table 3)"),
    ("least moment", "moment_norm_Nm", "2.6× below the next (Table 3)"),
    ("smallest maximum error", "max_error_m", "0.02 m against 0.3–0.4 m (Fig. 5)"),
    ("fastest convergence", "settling_time_s", "5 s against 30 s and 180 s"),
    ("least chattering", "chattering", "the smoothest thrusts (Fig. 6)"),
)


def _case_runs(results: Path, folder: str) -> dict:
    return json.loads((results / folder / "metrics.json").read_text())["runs"]


def paper_block(context, case: str) -> str:
    """The comparison of one case, ``docs/results/<case>/metrics.json``: Markdown table."""
    runs = _case_runs(context.results, case)
    return markdown_table({name: runs[name] for name in PAPER_CONTROLLERS})


def printed_eq21_block(context) -> str:
    """The region controller with the printed Eq. 21 in the four cases: Markdown table."""
    rows = {}
    for scenario, feedback in CASES:
        runs = _case_runs(context.results, f"{scenario}-{feedback}-lam_p1")
        rows[f"region_stsmc (λ_p = 1), {scenario}, {feedback}"] = runs["region_stsmc"]
    return markdown_table(rows)


def figures_block(context, case: str) -> str:
    """The figure links of one case (3-D paths, error, thrusters), one per line."""
    return "\n".join(
        f"![{caption}]({context.link(f'{case}/figures/{name}')})" for name, caption in FIGURES
    )


def _lowest(values: dict[str, float | None]) -> tuple[bool, float]:
    """Whether the region controller is strictly the lowest, and best other / region [-].

    ``None`` (a time that never comes) counts as infinitely late.
    """
    v = {c: float("inf") if x is None else float(x) for c, x in values.items()}
    other = min(x for c, x in v.items() if c != REGION)
    ratio = other / v[REGION] if v[REGION] not in (0.0, float("inf")) else float("nan")
    return v[REGION] < other, ratio


def _verdict(wins: int, n: int) -> str:
    return "**yes**" if wins == n else "**no**" if wins == 0 else "**partly**"


def _range(values: list[float], digits: int) -> str:
    finite = [v for v in values if v == v and v not in (float("inf"), -float("inf"))]
    if not finite:
        return "n/a"
    low, high = min(finite), max(finite)
    return (
        f"{low:.{digits}f}"
        if f"{low:.{digits}f}" == f"{high:.{digits}f}"
        else (f"{low:.{digits}f}–{high:.{digits}f}")
    )


def claims_block(context) -> str:
    """The paper's claims: the four single runs beside the 50-seed campaign, from the data.

    A claim holds in a run when the region controller's figure is strictly the lowest of the
    four controllers (for the region: when it is inside its region the whole window). The
    campaign's runs are paired as ``tools/campaign_report.py`` pairs them: same scenario,
    reading, seed and draw.
    """
    from campaign_report import matched_runs  # tools/, beside this file

    single = [_case_runs(context.results, f"{s}-{f}") for s, f in CASES]
    table = pq.read_table(context.results / CAMPAIGN)
    seeds = [
        {c: {k.removeprefix("metrics."): v for k, v in g[c].items()} for c in PAPER_CONTROLLERS}
        for g in matched_runs(table).values()
        if set(PAPER_CONTROLLERS) <= set(g)
    ]
    lines = [
        "| the paper's claim for the region controller | paper | single runs, 4 cases "
        "| 50 seeds × 4 cases (`paper-monte-carlo`) |",
        "|" + " --- |" * 4,
    ]
    for claim, metric, paper in CLAIMS:
        cells = []
        for runs in (single, seeds):
            outcomes = [_lowest({c: r[c][metric] for c in PAPER_CONTROLLERS}) for r in runs]
            wins = sum(w for w, _ in outcomes)
            cells.append(
                f"{_verdict(wins, len(outcomes))}: lowest in {wins}/{len(outcomes)}; "
                f"best other ÷ region {_range([r for _, r in outcomes], 2)}"
            )
        lines.append(f"| {claim} | {paper} | " + " | ".join(cells) + " |")
    cells = []
    for runs in (single, seeds):
        fractions = [r[REGION]["inside_region_fraction"] for r in runs]
        always = sum(f == 1.0 for f in fractions)
        cells.append(
            f"{_verdict(always, len(fractions))}: inside the whole window in "
            f"{always}/{len(fractions)}; inside fraction {_range(fractions, 2)}"
        )
    lines.append(
        "| stays inside its region | the error stays within r = 0.2 m | " + " | ".join(cells) + " |"
    )
    return "\n".join(lines)


BLOCKS = {
    "paper-table": paper_block,
    "paper-printed-eq21": printed_eq21_block,
    "paper-figures": figures_block,
    "claims": claims_block,
}
"""The generated blocks of the results pages (``tools/pages.py``)."""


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
    status = main()
    if status == 0:  # the results pages from the new data (tools/pages.py, beside this file)
        import pages

        status = pages.main([])
    raise SystemExit(status)
