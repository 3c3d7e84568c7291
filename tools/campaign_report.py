"""Campaign results: copy a finished campaign into docs/results and write its tables in Markdown.

    python tools/campaign_report.py OUT_DIR [OUT_DIR ...]

For each finished campaign folder (``odin-sim sweep ... --out OUT_DIR``) this writes
``docs/results/campaigns/<campaign>/``: ``runs.parquet``, ``summary.json``,
``campaign.json`` copied, ``figures/`` drawn again from the table, and ``summary.md``: per
scenario, velocity reading and controller, mean [95 % bootstrap CI of the mean] of the
paper's metrics over the window, and the paired verdicts: the share of matched runs (same
seed, draw and condition) in which each controller is lowest on a metric, with a 95 % Wilson
interval. A campaign over which thruster fails and when (``thruster-faults``) also gets
``faults.md`` and ``figures/faults_by_thruster.png`` (``tools/fault_campaign_report.py``).
``files`` and ``BLOCKS`` render ``summary.md`` and the results pages' campaign tables again from
the committed files (``tools/pages.py``), running nothing.
"""

from __future__ import annotations

import json
import math
import shutil
import sys
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq

from odin_sim.runs.config.campaign import load_campaign
from odin_sim.runs.sweep.figures import write_campaign_figures

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs" / "results" / "campaigns"
SHOWN = {
    "metrics.force_norm_N": ("force 2-norm", "N"),
    "metrics.moment_norm_Nm": ("moment 2-norm", "N m"),
    "metrics.max_error_m": ("max error", "m"),
    "metrics.max_excess_m": ("beyond r", "m"),
    "metrics.inside_region_fraction": ("inside", "-"),
    "metrics.chattering": ("chattering", "N/s"),
    "metrics.thruster_effort": ("effort", "N s"),
}
FAULT_AXES = {"faults.0.thruster", "faults.0.at_s", "thrusters.allocator"}
"""A campaign with these grid keys also gets ``faults.md`` (tools/fault_campaign_report.py)."""
LOWEST = (
    "metrics.force_norm_N",
    "metrics.moment_norm_Nm",
    "metrics.max_error_m",
    "metrics.chattering",
)


def _num(x: float | None) -> str:
    if x is None:
        return "n/a"
    if x == 0:
        return "0"
    digits = max(0, 2 - math.floor(math.log10(abs(x))))
    return f"{x:.{min(digits, 3)}f}"


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n [-]."""
    if n == 0:
        return (math.nan, math.nan)
    z, p = 1.959963984540054, k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


VOLATILE = ("status", "message", "wall_time_s", "load_time_s", "run_time_s", "metrics_time_s",
            "worker")  # fmt: skip
"""Columns that say how a run went, not which run it is."""


def matched_runs(table) -> dict[tuple, dict[str, dict]]:
    """The campaign's ok runs grouped by everything but the controller (same scenario, grid
    values, seed and draw): the paired comparisons.

    Parameters
    ----------
    table : pyarrow.Table
        A campaign's ``runs.parquet``.

    Returns
    -------
    dict[tuple, dict[str, dict]]
        The run's condition (its other columns' values) → controller → row.
    """
    matched: dict[tuple, dict[str, dict]] = defaultdict(dict)
    for r in table.to_pylist():
        if r["status"] != "ok":
            continue
        other = tuple(
            r[k] if not isinstance(r[k], list) else tuple(r[k])
            for k in table.column_names
            if k not in ("run", "index", "controller")
            and not k.startswith("metrics.")
            and k not in VOLATILE
        )
        matched[other][r["controller"]] = r
    return matched


def markdown(folder: Path) -> str:
    """A finished campaign's ``summary.md``: the groups' means and the paired verdicts.

    Parameters
    ----------
    folder : Path
        A campaign folder with ``summary.json``, ``campaign.json`` and ``runs.parquet``.

    Returns
    -------
    str
        The page's Markdown.
    """
    summary = json.loads((folder / "summary.json").read_text())
    info = json.loads((folder / "campaign.json").read_text())
    table = pq.read_table(folder / "runs.parquet")
    lines = [
        f"# {summary['campaign']}",
        "",
        info.get("description", ""),
        "",
        f"{info['runs']} runs, {info['failed']} failed; {summary['statistics']}.",
        "",
    ]
    lines += [
        "| controller | condition | runs | "
        + " | ".join(f"{name} [{unit}]" for name, unit in SHOWN.values())
        + " |",
        "| --- | --- | --- | " + " | ".join("---" for _ in SHOWN) + " |",
    ]
    for g in summary["groups"]:
        cells = []
        for m in SHOWN:
            s = g["metrics"].get(m) or {}
            cells.append(
                "n/a"
                if not s.get("count")
                else f"{_num(s['mean'])} [{_num(s['ci95'][0])}, {_num(s['ci95'][1])}]"
            )
        lines.append(
            f"| {g['controller']} | {g['label']} | {g['runs']} | " + " | ".join(cells) + " |"
        )
    lines += ["", "mean [95 % bootstrap CI of the mean] over the runs with status ok.", ""]

    rows = table.to_pylist()
    grid = [k for k in ("scenario", "velocity_feedback") if k in table.column_names]
    matched = matched_runs(table)
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    lines += [
        "Paired verdicts: share of matched runs in which the controller is the lowest "
        "[95 % Wilson interval].",
        "",
    ]
    lines += [
        "| condition | metric | " + " | ".join(controllers) + " |",
        "| --- | --- | " + " | ".join("---" for _ in controllers) + " |",
    ]
    conditions = sorted({tuple(next(iter(m.values()))[k] for k in grid) for m in matched.values()})
    for cond in conditions:
        groups = [
            m
            for m in matched.values()
            if len(m) == len(controllers) and tuple(next(iter(m.values()))[k] for k in grid) == cond
        ]
        for metric in LOWEST:
            wins = dict.fromkeys(controllers, 0)
            n = 0
            for m in groups:
                values = {c: m[c][metric] for c in controllers}
                if any(v is None for v in values.values()):
                    continue
                n += 1
                wins[min(values, key=values.get)] += 1
            cells = []
            for c in controllers:
                lo, hi = wilson(wins[c], n)
                cells.append(f"{wins[c] / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "n/a")
            label = ", ".join(str(v) for v in cond) or "all"
            lines.append(f"| {label} (n = {n}) | {SHOWN[metric][0]} | " + " | ".join(cells) + " |")
    lines.append("")
    wall = info.get("wall_time_s_this_session")
    lines.append(
        f"Wall time: {wall:.0f} s on {info.get('engine')} with "
        f"{info.get('workers', '?')} workers ({info.get('cpu_count')} CPUs)."
    )
    return "\n".join(lines) + "\n"


MEANS = (
    ("metrics.force_norm_N", "force 2-norm [N]"),
    ("metrics.moment_norm_Nm", "moment 2-norm [N m]"),
    ("metrics.max_error_m", "max error [m]"),
    ("metrics.max_excess_m", "beyond r [m]"),
    ("metrics.inside_region_fraction", "inside [-]"),
    ("metrics.settling_time_s", "settling [s]"),
    ("metrics.chattering", "chattering [N/s]"),
)
"""The columns of the paper-claims table of a campaign (``means`` block)."""
CASE_NAMES = {"paper-constant": "(a)", "paper-sine-noise": "(b)"}
"""The paper's two cases by the letters the pages give them."""


def _mean_cell(statistics: dict | None) -> str:
    s = statistics or {}
    if not s.get("count"):
        return "n/a"
    return f"{_num(s['mean'])} [{_num(s['ci95'][0])}, {_num(s['ci95'][1])}]"


def means_block(context, campaign: str) -> str:
    """A campaign's groups by case, velocity reading and controller: mean [95 % bootstrap CI]
    of the paper's metrics (``docs/results/campaigns/<campaign>/summary.json``)."""
    summary = json.loads((context.results / "campaigns" / campaign / "summary.json").read_text())
    groups = summary["groups"]
    conditions = list(dict.fromkeys(tuple(g["condition"].items()) for g in groups))
    controllers = list(dict.fromkeys(g["controller"] for g in groups))
    by_key = {(tuple(g["condition"].items()), g["controller"]): g for g in groups}
    lines = [
        "| case | velocity | controller | " + " | ".join(h for _, h in MEANS) + " |",
        "|" + " --- |" * (3 + len(MEANS)),
    ]
    for condition in conditions:
        values = dict(condition)
        case = CASE_NAMES.get(values.get("scenario", ""), values.get("scenario", ""))
        for controller in controllers:
            g = by_key[(condition, controller)]
            cells = [_mean_cell(g["metrics"].get(m)) for m, _ in MEANS]
            lines.append(
                f"| {case} | {values.get('velocity_feedback', '')} | {controller} | "
                + " | ".join(cells)
                + " |"
            )
    return "\n".join(lines)


def wall_times_block(context, *campaigns: str) -> str:
    """The campaigns' runs, failures and wall times (their ``campaign.json``)."""
    lines = ["| campaign | runs | failed | wall time | workers |", "|" + " --- |" * 5]
    for name in campaigns:
        info = json.loads((context.results / "campaigns" / name / "campaign.json").read_text())
        wall = info["wall_time_s_this_session"]
        lines.append(
            f"| `{name}` | {info['runs']} | {info['failed']} | {wall / 60:.1f} min ({wall:.0f} s) "
            f"| {info['workers']} ({info['engine']}, {info['cpu_count']} CPUs) |"
        )
    return "\n".join(lines)


BLOCKS = {"campaign-means": means_block, "campaign-wall-times": wall_times_block}
"""The generated blocks of the results pages (``tools/pages.py``)."""


def files(results: Path) -> dict[Path, str]:
    """Every committed campaign's ``summary.md``, from its data (``tools/pages.py``)."""
    return {
        folder / "summary.md": markdown(folder)
        for folder in sorted((results / "campaigns").iterdir())
        if (folder / "summary.json").is_file()
    }


def main(folders: list[str]) -> int:
    for name in folders:
        folder = Path(name)
        info = json.loads((folder / "campaign.json").read_text())
        target = DOCS / info["campaign"]
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir(parents=True)
        for file in ("runs.parquet", "summary.json", "campaign.json"):
            shutil.copy2(folder / file, target / file)
        # figures from the table with the current code (the same as the campaign's, or newer)
        campaign = load_campaign(info["campaign_file"], check_scenarios=False)
        write_campaign_figures(
            target / "figures",
            pq.read_table(folder / "runs.parquet"),
            list(campaign.controllers),
            campaign.grid_keys,
            campaign.sample_keys,
            campaign.name,
        )
        (target / "summary.md").write_text(markdown(folder))
        if FAULT_AXES <= set(campaign.grid_keys):  # which thruster fails and when
            from fault_campaign_report import write_fault_report  # tools/, beside this file

            print(write_fault_report(target))
        print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    status = main(sys.argv[1:])
    if status == 0:  # the results pages from the new data (tools/pages.py, beside this file)
        import pages

        status = pages.main([])
    sys.exit(status)
