"""A campaign's figures (matplotlib, Agg): box plots, energy against error, sampled axes.

- ``box_<metric>.png``: one box per controller in each condition (grid combination);
- ``pareto.png``: thruster energy (∫Σu² dt [N² s]) against the window's maximum error [m],
  every ok run a dot, each controller's Pareto front a line (both minimized);
- ``vs_<sampled key>.png``: maximum error [m] and force two-norm [N] (log scale) against each
  sampled key (its norm for a vector, e.g. the current's speed [m/s]), one row per condition,
  one line per controller: the envelope.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from odin_sim.runs.sweep.stats import MAIN_METRICS, column_values, groups, pareto_front

BOXED = (
    "metrics.max_error_m",
    "metrics.force_norm_N",
    "metrics.moment_norm_Nm",
    "metrics.chattering",
    "metrics.thruster_effort",
    "metrics.inside_region_fraction",
)
MAX_BOX_WIDTH_IN = 24.0
"""Widest box figure [in] (110 dpi): a large grid packs its boxes instead of growing without end."""
COLOURS = ("#4E79A7", "#F28E2B", "#E15759", "#76B7B2", "#59A14F", "#EDC948", "#B07AA1")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _safe(name: str) -> str:
    return name.removeprefix("metrics.").replace(".", "_").replace("/", "_")


def write_campaign_figures(
    folder: Path,
    table: pa.Table,
    controllers: Sequence[str],
    grid_keys: Sequence[str],
    sample_keys: Sequence[str],
    title: str,
) -> list[Path]:
    """Write every figure into ``folder`` (created); return their paths.

    Parameters
    ----------
    folder : Path
        The figures' folder.
    table : pyarrow.Table
        The campaign's rows (only status-ok runs are drawn).
    controllers : Sequence[str]
        The campaign's controllers, in order.
    grid_keys, sample_keys : Sequence[str]
        The grid's and the sampled keys.
    title : str
        The figures' title (the campaign).

    Returns
    -------
    list[Path]
        The box plots, ``pareto.png`` and one ``vs_<key>.png`` per sampled key (module
        docstring); [] for a table without runs.
    """
    if table.num_rows == 0 or "status" not in table.column_names:
        return []
    plt = _pyplot()
    folder.mkdir(parents=True, exist_ok=True)
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()], dtype=bool)
    colour = {c: COLOURS[i % len(COLOURS)] for i, c in enumerate(controllers)}
    written = []
    parts = groups(table, controllers, grid_keys)
    labels = list(
        dict.fromkeys(
            ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in cond.values()) or "all"
            for _, cond, _ in parts
        )
    )
    for metric in BOXED:
        width = min(MAX_BOX_WIDTH_IN, max(6.0, 1.2 * len(parts)))
        fig, ax = plt.subplots(figsize=(width, 4.0 if len(labels) <= 16 else 5.5))
        positions, data, colours = [], [], []
        for controller, condition, rows in parts:
            values = column_values(table, metric, rows, ok)
            label = (
                ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in condition.values())
                or "all"
            )
            c = labels.index(label)
            positions.append(c * (len(controllers) + 1) + controllers.index(controller))
            data.append(values if values.size else np.array([np.nan]))
            colours.append(colour[controller])
        boxes = ax.boxplot(data, positions=positions, widths=0.8, patch_artist=True)
        for patch, c in zip(boxes["boxes"], colours, strict=True):
            patch.set_facecolor(c)
        centres = [
            i * (len(controllers) + 1) + (len(controllers) - 1) / 2 for i in range(len(labels))
        ]
        crowded = len(labels) > 16  # e.g. 48 fault conditions: upright labels
        ax.set_xticks(
            centres, labels, rotation=90 if crowded else 20, ha="center" if crowded else "right",
            fontsize=6 if crowded else 8,
        )  # fmt: skip
        ax.set_ylabel(f"{metric.removeprefix('metrics.')} [{MAIN_METRICS[metric]}]")
        ax.set_title(title, fontsize=9)
        for controller in controllers:
            ax.plot([], [], "s", color=colour[controller], label=controller)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = folder / f"box_{_safe(metric)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    all_rows = np.arange(table.num_rows)
    for controller in controllers:
        rows = all_rows[np.array(table.column("controller").to_pylist()) == controller]
        e = _pairs(table, rows, ok, "metrics.max_error_m", "metrics.thruster_effort_sq")
        if e.size == 0:
            continue
        ax.scatter(e[:, 0], e[:, 1], s=8, alpha=0.5, color=colour[controller], label=controller)
        front = e[pareto_front(e[:, 0], e[:, 1])]
        ax.plot(front[:, 0], front[:, 1], "-", color=colour[controller], lw=1.5)
    ax.set_xlabel("max error over the window [m]")
    ax.set_ylabel("thruster energy ∫Σu² dt over the window [N² s]")
    ax.set_title(f"{title}: energy against error, Pareto fronts", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = folder / "pareto.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    conditions = list(dict.fromkeys(repr(cond) for _, cond, _ in parts))
    condition_rows = {c: [] for c in conditions}
    for _, cond, rows in parts:
        condition_rows[repr(cond)].extend(rows.tolist())
    names = {repr(cond): ", ".join(f"{k}={v}" for k, v in cond.items()) for _, cond, _ in parts}
    controller_of = table.column("controller").to_pylist()
    for key in sample_keys:
        values = table.column(key).to_pylist()
        x_all = np.array([np.nan if v is None else float(np.linalg.norm(v)) for v in values])
        metrics = ("metrics.max_error_m", "metrics.force_norm_N")
        fig, axes = plt.subplots(
            len(conditions), 2, figsize=(10.0, 3.2 * len(conditions)), squeeze=False
        )
        for ax_row, cond in zip(axes, conditions, strict=True):
            for ax, metric in zip(ax_row, metrics, strict=True):
                y_all = table.column(metric).to_pylist() if metric in table.column_names else []
                for controller in controllers:
                    sel = [
                        i
                        for i in condition_rows[cond]
                        if ok[i]
                        and y_all[i] is not None
                        and np.isfinite(x_all[i])
                        and controller_of[i] == controller
                    ]
                    if not sel:
                        continue
                    x, y = x_all[sel], np.array([y_all[i] for i in sel], dtype=float)
                    order = np.argsort(x)
                    ax.plot(
                        x[order],
                        y[order],
                        ".-",
                        ms=5,
                        lw=1.0,
                        alpha=0.8,
                        color=colour[controller],
                        label=controller,
                    )
                what = "norm" if isinstance(values[0], list) else "value"
                ax.set_xlabel(f"{key} ({what})")
                ax.set_ylabel(f"{metric.removeprefix('metrics.')} [{MAIN_METRICS[metric]}]")
                ax.set_title(names[cond] or "all runs", fontsize=8)
                ax.set_yscale("log")
        axes[0][0].legend(fontsize=7)
        fig.suptitle(f"{title}: against {key}", fontsize=9)
        fig.tight_layout()
        path = folder / f"vs_{_safe(key)}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def _pairs(table: pa.Table, rows: np.ndarray, ok: np.ndarray, a: str, b: str) -> np.ndarray:
    if a not in table.column_names or b not in table.column_names:
        return np.empty((0, 2))
    xa, xb = table.column(a).to_pylist(), table.column(b).to_pylist()
    pts = [(xa[i], xb[i]) for i in rows if ok[i] and xa[i] is not None and xb[i] is not None]
    return np.asarray(pts, dtype=float).reshape(-1, 2)
