"""A tuning's result files, built from its Optuna study and moved into place together.

- ``trials.parquet``: one row per trial: ``trial``, ``state`` (COMPLETE, FAIL), ``message``,
  ``wall_time_s`` [s, the batch's wall time shared], ``gain.<name>``, ``seed=<s>.<metric>``
  (the per-seed metrics), ``objective.<metric>`` (aggregated over the seeds),
  ``constraint.<metric>`` (aggregated violation, <= 0 met [the metric's unit]), ``feasible``,
  ``pareto`` (on the front: ``study.best_trials``, feasible trials only when constrained);
- ``pareto.csv``: the front's rows (gains and objectives), sorted by the first objective;
- ``best.toml``: the chosen trial's gains as scenario overrides (``--overrides FILE``). Rule:
  among the front's trials, the one best in the tuning's ``choose`` objective (ties: the
  lowest trial number); the rule, the scores and the seeds are written as comments;
- ``figures/pareto.png``: the first two objectives of every complete trial (infeasible ones
  hollow), the front as a line, the chosen trial, and the controller's default (Table 2)
  gains on the same seeds for reference.

Files go to a staging folder of ``common.atomic`` and are moved into ``DIR`` together.
"""

from __future__ import annotations

import contextlib
import csv
import io
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from odin_sim.common.atomic import commit_staging, make_staging, write_text
from odin_sim.runs.config.toml import toml_value
from odin_sim.runs.config.tuning import Tuning

UNITS = {"_m": "m", "_N": "N", "_Nm": "N m", "_Ns": "N s", "_Nms": "N m s", "_s": "s"}


def unit(metric: str) -> str:
    """The unit of a metric of metrics.json, from its name's suffix.

    Parameters
    ----------
    metric : str
        A metric's name, e.g. ``force_rms_N``.

    Returns
    -------
    str
        ``"m"``, ``"N"``, ``"N m"``, ``"N s"``, ``"N m s"``, ``"s"``, ``"N^2 s"``, ``"N/s"``;
        ``"-"`` for a dimensionless one.
    """
    for suffix, u in UNITS.items():
        if metric.endswith(suffix):
            return u
    return {"thruster_effort": "N s", "thruster_effort_sq": "N^2 s", "chattering": "N/s"}.get(
        metric, "-"
    )


def trial_rows(tuning: Tuning, study: Any) -> list[dict[str, object]]:
    """The rows of ``trials.parquet`` (finished trials, by number).

    Parameters
    ----------
    tuning : Tuning
        The tuning (its gains, objectives, constraints).
    study : Any
        The ``optuna.Study``.

    Returns
    -------
    list[dict[str, object]]
        Per complete or failed trial: its number, state, message, wall time [s], gains,
        per-seed metrics, objectives and constraint values (in the metrics' units),
        ``feasible`` and ``pareto``.
    """
    from optuna.trial import TrialState

    front = {t.number for t in study.best_trials} if _complete(study) else set()
    rows = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL)):
        row: dict[str, object] = {
            "trial": t.number,
            "state": t.state.name,
            "message": t.user_attrs.get("message", ""),
            "wall_time_s": t.user_attrs.get("wall_time_s"),
        }
        for g in tuning.gains:
            row[f"gain.{g.name}"] = float(t.params[g.name])
        for seed, metrics in t.user_attrs.get("per_seed", {}).items():
            for name, value in metrics.items():
                row[f"seed={seed}.{name}"] = value
        for i, name in enumerate(tuning.objectives):
            row[f"objective.{name}"] = t.values[i] if t.values is not None else None
        for b in tuning.constraints:
            row[f"constraint.{b.metric}"] = t.constraints.get(b.metric) if t.values else None
        row["feasible"] = t.values is not None and all(v <= 0 for v in t.constraints.values())
        row["pareto"] = t.number in front
        rows.append(row)
    return rows


def _complete(study: Any) -> bool:
    from optuna.trial import TrialState

    return bool(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def choose(tuning: Tuning, rows: Sequence[Mapping[str, object]]) -> Mapping[str, object] | None:
    """The chosen trial's row: on the front, best in ``tuning.choose``; lowest number on ties.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    rows : Sequence[Mapping[str, object]]
        :func:`trial_rows`.

    Returns
    -------
    Mapping[str, object] or None
        The row, or None when the front is empty.
    """
    front = [r for r in rows if r["pareto"]]
    if not front:
        return None
    sign = 1.0 if tuning.objectives[tuning.choose] == "minimize" else -1.0
    return min(front, key=lambda r: (sign * float(r[f"objective.{tuning.choose}"]), r["trial"]))


def why_no_choice(tuning: Tuning, rows: Sequence[Mapping[str, object]]) -> str | None:
    """One line on why no trial was chosen (so ``best.toml`` is not written), else None.

    Either no trial completed, or no complete trial met every constraint: then each
    constraint with the best value any complete trial reached (aggregated over the seeds as
    the tuning says, in the metric's unit) and the trial that reached it.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    rows : Sequence[Mapping[str, object]]
        :func:`trial_rows`.

    Returns
    -------
    str or None
        The line, or None when a trial is chosen.
    """
    if choose(tuning, rows) is not None:
        return None
    complete = [r for r in rows if r["state"] == "COMPLETE"]
    if not complete:
        failed = [r for r in rows if r["state"] == "FAIL"]
        first = f"; the first: {failed[0]['message']}" if failed and failed[0]["message"] else ""
        return f"no trial completed ({len(failed)} failed{first})"
    how = "mean" if tuning.aggregate == "mean" else "worst"
    parts = []
    for b in tuning.constraints:
        best = min(complete, key=lambda r: (float(r[f"constraint.{b.metric}"]), r["trial"]))
        violation = float(best[f"constraint.{b.metric}"])
        reached = b.value + violation if b.op == "le" else b.value - violation
        met = "met by some trials" if violation <= 0 else "never met"
        sign = "<=" if b.op == "le" else ">="
        parts.append(
            f"{b.metric} {sign} {b.value:g} {unit(b.metric)} {met}, best {reached:.6g} "
            f"{unit(b.metric)} ({how} over the seeds, trial {best['trial']})"
        )
    together = " together" if len(tuning.constraints) > 1 else ""
    return f"no trial of {len(complete)} met the constraints{together}: " + "; ".join(parts)


def best_toml(tuning: Tuning, best: Mapping[str, object], reference: Mapping | None) -> str:
    """``best.toml``: the chosen trial's gains as overrides, its figures as comments.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    best : Mapping[str, object]
        The chosen trial's row.
    reference : Mapping or None
        The default gains' trial (its ``values``: the objectives), if it was run.

    Returns
    -------
    str
        TOML text: ``"controllers.<name>.<gain>" = value`` lines after the comments.
    """
    how = "mean" if tuning.aggregate == "mean" else "worst"
    lines = [
        f"# odin-sim tune {tuning.name}: trial {best['trial']} ({tuning.controller} on "
        f"{tuning.scenario}, seeds {', '.join(map(str, tuning.seeds))})",
        f"# Rule: among the non-dominated{' feasible' if tuning.constraints else ''} trials, "
        f"the {'least' if tuning.objectives[tuning.choose] == 'minimize' else 'largest'} "
        f"{tuning.choose} ({how} over the seeds).",
    ]
    for name in tuning.objectives:
        lines.append(f"# {name} = {float(best[f'objective.{name}']):.6g} {unit(name)} ({how})")
    if reference is not None and reference.get("values"):
        for name, v in zip(tuning.objectives, reference["values"], strict=True):
            lines.append(f"# default gains: {name} = {v:.6g} {unit(name)} ({how})")
    lines.append(
        f"# The tuning's other overrides (not repeated here): {list(tuning.base_overrides())}"
    )
    for g in tuning.gains:
        key = g.override_key(tuning.controller_name)
        lines.append(f'"{key}" = {toml_value(float(best[f"gain.{g.name}"]))}')
    return "\n".join(lines) + "\n"


def pareto_csv(tuning: Tuning, rows: Sequence[Mapping[str, object]]) -> str:
    """``pareto.csv``: the front's trials, by the first objective.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    rows : Sequence[Mapping[str, object]]
        :func:`trial_rows`.

    Returns
    -------
    str
        CSV text: trial, gains, objectives, constraints.
    """
    first = f"objective.{next(iter(tuning.objectives))}"
    front = sorted((r for r in rows if r["pareto"]), key=lambda r: float(r[first]))
    names = ["trial", *(f"gain.{g.name}" for g in tuning.gains)]
    names += [f"objective.{n}" for n in tuning.objectives]
    names += [f"constraint.{b.metric}" for b in tuning.constraints]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    for r in front:
        writer.writerow([r.get(n) for n in names])
    return buf.getvalue()


def pareto_figure(
    path: Path,
    tuning: Tuning,
    rows: Sequence[Mapping[str, object]],
    best: Mapping[str, object] | None,
    reference: Mapping | None,
) -> None:
    """``figures/pareto.png``: the trials' objectives, the front, the chosen and the default.

    Parameters
    ----------
    path : Path
        The PNG to write (110 dpi).
    tuning : Tuning
        The tuning.
    rows : Sequence[Mapping[str, object]]
        :func:`trial_rows`.
    best : Mapping[str, object] or None
        The chosen row, if any.
    reference : Mapping or None
        The default gains' trial, if it was run.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(tuning.objectives)
    ok = [r for r in rows if r["state"] == "COMPLETE"]
    fig, ax = plt.subplots(figsize=(6.4, 4.6))

    def xy(r: Mapping[str, object]) -> tuple[float, float]:
        if len(names) == 1:
            return float(r["trial"]), float(r[f"objective.{names[0]}"])
        return float(r[f"objective.{names[0]}"]), float(r[f"objective.{names[1]}"])

    for feasible, style in (
        (True, {"c": "#4E79A7"}),
        (False, {"facecolors": "none", "edgecolors": "#4E79A7"}),
    ):
        pts = [xy(r) for r in ok if bool(r["feasible"]) is feasible]
        if pts:
            ax.scatter(
                *zip(*pts, strict=True),
                s=18,
                label="trials" + ("" if feasible else " (infeasible)"),
                **style,
            )
    front = sorted(xy(r) for r in ok if r["pareto"])
    if front:
        ax.plot(*zip(*front, strict=True), "-", c="#E15759", lw=1.5, label="front")
    if best is not None:
        ax.scatter(
            *xy(best),
            marker="*",
            s=160,
            c="#F28E2B",
            zorder=5,
            label=f"best.toml (trial {best['trial']})",
        )
    if reference is not None and reference.get("values"):
        v = reference["values"]
        ref = (-1.0, v[0]) if len(names) == 1 else (v[0], v[1])
        ax.scatter(*ref, marker="D", s=60, c="k", zorder=5, label="default (Table 2) gains")
    label = lambda n: f"{n} [{unit(n)}] ({tuning.objectives[n]})"  # noqa: E731
    ax.set_xlabel("trial [-]" if len(names) == 1 else label(names[0]))
    ax.set_ylabel(label(names[-1] if len(names) == 1 else names[1]))
    ax.set_title(
        f"{tuning.name}: {tuning.controller}, {len(rows)} trials × {len(tuning.seeds)} seeds"
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_outputs(tuning: Tuning, study: Any, out: Path, reference: Mapping | None) -> list[Path]:
    """Write the four result files through a staging folder; return the paths written.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    study : Any
        The ``optuna.Study``.
    out : Path
        The output folder.
    reference : Mapping or None
        The default gains' trial, if it was run.

    Returns
    -------
    list[Path]
        ``trials.parquet``, ``pareto.csv``, ``figures/pareto.png`` and, when a trial is
        chosen, ``best.toml``, in ``out``.
    """
    rows = trial_rows(tuning, study)
    best = choose(tuning, rows)
    staging = make_staging(out)
    try:
        (staging / "figures").mkdir()
        pq.write_table(pa.Table.from_pylist(rows), staging / "trials.parquet")
        write_text(staging / "pareto.csv", pareto_csv(tuning, rows), durable=False)
        names = ["trials.parquet", "pareto.csv", "figures/pareto.png"]
        if best is not None:
            write_text(staging / "best.toml", best_toml(tuning, best, reference), durable=False)
            names.append("best.toml")
        pareto_figure(staging / "figures" / "pareto.png", tuning, rows, best, reference)
        (out / "figures").mkdir(exist_ok=True)
        return commit_staging(staging, out, names)
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(staging)
