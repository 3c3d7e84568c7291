"""``--record worst=N,best=N``: rerun a campaign's extreme runs and write their recordings.

Per controller, the runs with status ok are ranked by the window's maximum position error
[m]; the N largest ("worst") and N smallest ("best") are rerun in this process, exactly as
the campaign ran them (same scenario, overrides and seed), and written as
``DIR/recordings/<controller>-<worst|best>-<run index>.rrd`` by ``odin-sim run``'s recording
path (``runs.comparison``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import pyarrow as pa

from odin_sim.runs.comparison import execute_run, recording_info
from odin_sim.runs.config.campaign import Campaign
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.errors import UserError

RANK_BY = "metrics.max_error_m"


def parse_record(text: str | None) -> dict[str, int]:
    """``worst=N,best=N`` (either part optional) as {"worst": N, "best": N}.

    Parameters
    ----------
    text : str or None
        ``--record``'s value (None: not given).

    Returns
    -------
    dict[str, int]
        The counts given ({} for None).

    Raises
    ------
    UserError
        Another form.
    """
    if text is None:
        return {}
    if not re.fullmatch(r"(worst|best)=\d+(,(worst|best)=\d+)?", text.strip()):
        raise UserError(f"--record {text!r}: expected worst=N,best=N (N an integer >= 0)")
    pairs = dict(part.split("=") for part in text.strip().split(","))
    return {k: int(v) for k, v in pairs.items()}


def selected(
    table: pa.Table, controllers: tuple[str, ...], counts: Mapping[str, int]
) -> dict[int, str]:
    """Run index -> "worst" or "best", per controller by ``RANK_BY``.

    Parameters
    ----------
    table : pyarrow.Table
        The campaign's rows (those with status ok and a value are ranked).
    controllers : tuple[str, ...]
        The campaign's controllers.
    counts : Mapping[str, int]
        How many ``worst`` and ``best`` runs per controller.

    Returns
    -------
    dict[int, str]
        The chosen runs (a run both best and worst is "best").
    """
    if RANK_BY not in table.column_names:
        return {}
    rows = table.select(["index", "controller", "status", RANK_BY]).to_pylist()
    chosen: dict[int, str] = {}
    for controller in controllers:
        ranked = sorted(
            (
                r
                for r in rows
                if r["controller"] == controller and r["status"] == "ok" and r[RANK_BY] is not None
            ),
            key=lambda r: (r[RANK_BY], r["index"]),
        )
        for r in ranked[: counts.get("best", 0)]:
            chosen[r["index"]] = "best"
        for r in ranked[::-1][: counts.get("worst", 0)]:
            chosen.setdefault(r["index"], "worst")
    return chosen


def record_runs(
    campaign: Campaign, table: pa.Table, folder: Path, counts: Mapping[str, int]
) -> list[Path]:
    """Rerun the selected runs and write their recordings; return the paths.

    Parameters
    ----------
    campaign : Campaign
        The campaign (its tasks are rebuilt).
    table : pyarrow.Table
        Its rows.
    folder : Path
        Where the ``<controller>-<worst|best>-<index>.rrd`` files go.
    counts : Mapping[str, int]
        :func:`parse_record`'s counts.

    Returns
    -------
    list[Path]
        The recordings written.
    """
    from odin_sim.runs.outputs.recording import write_run_recording

    chosen = selected(table, campaign.controllers, counts)
    written = []
    if chosen:
        folder.mkdir(parents=True, exist_ok=True)
    for task in campaign.tasks():
        if task.index not in chosen:
            continue
        scenario = load_scenario(task.scenario, list(task.overrides))
        path = folder / f"{task.controller}-{chosen[task.index]}-{task.index}.rrd"
        outcome = execute_run(scenario, task.controller, path.with_name(f".{path.name}.spool"))
        write_run_recording(path, outcome.recorded, recording_info(scenario, outcome))
        outcome.recorded.remove()
        written.append(path)
    return written
