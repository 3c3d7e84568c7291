"""The campaign engine: a campaign's runs as Dask tasks, rows streamed to disk as they finish.

:func:`run_campaign` takes a connected ``distributed.Client`` (a ``LocalCluster`` on this
machine or any Dask cluster: the same code path) and submits one task per missing run, each
calling :func:`odin_sim.runs.sweep.task.run_task`. At most ``window`` tasks are in flight
(4 per worker thread, at least 8), so the client holds a bounded number of futures and rows
whatever the campaign's size; results are taken with ``distributed.as_completed`` in the order
they finish, de-duplicated by run key, and written in batches (``flush_rows`` rows or
``flush_interval_s`` seconds) to the partial folder. Each task has an explicit Dask key
derived from the campaign's hash, the session and the run's index (a fresh session token each
time, since Dask refuses a key it is still cancelling). A worker that dies mid-run has its task
rescheduled by Dask (``distributed.scheduler.allowed-failures`` deaths per task, then the run
is recorded as an error). Whatever ends the loop (the end, Ctrl-C, a signal), the rows already
received are written before it returns or raises.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import pyarrow as pa

from odin_sim.runs.config.campaign import Campaign, Task
from odin_sim.runs.sweep.progress import SweepProgress
from odin_sim.runs.sweep.store import PartialStore, finish
from odin_sim.runs.sweep.task import failed_row, run_task


@dataclass(frozen=True)
class CampaignResult:
    """A finished campaign.

    Attributes
    ----------
    table : pyarrow.Table
        Every run's row (``runs.parquet``).
    summary : Mapping[str, object]
        ``summary.json``.
    written : list[Path]
        The files written into ``out``.
    executed : int
        New rows stored in this session [-].
    submitted : int
        Tasks sent to the cluster in this session [-].
    reused : int
        Rows read back from an earlier, interrupted session [-].
    failed : int
        Rows whose status is not ok, over the whole table [-].
    wall_time_s : float
        This session's wall time [s].
    """

    table: pa.Table
    summary: Mapping[str, object]
    written: list[Path]
    executed: int
    submitted: int
    reused: int
    failed: int
    wall_time_s: float


def key_columns(campaign: Campaign) -> list[str]:
    """The columns that identify a run, in table order.

    Parameters
    ----------
    campaign : Campaign
        The campaign (its grid and sampled keys).

    Returns
    -------
    list[str]
        ``controller``, ``seed``, ``run_seed``, the grid keys, the sampled keys, ``sample``.
    """
    return ["controller", "seed", "run_seed", *campaign.grid_keys, *campaign.sample_keys, "sample"]


def session_token() -> str:
    """A fresh token for the Dask keys of one session (one ``execute`` or one tuning batch).

    Dask refuses a key it is still cancelling: a task submitted under the key of a task just
    cancelled (an interrupted session, resumed at once on the same cluster) comes back
    cancelled itself. Keys that differ per session never meet their cancelled namesakes.

    Returns
    -------
    str
        12 random hexadecimal digits.
    """
    return uuid.uuid4().hex[:12]


def task_key(kind: str, sha256: str, session: str, index: int) -> str:
    """The Dask key of a task: unique per file content, session and run.

    Parameters
    ----------
    kind : str
        ``"run"`` (a campaign's run) or ``"tune"`` (a tuning's).
    sha256 : str
        The campaign's or tuning's file SHA-256.
    session : str
        This session's :func:`session_token`.
    index : int
        The run's index [-].

    Returns
    -------
    str
        ``odin-sim-<kind>-<sha256[:12]>-<session>-<index>``.
    """
    return f"odin-sim-{kind}-{sha256[:12]}-{session}-{index}"


def worker_threads(client: Any) -> int:
    """The worker threads of ``client``'s cluster (at least 1).

    Parameters
    ----------
    client : Any
        A ``distributed.Client``.

    Returns
    -------
    int
        The threads of all its workers, summed (1 without workers).
    """
    workers = client.scheduler_info(n_workers=-1).get("workers", {})
    return max(1, sum(int(w.get("nthreads", 1)) for w in workers.values()))


def submit_task(client: Any, task: Task, key: str) -> Any:
    """Send one run to the cluster (``sweep`` and ``tune``): a future of its row.

    Parameters
    ----------
    client : Any
        A ``distributed.Client``.
    task : Task
        The run.
    key : str
        Its Dask key (:func:`task_key`).

    Returns
    -------
    distributed.Future
        The future of ``runs.sweep.task.run_task(task)``.
    """
    return client.submit(run_task, task, key=key, pure=False)


def take_row(future: Any, task: Task) -> dict[str, object]:
    """The row of a completed future (an error row if the task failed), the future released.

    Parameters
    ----------
    future : Any
        A done ``distributed.Future`` of :func:`submit_task`.
    task : Task
        Its run.

    Returns
    -------
    dict[str, object]
        The row.
    """
    if future.status == "finished":
        row = future.result()
    elif future.status == "cancelled":  # by someone else: this session's keys are its own
        row = failed_row(task, "the task was cancelled on the cluster")
    else:
        error = future.exception()
        row = failed_row(task, f"{type(error).__name__}: {error}")
    future.release()
    return row


def execute(
    campaign: Campaign,
    store: PartialStore,
    client: Any,
    *,
    stream: TextIO | None = None,
    on_row: Callable[[Mapping[str, object]], None] | None = None,
    flush_rows: int = 64,
    flush_interval_s: float = 1.0,
) -> tuple[int, int, int]:
    """Run every run missing from ``store``; return (executed, reused, submitted) counts.

    At most max(8, 4 × the cluster's threads) runs are in flight; rows are stored in batches.

    Parameters
    ----------
    campaign : Campaign
        The campaign.
    store : PartialStore
        Its partial folder: the rows already there are not run again.
    client : Any
        A ``distributed.Client``.
    stream : TextIO or None
        Where the progress line goes.
    on_row : Callable[[Mapping[str, object]], None] or None
        Called with each new row.
    flush_rows : int
        Rows per stored batch [-].
    flush_interval_s : float
        Longest time between stored batches [s].

    Returns
    -------
    tuple[int, int, int]
        Rows executed and stored now, rows reused, tasks submitted [-].
    """
    from distributed import as_completed

    done = store.done_keys()
    total = campaign.size()
    missing: Iterator[Task] = (t for t in campaign.tasks() if t.key not in done)
    reused = total - sum(1 for t in campaign.tasks() if t.key not in done)
    progress = SweepProgress(total, reused, stream)
    window = max(8, 4 * worker_threads(client))
    pending: dict[Any, Task] = {}
    futures = as_completed()
    buffer: list[Mapping[str, object]] = []
    last_flush = time.monotonic()
    executed = submitted = 0
    session = session_token()

    def submit_next() -> None:
        nonlocal submitted
        task = next(missing, None)
        if task is not None:
            future = submit_task(
                client, task, task_key("run", campaign.sha256, session, task.index)
            )
            pending[future] = task
            futures.add(future)
            submitted += 1

    try:
        for _ in range(window):
            submit_next()
        for future in futures:
            row = take_row(future, pending.pop(future))
            submit_next()
            if row["run"] in done:  # a duplicated completion: the first one counts
                continue
            done.add(str(row["run"]))
            buffer.append(row)
            executed += 1
            progress.update(row["status"] != "ok")
            if on_row is not None:
                on_row(row)
            if len(buffer) >= flush_rows or time.monotonic() - last_flush >= flush_interval_s:
                store.write_part(buffer)
                buffer, last_flush = [], time.monotonic()
    finally:
        store.write_part(buffer)
        progress.close()
        for future in pending:
            future.cancel()
    return executed, reused, submitted


def run_campaign(
    campaign: Campaign,
    out: Path,
    client: Any,
    *,
    resume: bool = False,
    stream: TextIO | None = None,
    on_row: Callable[[Mapping[str, object]], None] | None = None,
    flush_rows: int = 64,
    flush_interval_s: float = 1.0,
    info: Mapping[str, object] | None = None,
    figures: bool = True,
) -> CampaignResult:
    """Run (or resume) a campaign into ``out`` and move the finished set into place.

    Parameters
    ----------
    campaign : a validated campaign (``runs.config.campaign.load_campaign``)
    out : output folder (created); ``out/partial`` holds the rows until the end
    client : a connected ``distributed.Client``
    resume : reuse the rows of an interrupted run of the same campaign file in ``out``
    stream : where the progress line goes (None: nowhere)
    on_row : called with each new row as it arrives (tests use it to interrupt or kill)
    flush_rows, flush_interval_s : a batch is written every so many rows [-] or seconds [s]
    info : extra entries for ``campaign.json`` (the engine, the workers)
    figures : write ``out/figures/`` (matplotlib)

    Returns
    -------
    CampaignResult
        The table, its summary, the files written and this session's counts.

    Raises
    ------
    UserError
        A partial folder that conflicts (``PartialStore.open``).
    """
    from odin_sim.runs.sweep.figures import write_campaign_figures
    from odin_sim.runs.sweep.stats import summarize

    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    total = campaign.size()
    store = PartialStore.open(out, campaign, total, resume)
    executed, reused, submitted = execute(
        campaign,
        store,
        client,
        stream=stream,
        on_row=on_row,
        flush_rows=flush_rows,
        flush_interval_s=flush_interval_s,
    )
    table = store.read_all(key_columns(campaign))
    if table.num_rows != total:
        raise RuntimeError(f"{table.num_rows} rows stored for {total} runs")
    summary = {
        "campaign": campaign.name,
        **summarize(table, campaign.controllers, campaign.grid_keys, campaign.seed),
    }
    failed = int(summary["failed"])  # type: ignore[arg-type]
    wall = time.perf_counter() - start
    details = {
        "campaign": campaign.name,
        "campaign_file": str(campaign.source),
        "campaign_sha256": campaign.sha256,
        "scenario_sha256": dict(campaign.scenario_sha256),
        "description": campaign.description,
        "runs": total,
        "failed": failed,
        "executed_this_session": executed,
        "reused_from_partial": reused,
        "submitted_this_session": submitted,
        "wall_time_s_this_session": wall,
        **dict(info or {}),
    }
    written = finish(
        out,
        table,
        summary,
        details,
        lambda folder: (
            write_campaign_figures(
                folder,
                table,
                list(campaign.controllers),
                campaign.grid_keys,
                campaign.sample_keys,
                campaign.name,
            )
            if figures
            else []
        ),
        store,
    )
    return CampaignResult(
        table, summary, written, executed, submitted, reused, failed, time.perf_counter() - start
    )
