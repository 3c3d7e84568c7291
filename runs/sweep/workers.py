"""The Dask settings of a campaign's cluster: a LocalCluster's, and ``dask worker``'s preload.

A campaign task is one CPU-bound run of 1–2 s that holds the GIL in compiled code for tens of
milliseconds at a time and allocates a few hundred numpy arrays of about 2 MB (the signals and
the metrics' temporaries). Three of Dask's defaults cost such a task time in a worker that
the same run in a plain process does not pay (``benchmarks/sweep.py``, README "Throughput"):

- ``MALLOC_TRIM_THRESHOLD_``: the nanny puts it (65536) in every worker's environment before it
  starts the process (``distributed.nanny.pre-spawn-environ``), so that freed memory goes back
  to the system. Setting it at all turns glibc's dynamic mmap threshold off: every allocation
  above 128 KiB is then a fresh ``mmap`` of zero-filled pages and a ``munmap`` when freed, so
  a paper-length run takes about 6 times the page faults and 3 times the system time of the
  same run in-process. Unset (:data:`TRIM_VARIABLE`), glibc keeps freed heap for the next
  array of the same size, as in any Python process, and still trims the heap's top above its
  adaptive threshold (at most 64 MiB).
- the worker's statistical profiler (``distributed.worker.profile``): a callback on the
  worker's event loop every 10 ms that walks every thread's stack. The event loop and the
  task share the GIL, so its time is taken from the task's.
- the event-loop monitors of every Dask server (scheduler, nanny, worker): the system monitor
  every 0.5 s (psutil reads of /proc, host disk counters), the memory monitor every 0.1 s and
  the event-loop health tick every 20 ms. Slower here (:data:`CLUSTER_CONFIG`): a run's memory
  is bounded (one run's signals per worker), and none of these feeds scheduling.

:data:`CLUSTER_CONFIG` is applied by ``runs.sweep.cluster`` (``sweep`` and ``tune``) around the
start of a LocalCluster: the scheduler and the nannies read it when they are created, and
each worker process gets :func:`worker_config` (again when its nanny restarts it after a
crash). For a cluster started with the ``dask`` command line, the same settings come from
this module loaded as a preload (README "Campaigns")::

    dask scheduler --host 127.0.0.1 --port 8786 --preload odin_sim.runs.sweep.workers
    dask worker tcp://127.0.0.1:8786 --nthreads 1 --preload-nanny odin_sim.runs.sweep.workers

:func:`dask_setup` then drops ``MALLOC_TRIM_THRESHOLD_`` from the environment the nanny gives
its worker, hands the worker :func:`worker_config`, and slows the monitors of the server that
loaded it. A worker without a nanny (``--no-nanny``) inherits its shell's environment: it is
right as long as the shell does not set ``MALLOC_TRIM_THRESHOLD_``, and takes the other
settings from ``--preload odin_sim.runs.sweep.workers``.
"""

from __future__ import annotations

import copy
import logging
import os
from typing import Any

TRIM_VARIABLE = "MALLOC_TRIM_THRESHOLD_"
"""glibc's trim threshold variable, which Dask's nanny sets in its worker's environment."""

CLUSTER_CONFIG: dict[str, object] = {
    f"distributed.nanny.pre-spawn-environ.{TRIM_VARIABLE}": None,  # None: not set at all
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "5s",  # Dask: 500 ms
    "distributed.admin.system-monitor.disk": False,  # host-wide disk I/O counters
    "distributed.worker.memory.monitor-interval": "1s",  # Dask: 100 ms
    "distributed.admin.tick.interval": "1s",  # Dask: 20 ms
}
"""Dask configuration keys (dotted) and values of a campaign's cluster; the reasons above."""

_MONITORS = {  # periodic callback of a Dask server: the configuration key of its period
    "monitor": "distributed.admin.system-monitor.interval",
    "tick": "distributed.admin.tick.interval",
    "memory_monitor": "distributed.worker.memory.monitor-interval",
}
_PROFILER = ("profile", "profile-cycle")  # a Worker's statistical profiler callbacks

logger = logging.getLogger(__name__)


def local_cluster_kwargs(workers: int) -> dict[str, Any]:
    """``distributed.LocalCluster`` arguments of a sweep's cluster, Dask's settings aside:
    ``workers`` single-threaded processes, every server on 127.0.0.1 (the dashboards on free
    ports), quiet logs. ``runs.sweep.cluster`` adds :func:`worker_config`; the throughput
    benchmark compares it with the same cluster without.

    Parameters
    ----------
    workers : int
        Worker processes.

    Returns
    -------
    dict[str, Any]
        Keyword arguments of ``LocalCluster``.
    """
    return {
        "n_workers": workers,
        "threads_per_worker": 1,
        "processes": True,
        "dashboard_address": None,
        "host": "127.0.0.1",
        "silence_logs": logging.CRITICAL,
        "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},  # HTTP server: a free port
        "worker_dashboard_address": "127.0.0.1:0",
    }


def worker_config(base: dict[str, Any] | None = None) -> dict[str, Any]:
    """A private copy of Dask's configuration (or ``base``) with :data:`CLUSTER_CONFIG` set.

    Given to each nanny (``Nanny(config=...)``), whose worker processes start with it. A copy,
    so that leaving a ``dask.config.set`` block does not change it under a running nanny.

    Parameters
    ----------
    base : dict[str, Any] or None
        The configuration to copy; None: this process's Dask configuration.

    Returns
    -------
    dict[str, Any]
        The copy, with :data:`CLUSTER_CONFIG`'s keys set.
    """
    import dask

    config = copy.deepcopy(dask.config.config if base is None else base)
    dask.config.set(CLUSTER_CONFIG, config=config)  # sets the keys in `config`, in place
    return config


def settings_here() -> dict[str, object]:
    """This process's values of :data:`CLUSTER_CONFIG` (the trim variable: its environment's).

    Run on each worker (``client.run``) to see what a cluster's workers run with.

    Returns
    -------
    dict[str, object]
        ``MALLOC_TRIM_THRESHOLD_`` (None when unset) and each other key's value here.
    """
    import dask

    here: dict[str, object] = {TRIM_VARIABLE: os.environ.get(TRIM_VARIABLE)}
    for key in CLUSTER_CONFIG:
        if not key.endswith(TRIM_VARIABLE):
            here[key] = dask.config.get(key, default=None)
    return here


def differences(settings: dict[str, object]) -> list[str]:
    """``key=value`` of each setting (from :func:`settings_here`) that is not this module's.

    Parameters
    ----------
    settings : dict[str, object]
        A worker's :func:`settings_here` (durations compared as durations).

    Returns
    -------
    list[str]
        The settings that differ; [] when the worker runs with them all.
    """
    from dask.utils import parse_timedelta

    def same(key: str, value: object) -> bool:
        wanted = CLUSTER_CONFIG.get(key)
        if isinstance(wanted, str) and isinstance(value, str):
            return parse_timedelta(wanted) == parse_timedelta(value)
        return value == wanted

    wanted_trim = f"distributed.nanny.pre-spawn-environ.{TRIM_VARIABLE}"
    return [
        f"{key}={value}"
        for key, value in settings.items()
        if not same(wanted_trim if key == TRIM_VARIABLE else key, value)
    ]


def _period_ms(key: str) -> float:
    from dask.utils import parse_timedelta

    return 1000.0 * float(parse_timedelta(CLUSTER_CONFIG[key]))


def dask_setup(server: Any) -> None:
    """Preload hook of ``dask scheduler --preload`` / ``dask worker --preload-nanny``.

    A nanny: no ``MALLOC_TRIM_THRESHOLD_`` in its worker's environment (also when it
    restarts it) and :func:`worker_config` for the worker. A worker (``--preload``): no
    statistical profiler. Any server: its monitors' periods from :data:`CLUSTER_CONFIG`, which
    is also set in this process's Dask configuration (what :func:`settings_here` reports).

    Parameters
    ----------
    server : Any
        The scheduler, nanny or worker Dask hands the hook.
    """
    import dask
    from distributed import Nanny, Worker

    dask.config.set(CLUSTER_CONFIG)  # for the rest of this process's life
    if isinstance(server, Nanny):
        server.pre_spawn_env.pop(TRIM_VARIABLE, None)
        server.env.pop(TRIM_VARIABLE, None)
        os.environ.pop(TRIM_VARIABLE, None)  # the worker process inherits this environment
        server.config = worker_config(server.config)
    if isinstance(server, Worker):
        if os.environ.get(TRIM_VARIABLE) is not None:
            logger.warning(
                "%s=%s is set in this worker's environment (too late to change here): start "
                "it through a nanny with --preload-nanny %s",
                TRIM_VARIABLE,
                os.environ[TRIM_VARIABLE],
                __name__,
            )
        for name in _PROFILER:
            callback = server.periodic_callbacks.pop(name, None)
            if callback is not None:
                callback.stop()
    for name, key in _MONITORS.items():
        callback = server.periodic_callbacks.get(name)
        if callback is not None:
            callback.callback_time = _period_ms(key)
