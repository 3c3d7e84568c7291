"""``odin-sim sweep``: its options, the Dask cluster's lifetime, signals and the summary.

::

    odin-sim sweep CAMPAIGN [--out DIR] [--workers N | --scheduler ADDRESS] [--resume]
                   [--record worst=N,best=N] [-q]

Without ``--scheduler`` a ``distributed.LocalCluster`` of N single-threaded worker processes
(default: one per CPU) is started on 127.0.0.1 and stopped at the end; with it, the tasks go
to that existing Dask cluster. SIGINT, SIGTERM and SIGHUP stop the campaign: the rows received
are kept in ``DIR/partial`` for ``--resume``, the cluster this command started is closed, and
the exit status is 128 + the signal's number. Exit status 0: every run ok; 1: a run was
unstable or raised (its row says why); 2: a user mistake (nothing written).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TextIO

from odin_sim.common import atomic
from odin_sim.runs import stopping
from odin_sim.runs.errors import PROG, UserError


def add_parser(commands: Any) -> None:
    """Register ``sweep`` on the CLI's sub-command parsers."""
    p = commands.add_parser(
        "sweep",
        help="run a campaign (Monte Carlo, parameter sweep) on a Dask cluster",
        description="Run every run of a campaign file on a Dask cluster (a local one by "
        "default); write DIR/runs.parquet (one row per run), DIR/summary.json and "
        "DIR/figures/, and print the summary per controller and condition.",
    )
    p.add_argument(
        "campaign",
        metavar="CAMPAIGN",
        help="a shipped campaign name (runs/campaigns/) or a campaign .toml path",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<campaign>)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes, one thread each (default: one per CPU)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="send the runs to an existing Dask cluster, e.g. tcp://127.0.0.1:8786",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted campaign in DIR: run only the missing rows",
    )
    p.add_argument(
        "--record",
        metavar="worst=N,best=N",
        help="rerun the N worst and N best runs of each controller (by the window's "
        "max error) and write their recordings to DIR/recordings/",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line and no summary")
    p.set_defaults(func=command)


def parse_record(text: str | None) -> dict[str, int]:
    """``worst=N,best=N`` (either part optional) as {"worst": N, "best": N}."""
    if text is None:
        return {}
    if not re.fullmatch(r"(worst|best)=\d+(,(worst|best)=\d+)?", text.strip()):
        raise UserError(f"--record {text!r}: expected worst=N,best=N (N an integer >= 0)")
    pairs = dict(part.split("=") for part in text.strip().split(","))
    return {k: int(v) for k, v in pairs.items()}


def _start_cluster(workers: int) -> tuple[Any, Any]:
    """A LocalCluster of ``workers`` single-threaded processes on 127.0.0.1, and its client.

    With ``runs.sweep.workers``' settings (no ``MALLOC_TRIM_THRESHOLD_`` in the workers'
    environment, even if this process has one; no profiler; slower monitors).
    """
    import dask
    from distributed import Client, LocalCluster

    from odin_sim.runs.sweep.workers import (
        CLUSTER_CONFIG,
        TRIM_VARIABLE,
        local_cluster_kwargs,
        worker_config,
    )

    os.environ.pop(TRIM_VARIABLE, None)  # the worker processes inherit this environment
    with dask.config.set(CLUSTER_CONFIG):  # read by the scheduler, nannies and client as made
        cluster = LocalCluster(
            **local_cluster_kwargs(workers),
            config=worker_config(),  # each nanny's own copy, for its worker (and restarts)
        )
        return cluster, Client(cluster)


def _connect(address: str) -> Any:
    from distributed import Client

    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler {address}: cannot connect ({exc})") from None


def settings_note(client: Any) -> str | None:
    """A line about the workers of ``client``'s cluster without ``runs.sweep.workers``' settings.

    None when every worker has them (or the cluster cannot say: no workers yet, or odin-sim is
    not importable there, which the first run will report).
    """
    from odin_sim.runs.sweep.workers import differences, settings_here

    try:
        found = {address: differences(s) for address, s in client.run(settings_here).items()}
    except Exception:
        return None
    other = sorted({d for ds in found.values() for d in ds})
    if not other:
        return None
    count = sum(1 for ds in found.values() if ds)
    return (
        f"{PROG}: note: {count} of {len(found)} workers run without odin-sim's cluster settings "
        f"({', '.join(other)}), which makes each run slower there: start them with "
        "--preload-nanny odin_sim.runs.sweep.workers (README, Campaigns)"
    )


def check_engine_options(workers: int | None, scheduler: str | None) -> None:
    """``--workers`` and ``--scheduler`` (of ``sweep`` and ``tune``): UserError if wrong."""
    if workers is not None and workers < 1:
        raise UserError(f"--workers: expected an integer >= 1, got {workers}")
    if workers is not None and scheduler is not None:
        raise UserError("--workers: the workers are the cluster's with --scheduler (give one)")


@contextlib.contextmanager
def dask_client(
    workers: int | None,
    scheduler: str | None,
    *,
    before_close: Callable[[], None] | None = None,
) -> Iterator[tuple[Any, dict[str, object]]]:
    """The Dask client of ``sweep`` and ``tune``: yields (client, engine description).

    With ``scheduler`` a client of that cluster; otherwise a LocalCluster of ``workers``
    single-threaded processes on 127.0.0.1 (default: one per CPU), closed at the end.
    ``before_close`` runs first when the block ends (e.g. ignore a second signal).
    """
    cluster = client = None
    try:
        if scheduler is not None:
            client = _connect(scheduler)
            engine: dict[str, object] = {"engine": "dask", "scheduler": scheduler}
            note = settings_note(client)
            if note:
                print(note, file=sys.stderr)
        else:
            n = workers or os.cpu_count() or 1
            cluster, client = _start_cluster(n)
            engine = {"engine": "dask LocalCluster", "workers": n}
        yield client, engine
    finally:
        if before_close is not None:
            before_close()
        _close(client, cluster)


def warm_up_workers(
    client: Any, needs: Iterable[Any], stream: TextIO | None, what: str = "this campaign needs"
) -> None:
    """Compile the kernels ``needs`` (``runs.loop.kernel_needs``) that the workers' numba cache
    lacks, once each and the longest first, before any run: not once per worker whose first run
    needs them. If any, one line on ``stream`` (None: quiet) says so. The cache is checked by
    a task on a worker (a remote cluster's cache is on its machines, not here)."""
    from distributed import wait

    from odin_sim.runs.loop import kernel_needs
    from odin_sim.runs.sweep.engine import _threads

    cold = client.submit(kernel_needs.missing, sorted(needs), pure=False).result()
    if not cold:
        return
    if stream is not None:
        print(kernel_needs.notice(cold, _threads(client), what), file=stream, flush=True)
    wait([
        client.submit(kernel_needs.compile_quietly, need, pure=False, priority=-rank)
        for rank, need in enumerate(cold)
    ])  # fmt: skip


def command(args: argparse.Namespace) -> int:
    """Run the ``sweep`` command; returns the exit status."""
    from odin_sim.runs.cli import _check_out_dir
    from odin_sim.runs.config.campaign import load_campaign
    from odin_sim.runs.sweep.store import PartialStore

    check_engine_options(args.workers, args.scheduler)
    record = parse_record(args.record)
    campaign = load_campaign(args.campaign)
    out = Path(args.out) if args.out is not None else Path("out") / campaign.name
    _check_out_dir(out)
    _check_partial(PartialStore(out), args.resume, campaign, out)

    out.mkdir(parents=True, exist_ok=True)
    try:
        # one writer per folder (common.atomic); SIGINT, SIGTERM and SIGHUP raise here alike
        # (main runs every command inside runs.stopping.handling: a second signal during the
        # clean-up is ignored)
        with (
            atomic.output_lock(out),
            dask_client(args.workers, args.scheduler) as (
                client,
                engine,
            ),
        ):
            return _run(campaign, out, client, args, record, engine)
    except atomic.FolderBusyError as exc:
        raise UserError(f"--out {exc}; wait for it or choose another --out") from None
    except KeyboardInterrupt as exc:
        partial = out / "partial"
        kept = ""
        with contextlib.suppress(Exception):
            kept = f"{len(PartialStore(out).done_keys())} runs kept in {partial}; "
        print(
            f"{PROG}: interrupted ({stopping.signal_name(exc)}): {kept}continue with: {PROG} "
            f"sweep {args.campaign} --out {out} --resume",
            file=sys.stderr,
        )
        return stopping.exit_status(exc)


def _check_partial(store: Any, resume: bool, campaign: Any, out: Path) -> None:
    """The partial folder's checks of ``PartialStore.open``, before a cluster starts."""
    from odin_sim.runs.sweep.store import PartialStore

    if resume or store.folder.exists():
        PartialStore.open(out, campaign, 0, resume)  # raises the user error, writes nothing


def _close(client: Any, cluster: Any) -> None:
    with contextlib.suppress(Exception):
        if client is not None:
            client.close(timeout=10)
    with contextlib.suppress(Exception):
        if cluster is not None:
            cluster.close(timeout=10)


def _run(
    campaign: Any,
    out: Path,
    client: Any,
    args: argparse.Namespace,
    record: dict[str, int],
    engine: dict[str, object],
) -> int:
    from odin_sim.runs.loop.kernel_needs import campaign_needs
    from odin_sim.runs.sweep.engine import run_campaign
    from odin_sim.runs.sweep.stats import summary_table

    stream = None if args.quiet else sys.stderr
    start = time.perf_counter()
    warm_up_workers(client, campaign_needs(campaign), stream)
    result = run_campaign(
        campaign,
        out,
        client,
        resume=args.resume,
        stream=stream,
        info={**engine, "cpu_count": os.cpu_count()},
    )
    written = list(result.written)
    if record:
        from odin_sim.runs.sweep.record import record_runs

        written += record_runs(campaign, result.table, out / "recordings", record)
    if not args.quiet:
        print(
            f"{campaign.name}: {result.table.num_rows} runs ({result.executed} run now, "
            f"{result.reused} from the partial run), {result.failed} failed, "
            f"{time.perf_counter() - start:.1f} s wall"
        )
        print(summary_table(result.summary))
        for path in written:
            print(f"wrote {path}")
    return 1 if result.failed else 0
