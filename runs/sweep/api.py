"""The library behind ``odin-sim sweep``: a campaign run on a Dask cluster, start to end.

:func:`sweep_campaign` checks everything first (the engine options, ``record``, the
campaign file, the output folder and its partial run), then holds the folder's writer lock,
starts or connects to the cluster (``runs.sweep.cluster``), compiles the kernels the workers
lack, runs the campaign (``runs.sweep.engine.run_campaign``), and reruns the extreme runs for
their recordings (``runs.sweep.record``). A stop signal keeps the rows received in
``out/partial`` for ``resume``.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from odin_sim.common import atomic
from odin_sim.runs import stopping
from odin_sim.runs.config.campaign import Campaign, load_campaign
from odin_sim.runs.errors import UserError
from odin_sim.runs.loop.kernel_needs import campaign_needs
from odin_sim.runs.outputs.out_folder import check_out_dir
from odin_sim.runs.sweep import cluster
from odin_sim.runs.sweep.engine import CampaignResult, run_campaign
from odin_sim.runs.sweep.record import parse_record, record_runs
from odin_sim.runs.sweep.store import PartialStore


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`sweep_campaign` did.

    Attributes
    ----------
    campaign : Campaign
        The campaign run.
    out : pathlib.Path
        Its output folder.
    result : CampaignResult
        The table of runs (``runs.parquet``), the summary, the counts of rows run now,
        reused and failed, and the files the campaign wrote.
    written : list[pathlib.Path]
        Every file written: the campaign's, then the recordings of ``record``.
    wall_time_s : float
        Wall time from the cluster's start to the end [s].
    engine : dict
        The cluster that ran it (as in ``campaign.json``).
    """

    campaign: Campaign
    out: Path
    result: CampaignResult
    written: list[Path]
    wall_time_s: float
    engine: dict[str, object]


def _check_partial(out: Path, resume: bool, campaign: Campaign) -> None:
    """The partial folder's checks of ``PartialStore.open``, before a cluster starts."""
    if resume or PartialStore(out).folder.exists():
        PartialStore.open(out, campaign, 0, resume)  # raises the user error, writes nothing


def sweep_campaign(
    campaign: Campaign | str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    record: Mapping[str, int] | str | None = None,
    stream: TextIO | None = None,
) -> SweepOutcome:
    """Run every run of a campaign on a Dask cluster and write its results.

    What ``odin-sim sweep`` does: writes ``runs.parquet`` (one row per run),
    ``summary.json``, ``campaign.json`` and ``figures/`` into ``out``, and with ``record`` the
    recordings of the worst and best runs of each controller into ``out/recordings/``.

    Parameters
    ----------
    campaign : Campaign, str or path
        A loaded campaign, a shipped campaign's name or a campaign .toml file.
    out : str or path, optional
        Output folder (default ``out/<campaign name>``).
    workers : int, optional
        Local worker processes, one thread each (default: one per CPU); not with
        ``scheduler``.
    scheduler : str, optional
        The address of an existing Dask cluster, e.g. ``tcp://127.0.0.1:8786``.
    resume : bool
        Continue an interrupted campaign in ``out``: run only the missing rows.
    record : mapping or str, optional
        ``{"worst": N, "best": N}`` (or the text ``"worst=N,best=N"``): rerun the N worst and
        N best runs of each controller (by the window's max error [m]) for their recordings.
    stream : text stream, optional
        Where the progress line and the kernel-compilation notice go (None: quiet).

    Returns
    -------
    SweepOutcome

    Raises
    ------
    UserError, CampaignError
        A user mistake (bad option, campaign or output folder, a partial run that does not
        match, ``out`` held by another writer); nothing is written.
    runs.stopping.ResumableStop
        A stop signal or Ctrl-C after the cluster started: the rows received are kept in
        ``out/partial`` (``kept`` of them) for ``resume``; the cluster started here is closed.
    """
    cluster.check_engine_options(workers, scheduler)
    counts = parse_record(record) if record is None or isinstance(record, str) else dict(record)
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    folder = Path(out) if out is not None else Path("out") / campaign.name
    check_out_dir(folder)
    _check_partial(folder, resume, campaign)

    folder.mkdir(parents=True, exist_ok=True)
    try:
        # one writer per folder (common.atomic); SIGINT, SIGTERM and SIGHUP raise here alike
        # inside runs.stopping.handling (a second signal during the clean-up is ignored)
        with (
            atomic.output_lock(folder),
            cluster.dask_client(workers, scheduler) as (client, engine),
        ):
            start = time.perf_counter()
            cluster.warm_up_workers(client, campaign_needs(campaign), stream)
            result = run_campaign(
                campaign,
                folder,
                client,
                resume=resume,
                stream=stream,
                info={**engine, "cpu_count": os.cpu_count()},
            )
            written = list(result.written)
            if counts:
                written += record_runs(campaign, result.table, folder / "recordings", counts)
            return SweepOutcome(
                campaign, folder, result, written, time.perf_counter() - start, engine
            )
    except atomic.FolderBusyError as exc:
        raise UserError(f"--out {exc}; wait for it or choose another --out") from None
    except KeyboardInterrupt as exc:
        kept = None
        with contextlib.suppress(Exception):
            kept = len(PartialStore(folder).done_keys())
        raise stopping.resumable(exc, folder, kept) from exc
