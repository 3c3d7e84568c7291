"""The fault campaign's tables and figure: per controller × allocator × dead thruster × onset.

    python tools/fault_campaign_report.py [FOLDER]

``FOLDER`` (default ``docs/results/campaigns/thruster-faults``) is a finished campaign whose
grid varies ``faults.0.thruster``, ``faults.0.at_s`` and ``thrusters.allocator``
(``runs/campaigns/thruster-faults.toml``). Runs the same scenario without the fault (eight
runs) into ``FOLDER/fault-free.json``, writes ``FOLDER/faults.md`` (every controller,
allocator and thruster, the three onsets side by side; then the paired verdicts and the
fault-free baseline) and ``FOLDER/figures/faults_by_thruster.png``, and prints the tables.
``tools/campaign_report.py`` calls it for a campaign with these axes; ``tools/pages.py``
renders ``faults.md`` and the results page's tables again from the committed files (``BLOCKS``,
``files``), running nothing.

Figures are over the perturbation window (100–200 s) unless marked "whole run"; the
deviation and recovery are over the 30 s after the fault (``runs/metrics/faults.py``).
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import pyarrow.parquet as pq

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "docs" / "results" / "campaigns" / "thruster-faults"
THRUSTER, ONSET, ALLOCATOR = "faults.0.thruster", "faults.0.at_s", "thrusters.allocator"
ALLOCATORS = {"pseudo_inverse": "blind", "box_qp": "fault-tolerant"}
REGION = "region_stsmc"
COLUMNS = {  # column: (header, unit, scale, digits)
    "metrics.max_error_m": ("max error", "m", 1.0, 3),
    "metrics.inside_region_fraction": ("inside", "-", 1.0, 3),
    "metrics.force_norm_N": ("force 2-norm", "N", 1.0, 1),
    "metrics.thruster_effort_sq": ("energy ∫Σu²dt", "N² s", 1.0, 0),
    "metrics.whole_run.force_norm_N": ("force 2-norm, whole run", "N", 1.0, 0),
    "metrics.fault_deviation_max_m": ("deviation by the fault", "mm", 1e3, 2),
    "metrics.fault_recovery_time_s": ("recovery", "s", 1.0, 1),
}
ENERGY = ("metrics.force_norm_N", "metrics.thruster_effort_sq", "metrics.whole_run.force_norm_N")


def _fmt(value: float | None, scale: float, digits: int) -> str:
    return "never" if value is None else f"{scale * value:.{digits}f}"


def load_rows(folder: Path) -> list[dict]:
    rows = pq.read_table(folder / "runs.parquet").to_pylist()
    bad = [r["run"] for r in rows if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"{folder}: {len(bad)} runs did not finish ok (first: {bad[0]})")
    return rows


def axes(rows: list[dict]) -> tuple[list[str], list[int], list[float]]:
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    return controllers, sorted({r[THRUSTER] for r in rows}), sorted({r[ONSET] for r in rows})


def by_key(rows: list[dict]) -> dict[tuple, dict]:
    """(controller, allocator, thruster, onset) → row."""
    return {(r["controller"], r[ALLOCATOR], r[THRUSTER], r[ONSET]): r for r in rows}


def header(lead: list[str], columns: list[str]) -> list[str]:
    """A Markdown table's two header lines: ``lead`` headings, then the columns with units."""
    names = lead + [f"{COLUMNS[c][0]} [{COLUMNS[c][1]}]" if c in COLUMNS else c for c in columns]
    return ["| " + " | ".join(names) + " |", "|" + " --- |" * len(names)]


def full_table(rows: list[dict]) -> str:
    """Every controller × allocator × thruster; each cell the onsets' values, "a / b / c"."""
    controllers, thrusters, onsets = axes(rows)
    table = by_key(rows)
    when = " / ".join(f"{t:g}" for t in onsets)
    lines = [f"Each cell: the values with the fault at {when} s.", ""]
    lines += header(["controller", "allocator", "thruster"], list(COLUMNS))
    for controller in controllers:
        for allocator, label in ALLOCATORS.items():
            for k in thrusters:
                cells = [
                    " / ".join(
                        _fmt(table[(controller, allocator, k, t)][c], scale, digits) for t in onsets
                    )
                    for c, (_, _, scale, digits) in COLUMNS.items()
                ]
                lines.append(f"| {controller} | {label} | {k} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def verdicts(rows: list[dict]) -> dict[tuple[str, float], dict[str, object]]:
    """Per (allocator, onset), over the eight thrusters, for each energy column: in how many
    the region controller spends the least, and the smallest ratio next best / region."""
    controllers, thrusters, onsets = axes(rows)
    table = by_key(rows)
    out: dict[tuple[str, float], dict[str, object]] = {}
    for allocator in ALLOCATORS:
        for t in onsets:
            entry: dict[str, object] = {}
            for column in ENERGY:
                wins, ratios = 0, []
                for k in thrusters:
                    values = {c: table[(c, allocator, k, t)][column] for c in controllers}
                    others = min(v for c, v in values.items() if c != REGION)
                    wins += values[REGION] < others
                    ratios.append(others / values[REGION])
                entry[column] = (wins, len(thrusters), min(ratios), max(ratios))
            out[(allocator, t)] = entry
    return out


def verdict_table(rows: list[dict]) -> str:
    lines = header(
        ["allocator", "fault at [s]"],
        [f"{COLUMNS[c][0]}: region lowest [of 8]; next best / region" for c in ENERGY],
    )
    for (allocator, t), entry in verdicts(rows).items():
        cells = []
        for column in ENERGY:
            wins, n, low, high = entry[column]  # type: ignore[misc]
            cells.append(f"{wins}/{n}; {low:.2f}–{high:.2f}")
        lines.append(f"| {ALLOCATORS[allocator]} | {t:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def readme_table(rows: list[dict]) -> str:
    """Per controller × allocator, over every thruster and onset: the range of each figure."""
    controllers, _, _ = axes(rows)
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(r["controller"], r[ALLOCATOR])].append(r)
    lines = header(["controller", "allocator"], list(COLUMNS))
    for controller in controllers:
        for allocator, label in ALLOCATORS.items():
            cells = []
            for column, (_, _, scale, digits) in COLUMNS.items():
                values = [r[column] for r in groups[(controller, allocator)]]
                finite = [v for v in values if v is not None]
                never = len(values) - len(finite)
                cell = (
                    f"{_fmt(min(finite), scale, digits)}–{_fmt(max(finite), scale, digits)}"
                    if finite
                    else ""
                )
                if never:
                    cell += f" ({never} never)" if finite else "never"
                cells.append(cell)
            lines.append(f"| {controller} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fault_free(rows: list[dict], scenario_name: str) -> dict[tuple[str, str], dict]:
    """The campaign's scenario without its fault, per controller and allocator: the window's
    figures, and what the deviation and recovery metrics give at each onset when nothing
    fails (a baseline that moves, e.g. while the path speeds up, shows there too).

    Parameters
    ----------
    rows : list[dict]
        The campaign's rows (for its controllers and onsets).
    scenario_name : str
        The campaign's scenario, run with ``faults=[]``.

    Returns
    -------
    dict[tuple[str, str], dict]
        (controller, allocator) → flattened metrics, with ``("deviation", t)`` [m] and
        ``("recovery", t)`` [s] for each onset t [s].
    """
    from dataclasses import replace

    from odin_sim.runs.config.scenario import load_scenario
    from odin_sim.runs.loop.closed_loop import run
    from odin_sim.runs.metrics.faults import fault_metrics
    from odin_sim.runs.metrics.run_metrics import compute_metrics
    from odin_sim.runs.sweep.task import flatten_metrics

    controllers, _, onsets = axes(rows)
    out = {}
    for allocator in ALLOCATORS:
        scenario = load_scenario(scenario_name, ["faults=[]", f"thrusters.allocator={allocator}"])
        for controller in controllers:
            signals = run(scenario, controller).signals
            entry = flatten_metrics(compute_metrics(signals, scenario.metrics))
            for t in onsets:
                at = fault_metrics(replace(signals, fault_onset_s=t))
                entry[("deviation", t)] = at["fault_deviation_max_m"]
                entry[("recovery", t)] = at["fault_recovery_time_s"]
            out[(controller, allocator)] = entry
    return out


FAULT_FREE = "fault-free.json"
"""The fault-free baseline beside a fault campaign's table (run by :func:`write_fault_report`)."""


def save_fault_free(reference: dict[tuple[str, str], dict], path: Path) -> None:
    """Write :func:`fault_free`'s result as JSON: controller → allocator → metrics, with the
    deviation [m] and recovery [s] from each onset under ``"from_onset_s"``."""
    out: dict[str, dict[str, dict]] = defaultdict(dict)
    for (controller, allocator), entry in reference.items():
        metrics = {k: v for k, v in entry.items() if isinstance(k, str)}
        onsets = sorted({t for k in entry if isinstance(k, tuple) for t in [k[1]]})
        metrics["from_onset_s"] = {
            f"{t:g}": {"deviation_m": entry[("deviation", t)], "recovery_s": entry[("recovery", t)]}
            for t in onsets
        }
        out[controller][allocator] = metrics
    path.write_text(json.dumps(out, indent=1) + "\n")


def load_fault_free(path: Path) -> dict[tuple[str, str], dict]:
    """:func:`fault_free`'s result from the file :func:`save_fault_free` wrote."""
    out = {}
    for controller, by_allocator in json.loads(path.read_text()).items():
        for allocator, metrics in by_allocator.items():
            entry = {k: v for k, v in metrics.items() if k != "from_onset_s"}
            for t, at in metrics["from_onset_s"].items():
                entry[("deviation", float(t))] = at["deviation_m"]
                entry[("recovery", float(t))] = at["recovery_s"]
            out[(controller, allocator)] = entry
    return out


def fault_free_table(rows: list[dict], reference: dict[tuple[str, str], dict]) -> str:
    controllers, _, onsets = axes(rows)
    when = " / ".join(f"{t:g}" for t in onsets)
    shown = [c for c in COLUMNS if "fault_" not in c]
    extra = [f"deviation from t = {when} s [mm]", "recovery [s]"]
    lines = header(["controller", "allocator"], shown + extra)
    for controller in controllers:
        for allocator, label in ALLOCATORS.items():
            m = reference[(controller, allocator)]
            cells = [_fmt(m[c], COLUMNS[c][2], COLUMNS[c][3]) for c in shown]
            cells.append(" / ".join(_fmt(m[("deviation", t)], 1e3, 2) for t in onsets))
            cells.append(" / ".join(_fmt(m[("recovery", t)], 1.0, 1) for t in onsets))
            lines.append(f"| {controller} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(rows: list[dict], path: Path) -> None:
    """Window force 2-norm and deviation by the fault against the dead thruster."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    controllers, thrusters, onsets = axes(rows)
    table = by_key(rows)
    colours = ("#4E79A7", "#F28E2B", "#E15759", "#59A14F")
    shown = (("metrics.force_norm_N", "force 2-norm over the window [N]", 1.0),
             ("metrics.fault_deviation_max_m", "deviation by the fault [mm]", 1e3))  # fmt: skip
    fig, grid = plt.subplots(
        len(shown), len(onsets), figsize=(4.0 * len(onsets), 3.3 * len(shown)), squeeze=False
    )
    for row, (column, label, scale) in enumerate(shown):
        for col, t in enumerate(onsets):
            ax = grid[row][col]
            for i, controller in enumerate(controllers):
                for allocator, style in (("pseudo_inverse", "o--"), ("box_qp", "s-")):
                    y = [scale * table[(controller, allocator, k, t)][column] for k in thrusters]
                    ax.plot(thrusters, [max(v, 1e-4) for v in y], style, color=colours[i % 4],
                            ms=4, lw=1.0, mfc="none" if allocator == "box_qp" else colours[i % 4],
                            label=f"{controller}, {ALLOCATORS[allocator]}")  # fmt: skip
            ax.set_yscale("log")
            ax.set_xticks(thrusters)
            ax.set_xlabel("dead thruster (1–4 ring, 5–8 vertical)")
            ax.set_title(f"fault at {t:g} s", fontsize=9)
            if col == 0:
                ax.set_ylabel(label)
    handles, labels = grid[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7)
    fig.suptitle("paper case (a), one thruster dead, known 0.5 s later", fontsize=9)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def faults_page(folder: Path) -> str:
    """``faults.md`` from the committed campaign and its fault-free baseline.

    Parameters
    ----------
    folder : Path
        The campaign folder, with ``runs.parquet`` and ``fault-free.json``.

    Returns
    -------
    str
        The page's Markdown.
    """
    rows = load_rows(folder)
    reference = fault_free_table(rows, load_fault_free(folder / FAULT_FREE))
    text = "\n\n".join(
        [
            f"# {folder.name}: per controller, allocator and dead thruster",
            "Window figures over 100–200 s; the whole run's force 2-norm over 0–270 s; deviation "
            "and recovery over the 30 s after the fault (`runs/metrics/faults.py`).",
            full_table(rows),
            "## Does the region controller spend the least?",
            verdict_table(rows),
            "## Without the fault",
            "The same scenario with `faults=[]` (run by `tools/fault_campaign_report.py`), and "
            "what the deviation and recovery metrics give from each onset when nothing fails.",
            reference,
        ]
    )
    return text + "\n"


def write_fault_report(folder: Path) -> str:
    """Run the fault-free baseline, write it, ``faults.md`` and the figure into ``folder``;
    return the results page's Markdown tables."""
    rows = load_rows(folder)
    figure(rows, folder / "figures" / "faults_by_thruster.png")
    (scenario,) = json.loads((folder / "campaign.json").read_text())["scenario_sha256"]
    save_fault_free(fault_free(rows, scenario), folder / FAULT_FREE)
    (folder / "faults.md").write_text(faults_page(folder))
    reference = fault_free_table(rows, load_fault_free(folder / FAULT_FREE))
    return "\n\n".join([readme_table(rows), verdict_table(rows), reference])


def _campaign(context, name: str) -> Path:
    return context.results / "campaigns" / name


def ranges_block(context, name: str) -> str:
    """Per controller and allocator, the range of each figure over the campaign's faults."""
    return readme_table(load_rows(_campaign(context, name)))


def verdicts_block(context, name: str) -> str:
    """Per allocator and onset, how often the region controller spends the least."""
    return verdict_table(load_rows(_campaign(context, name)))


def fault_free_block(context, name: str) -> str:
    """The campaign's scenario without the fault (its ``fault-free.json``)."""
    folder = _campaign(context, name)
    return fault_free_table(load_rows(folder), load_fault_free(folder / FAULT_FREE))


BLOCKS = {
    "fault-campaign-ranges": ranges_block,
    "fault-campaign-verdicts": verdicts_block,
    "fault-campaign-fault-free": fault_free_block,
}
"""The generated blocks of the results pages (``tools/pages.py``)."""


def files(results: Path) -> dict[Path, str]:
    """``faults.md`` of every committed fault campaign, from its data (``tools/pages.py``)."""
    return {
        folder / "faults.md": faults_page(folder)
        for folder in sorted((results / "campaigns").iterdir())
        if (folder / FAULT_FREE).is_file()
    }


def main(argv: list[str]) -> int:
    folder = Path(argv[0]) if argv else DEFAULT
    print(write_fault_report(folder))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
