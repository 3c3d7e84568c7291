"""One campaign run on a worker: load its scenario, run the controller, hand back a row.

:func:`run_task` is the only function a Dask worker executes. It takes the controller by
name (whatever ``odin_sim.runs.loop.closed_loop.run_streaming`` accepts) and returns a flat dict:
the run's key columns, every metric of ``compute_metrics`` flattened under ``metrics.`` (the
window's figures at top level, ``metrics.whole_run.*`` for the whole run; the
``perturbation`` section is the top level again and is left out), ``status`` (``ok``,
``unstable``, ``error``), ``message``, and the worker-side times. The run is streamed
(``run_streaming``): its metrics are computed chunk by chunk as it goes, so a worker holds
one chunk's signals (30 s of them), whatever the run's duration, and no signal leaves it.
``metrics_time_s`` is then only what is left after the run (merging the accumulators' results
is inside ``run_time_s``).
"""

from __future__ import annotations

import time
from collections.abc import Mapping

from odin_sim.runs.config.campaign import Task
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.errors import SimulationUnstableError
from odin_sim.runs.loop.closed_loop import run_streaming

VOLATILE_COLUMNS = (
    "wall_time_s",
    "load_time_s",
    "run_time_s",
    "metrics_time_s",
    "worker",
)
"""Columns that depend on the machine and the moment, not on the run (excluded from equality)."""


def flatten_metrics(metrics: Mapping[str, object], prefix: str = "metrics") -> dict[str, object]:
    """``compute_metrics``' dict as ``metrics.<key>`` / ``metrics.<section>.<key>`` columns.

    Parameters
    ----------
    metrics : Mapping[str, object]
        A run's metrics (nested sections; the top-level ``perturbation`` is skipped: the
        same figures as the top level).
    prefix : str
        The column prefix.

    Returns
    -------
    dict[str, object]
        Column to value (lists of floats for arrays), in the metrics' units.
    """
    flat: dict[str, object] = {}
    for key, value in metrics.items():
        if prefix == "metrics" and key == "perturbation":
            continue  # the same figures as the top level
        name = f"{prefix}.{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_metrics(value, name))
        elif isinstance(value, list | tuple):
            flat[name] = [None if v is None else float(v) for v in value]
        else:
            flat[name] = value
    return flat


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "client"


def run_task(task: Task) -> dict[str, object]:
    """Run one task and return its row; a failing run is a row too (status and message).

    Parameters
    ----------
    task : Task
        The run: scenario, controller, overrides, key columns.

    Returns
    -------
    dict[str, object]
        ``run``, ``index``, the key columns, the ``metrics.*`` columns, ``status`` ("ok",
        "unstable", "error"), ``message``, the times [s] and the ``worker``.
    """
    row: dict[str, object] = {"run": task.key, "index": task.index, **task.columns}
    times = {"load_time_s": 0.0, "run_time_s": 0.0, "metrics_time_s": 0.0}
    start = time.perf_counter()
    status, message = "ok", ""
    try:
        scenario = load_scenario(task.scenario, list(task.overrides))
        times["load_time_s"] = time.perf_counter() - start
        result = run_streaming(scenario, task.controller)  # bounded memory, metrics included
        times["run_time_s"] = time.perf_counter() - start - times["load_time_s"]
        metrics = result.metrics
        times["metrics_time_s"] = (
            time.perf_counter() - start - times["load_time_s"] - times["run_time_s"]
        )
        row.update(flatten_metrics(metrics))
    except SimulationUnstableError as exc:
        status, message = "unstable", str(exc)
    except Exception as exc:  # a run's failure is recorded; the campaign goes on
        status, message = "error", f"{type(exc).__name__}: {exc}".splitlines()[0]
    row.update(status=status, message=message, wall_time_s=time.perf_counter() - start)
    row.update(times, worker=_worker_name())
    return row


def failed_row(task: Task, message: str) -> dict[str, object]:
    """The row of a task that never returned (its worker died too often, or it was lost).

    Parameters
    ----------
    task : Task
        The run.
    message : str
        Why (its first line is kept).

    Returns
    -------
    dict[str, object]
        The key columns, status "error", the message, no times.
    """
    return {
        "run": task.key,
        "index": task.index,
        **task.columns,
        "status": "error",
        "message": message.splitlines()[0] if message else "the task failed",
        "wall_time_s": None,
        "worker": None,
    }
