"""The Dask cluster of ``sweep`` and ``tune``: started or connected, checked, warmed up, closed.

Without a scheduler address a ``distributed.LocalCluster`` of N single-threaded worker
processes (default: one per CPU) is started on 127.0.0.1 with ``runs.sweep.workers``'
settings and closed at the end; with one, the tasks go to that existing Dask cluster (a note
on stderr if its workers lack those settings). Dask and distributed are imported only when a
cluster is made (heavy optional dependencies: ``odin-sim list`` never loads them).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any, TextIO

from odin_sim.runs.errors import PROG, UserError
from odin_sim.runs.loop import kernel_needs
from odin_sim.runs.sweep.engine import worker_threads
from odin_sim.runs.sweep.workers import (
    CLUSTER_CONFIG,
    TRIM_VARIABLE,
    differences,
    local_cluster_kwargs,
    settings_here,
    worker_config,
)


def start_local_cluster(workers: int) -> tuple[Any, Any]:
    """A LocalCluster of ``workers`` single-threaded processes on 127.0.0.1, and its client.

    With ``runs.sweep.workers``' settings (no ``MALLOC_TRIM_THRESHOLD_`` in the workers'
    environment, even if this process has one; no profiler; slower monitors).

    Parameters
    ----------
    workers : int
        Worker processes, >= 1.

    Returns
    -------
    tuple[Any, Any]
        The ``distributed.LocalCluster`` and its ``Client``.
    """
    import dask
    from distributed import Client, LocalCluster

    os.environ.pop(TRIM_VARIABLE, None)  # the worker processes inherit this environment
    with dask.config.set(CLUSTER_CONFIG):  # read by the scheduler, nannies and client as made
        cluster = LocalCluster(
            **local_cluster_kwargs(workers),
            config=worker_config(),  # each nanny's own copy, for its worker (and restarts)
        )
        return cluster, Client(cluster)


def connect(address: str) -> Any:
    """A Dask client of the scheduler at ``address`` (10 s to connect).

    Parameters
    ----------
    address : str
        ``--scheduler``'s value, e.g. ``tcp://127.0.0.1:8786``.

    Returns
    -------
    distributed.Client
        The connected client.

    Raises
    ------
    UserError
        When it cannot connect.
    """
    from distributed import Client

    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler {address}: cannot connect ({exc})") from None


def settings_note(client: Any) -> str | None:
    """A line about the workers of ``client``'s cluster without ``runs.sweep.workers``' settings.

    None when every worker has them (or the cluster cannot say: no workers yet, or odin-sim is
    not importable there, which the first run will report).

    Parameters
    ----------
    client : Any
        A ``distributed.Client``.

    Returns
    -------
    str or None
        The note (how many workers, which settings, how to start them), or None.
    """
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
    """``--workers`` and ``--scheduler`` (of ``sweep`` and ``tune``): UserError if wrong.

    Parameters
    ----------
    workers : int or None
        ``--workers`` (>= 1), or None.
    scheduler : str or None
        ``--scheduler``, or None; not both.
    """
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

    Parameters
    ----------
    workers : int or None
        Local worker processes (None: one per CPU); unused with ``scheduler``.
    scheduler : str or None
        A scheduler's address, or None for a local cluster.
    before_close : Callable[[], None] or None
        Called before the client (and cluster) close.

    Yields
    ------
    tuple[Any, dict[str, object]]
        The client and the engine's description (``engine``, and ``scheduler`` or
        ``workers``), as the results record it.
    """
    cluster = client = None
    try:
        if scheduler is not None:
            client = connect(scheduler)
            engine: dict[str, object] = {"engine": "dask", "scheduler": scheduler}
            note = settings_note(client)
            if note:
                print(note, file=sys.stderr)
        else:
            n = workers or os.cpu_count() or 1
            cluster, client = start_local_cluster(n)
            engine = {"engine": "dask LocalCluster", "workers": n}
        yield client, engine
    finally:
        if before_close is not None:
            before_close()
        close_cluster(client, cluster)


def warm_up_workers(
    client: Any, needs: Iterable[Any], stream: TextIO | None, what: str = "this campaign needs"
) -> None:
    """Compile the kernels ``needs`` (``runs.loop.kernel_needs``) that the workers' numba cache
    lacks, once each and the longest first, before any run: not once per worker whose first run
    needs them. If any, one line on ``stream`` (None: quiet) says so. The cache is checked by
    a task on a worker (a remote cluster's cache is on its machines, not here).

    Parameters
    ----------
    client : Any
        A ``distributed.Client``.
    needs : Iterable[Any]
        The kernels the runs need.
    stream : TextIO or None
        Where the notice goes.
    what : str
        Who needs them, in the notice.
    """
    from distributed import wait

    cold = client.submit(kernel_needs.missing, sorted(needs), pure=False).result()
    if not cold:
        return
    if stream is not None:
        print(kernel_needs.notice(cold, worker_threads(client), what), file=stream, flush=True)
    wait([
        client.submit(kernel_needs.compile_quietly, need, pure=False, priority=-rank)
        for rank, need in enumerate(cold)
    ])  # fmt: skip


def close_cluster(client: Any, cluster: Any) -> None:
    """Close ``client`` and ``cluster`` (either may be None), ignoring their errors.

    Parameters
    ----------
    client : Any
        A ``distributed.Client``, or None.
    cluster : Any
        A ``LocalCluster``, or None (10 s each to close).
    """
    with contextlib.suppress(Exception):
        if client is not None:
            client.close(timeout=10)
    with contextlib.suppress(Exception):
        if cluster is not None:
            cluster.close(timeout=10)
