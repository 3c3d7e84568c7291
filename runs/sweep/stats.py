"""Statistics of a campaign's table: per controller and condition, with bootstrap intervals.

A *condition* is one combination of the grid's values (sampled values and seeds are the
variation inside it). For each (controller, condition) and each main metric, over the runs
that finished with status ``ok`` and a non-null value: count, mean, standard deviation
(ddof = 1), median, and a 95 % percentile-bootstrap confidence interval of the mean
(``RESAMPLES`` resamples from a generator seeded with the campaign seed, so the summary is
reproducible). Also the Pareto front of two metrics (both minimized), for the figures.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pyarrow as pa

MAIN_METRICS: dict[str, str] = {
    "metrics.max_error_m": "m",
    "metrics.max_excess_m": "m",
    "metrics.force_norm_N": "N",
    "metrics.moment_norm_Nm": "N m",
    "metrics.force_rms_N": "N",
    "metrics.chattering": "N/s",
    "metrics.thruster_effort": "N s",
    "metrics.thruster_effort_sq": "N^2 s",
    "metrics.inside_region_fraction": "-",
    "metrics.settling_time_s": "s",
    "metrics.recovery_time_s": "s",
    "metrics.whole_run.force_norm_N": "N",
    "metrics.whole_run.max_error_m": "m",
}
"""Summarized metrics (column name: unit); window figures unless ``whole_run``."""

SURVEY_METRICS: dict[str, str] = {
    "metrics.survey.cross_track_rms_m": "m",
    "metrics.survey.cross_track_max_m": "m",
    "metrics.survey.energy_per_km_J": "J/km",
    "metrics.survey.distance_m": "m",
    "metrics.survey.mission_time_s": "s",
}
"""Summarized too when the table has them (a campaign over a survey scenario,
``runs.metrics.survey``): cross-track error over the legs, energy per km flown."""


def summarized_metrics(table: pa.Table) -> dict[str, str]:
    """The metrics a summary holds (column name: unit): the main ones, and the survey's when
    the runs flew a survey.

    Parameters
    ----------
    table : pyarrow.Table
        The campaign's table.

    Returns
    -------
    dict[str, str]
        :data:`MAIN_METRICS`, then the :data:`SURVEY_METRICS` columns the table has.
    """
    present = {k: u for k, u in SURVEY_METRICS.items() if k in table.column_names}
    return {**MAIN_METRICS, **present}


PRINTED = (
    "metrics.max_error_m",
    "metrics.force_norm_N",
    "metrics.moment_norm_Nm",
    "metrics.chattering",
    "metrics.thruster_effort",
    "metrics.inside_region_fraction",
)
RESAMPLES = 2000
CONFIDENCE = 0.95


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean of ``values`` (same unit).

    Parameters
    ----------
    values : numpy.ndarray
        (n,) finite values, n >= 1.
    rng : numpy.random.Generator
        Draws the :data:`RESAMPLES` resamples.

    Returns
    -------
    tuple[float, float]
        The 2.5 % and 97.5 % percentiles of the resampled means (the value twice for n = 1).
    """
    if values.size == 1:
        return float(values[0]), float(values[0])
    means = rng.choice(values, size=(RESAMPLES, values.size), replace=True).mean(axis=1)
    tail = 100 * (1 - CONFIDENCE) / 2
    low, high = np.percentile(means, [tail, 100 - tail])
    return float(low), float(high)


def describe(values: np.ndarray, rng: np.random.Generator) -> dict[str, object]:
    """Count, mean, standard deviation, median and 95 % CI of the mean (None when empty).

    Parameters
    ----------
    values : numpy.ndarray
        (n,) finite values, in the metric's unit.
    rng : numpy.random.Generator
        For the bootstrap.

    Returns
    -------
    dict[str, object]
        ``count``, ``mean``, ``std`` (ddof = 1; None for n < 2), ``median``, ``ci95``
        ([low, high]), in the values' unit.
    """
    if values.size == 0:
        return {"count": 0, "mean": None, "std": None, "median": None, "ci95": None}
    std = float(np.std(values, ddof=1)) if values.size > 1 else None
    return {
        "count": int(values.size),
        "mean": float(np.mean(values)),
        "std": std,
        "median": float(np.median(values)),
        "ci95": list(bootstrap_ci(values, rng)),
    }


def condition_label(condition: Mapping[str, object]) -> str:
    """``key=value, ...`` of a grid combination ("all runs" without a grid).

    Parameters
    ----------
    condition : Mapping[str, object]
        Grid key to value.

    Returns
    -------
    str
        The label (floats as ``%g``).
    """
    if not condition:
        return "all runs"
    return ", ".join(f"{k}={_short(v)}" for k, v in condition.items())


def _short(value: object) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return str(value)


def groups(
    table: pa.Table, controllers: Sequence[str], grid_keys: Sequence[str]
) -> list[tuple[str, dict[str, object], np.ndarray]]:
    """(controller, condition, row indices) in campaign order.

    Parameters
    ----------
    table : pyarrow.Table
        The campaign's table (``controller`` and the grid's columns are read).
    controllers : Sequence[str]
        The campaign's controllers, in order.
    grid_keys : Sequence[str]
        The grid's keys.

    Returns
    -------
    list[tuple[str, dict[str, object], numpy.ndarray]]
        One per (controller, condition), by controller then first row.
    """
    columns = {k: table.column(k).to_pylist() for k in ("controller", *grid_keys)}
    found: dict[tuple, list[int]] = {}
    conditions: dict[tuple, dict[str, object]] = {}
    for i in range(table.num_rows):
        condition = {k: columns[k][i] for k in grid_keys}
        ident = (columns["controller"][i], repr(condition))
        found.setdefault(ident, []).append(i)
        conditions[ident] = condition
    order = {c: n for n, c in enumerate(controllers)}
    keys = sorted(found, key=lambda k: (order.get(k[0], len(order)), min(found[k])))
    return [(k[0], conditions[k], np.array(found[k])) for k in keys]


def column_values(table: pa.Table, name: str, rows: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """The finite values of a numeric column on ``rows`` whose status is ok.

    Parameters
    ----------
    table : pyarrow.Table
        The campaign's table.
    name : str
        A column (absent: no values).
    rows : numpy.ndarray
        Row indices.
    ok : numpy.ndarray
        (num_rows,) bool: the status is ok.

    Returns
    -------
    numpy.ndarray
        The values, float, in the column's unit (nulls and non-finite dropped).
    """
    if name not in table.column_names:
        return np.empty(0)
    data = table.column(name).to_pylist()
    values = [data[i] for i in rows if ok[i] and data[i] is not None]
    array = np.asarray(values, dtype=float)
    return array[np.isfinite(array)]


def summarize(
    table: pa.Table, controllers: Sequence[str], grid_keys: Sequence[str], seed: int
) -> dict[str, object]:
    """The campaign summary (``summary.json``).

    Parameters
    ----------
    table : pyarrow.Table
        The campaign's table.
    controllers : Sequence[str]
        The campaign's controllers, in order.
    grid_keys : Sequence[str]
        The grid's keys.
    seed : int
        The campaign seed: the bootstrap's generator is seeded from (seed, 2).

    Returns
    -------
    dict[str, object]
        ``units``, ``statistics`` (how they are computed), ``runs``, ``failed`` and
        ``groups``: per (controller, condition) :func:`describe` of each metric.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2,)))
    status = table.column("status").to_pylist() if table.num_rows else []
    ok = np.array([s == "ok" for s in status], dtype=bool)
    metrics = summarized_metrics(table)
    out = []
    for controller, condition, rows in groups(table, controllers, grid_keys):
        out.append(
            {
                "controller": controller,
                "condition": condition,
                "label": condition_label(condition),
                "runs": int(rows.size),
                "failed": int(rows.size - ok[rows].sum()),
                "metrics": {m: describe(column_values(table, m, rows, ok), rng) for m in metrics},
            }
        )
    return {
        "units": metrics,
        "statistics": f"over runs with status ok: count, mean, std (ddof=1), median, ci95 = "
        f"{100 * CONFIDENCE:g} % percentile bootstrap of the mean ({RESAMPLES} resamples)",
        "runs": table.num_rows,
        "failed": int(table.num_rows - ok.sum()),
        "groups": out,
    }


def _cell(stats: Mapping[str, object]) -> str:
    if not stats.get("count"):
        return "n/a"
    lo, hi = stats["ci95"]  # type: ignore[misc]
    return f"{_num(stats['mean'])} [{_num(lo)}, {_num(hi)}]"  # type: ignore[arg-type]


def _num(x: float) -> str:
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    digits = max(0, 2 - math.floor(math.log10(abs(x))))
    return f"{x:.{min(digits, 4)}f}"


def summary_table(summary: Mapping[str, object]) -> str:
    """The summary as a text table: mean [95 % CI] of the printed metrics.

    Parameters
    ----------
    summary : Mapping[str, object]
        :func:`summarize`'s result.

    Returns
    -------
    str
        Aligned columns, each metric's unit in its header, and a closing note.
    """
    units = summary["units"]
    headers = ["controller", "condition", "runs", "failed"] + [
        f"{m.removeprefix('metrics.')} [{units[m]}]"
        for m in PRINTED  # type: ignore[index]
    ]
    rows = [
        [g["controller"], g["label"], str(g["runs"]), str(g["failed"])]
        + [_cell(g["metrics"][m]) for m in PRINTED]
        for g in summary["groups"]  # type: ignore[attr-defined]
    ]
    widths = [max(len(r[i]) for r in [headers, *rows]) for i in range(len(headers))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    lines.append("mean [95 % bootstrap CI of the mean] over the runs with status ok")
    return "\n".join(lines)


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats in both x and y (both minimized), by x.

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) the two metrics, each in its unit.

    Returns
    -------
    numpy.ndarray
        int indices of the front, in increasing x.
    """
    order = np.lexsort((y, x))
    front, best_y = [], math.inf
    for i in order:
        if y[i] < best_y:
            front.append(i)
            best_y = y[i]
    return np.array(front, dtype=int)
