"""multiprocessing's fork server for ``odin-sim compare``'s workers: what it imports, and its
start before the command's own imports.

The server is a process started afresh that imports once what every worker needs
(:data:`WORKER_MODULES`, and :data:`FIGURE_MODULES` when the command draws figures) and then
forks each worker from itself (``runs.run_pool``). Its imports take longer than the command's
own (≈ 1.4 s of CPU time with the figures' on this project's machine, against ≈ 1.2 s), so
``odin-sim`` starts it first (:func:`start_early`, from ``runs.launch``): the two import at
once, on two cores, instead of one after the other. ``runs.run_pool`` then forks its workers
from the running server; in a process that did not start one early, ``RunPool`` starts it.

The server is started with SIGINT ignored (:func:`ensure_running`), as multiprocessing's
server ignores it anyway once its imports are done: a Ctrl-C to the terminal's process group
during those imports would otherwise print the server's traceback. Multiprocessing's resource
tracker is started with SIGHUP ignored, as it ignores SIGINT and SIGTERM. The command's process
handles the stop and ends the workers, which ignore SIGINT too (``runs.run_pool``).

This module imports nothing of odin_sim, numba, numpy or MuJoCo: importing it costs nothing
before the server starts.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import threading
from collections.abc import Iterator, Sequence
from multiprocessing import forkserver, resource_tracker

WORKER_MODULES = ("odin_sim.runs.loop.numba_ready",)
"""What a run needs before its first kernel call (``runs.loop.numba_ready``: the run's modules,
MuJoCo, numba, and numba's compiler state): imported by the fork server."""
FIGURE_MODULES = (
    "odin_sim.runs.outputs.figures", "matplotlib.figure", "mpl_toolkits.mplot3d",
    "matplotlib.backends.backend_agg",
)  # fmt: skip
"""What drawing the figures imports (``runs.outputs.figures.DRAWING_MODULES``): imported by
the fork server too when the command draws figures."""


def preload(figures: bool) -> list[str]:
    """The modules the fork server imports.

    Parameters
    ----------
    figures : bool
        Whether the command draws figures.

    Returns
    -------
    list[str]
        :data:`WORKER_MODULES`, then :data:`FIGURE_MODULES` if ``figures``.
    """
    return [*WORKER_MODULES, *(FIGURE_MODULES if figures else ())]


def context(figures: bool) -> mp.context.BaseContext:
    """multiprocessing's fork-server context, its server to import :func:`preload` (read only
    when the server starts: a server already running is used as it is).

    Parameters
    ----------
    figures : bool
        Whether the server, if it starts now, imports :data:`FIGURE_MODULES` too.

    Returns
    -------
    multiprocessing.context.BaseContext
        ``multiprocessing.get_context("forkserver")``, its preload set.
    """
    chosen = mp.get_context("forkserver")
    chosen.set_forkserver_preload(preload(figures))
    return chosen


@contextlib.contextmanager
def _ignored_by_children(signals: set[signal.Signals]) -> Iterator[None]:
    """Processes started inside the block ignore ``signals`` from their first instruction (a
    disposition ``SIG_IGN`` survives ``exec``). Meanwhile this process blocks them rather than
    losing them: one received in the block is delivered to its own handler at the block's end
    (Linux keeps a blocked signal pending even while it is ignored)."""
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in signals}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def ensure_running(figures: bool) -> mp.context.BaseContext:
    """Start multiprocessing's resource tracker and the fork server if they are not running:
    the tracker ignoring SIGHUP too (it ignores SIGINT and SIGTERM itself; killed by a
    terminal's hang-up, it was relaunched and printed a traceback per resource it had never
    seen), the server ignoring SIGINT (:func:`_ignored_by_children`). Outside the main
    thread, where no handler can be set, both start as multiprocessing starts them.

    Parameters
    ----------
    figures : bool
        Whether the server, if it starts now, imports :data:`FIGURE_MODULES` too.

    Returns
    -------
    multiprocessing.context.BaseContext
        The fork-server context (:func:`context`) whose server is now running.
    """
    chosen = context(figures)
    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return chosen
    # The tracker first, on its own: its start unblocks SIGINT and SIGTERM when it is done.
    with _ignored_by_children({signal.SIGHUP}):
        resource_tracker.ensure_running()
    with _ignored_by_children({signal.SIGINT}):
        forkserver.ensure_running()
    return chosen


def _option_values(argv: Sequence[str], short: str, long: str) -> list[str]:
    """The values given to ``short``/``long`` in ``argv`` (``-j 2``, ``-j2``, ``--jobs 2``,
    ``--jobs=2``), as argparse reads them."""
    values = []
    for i, word in enumerate(argv):
        if word in (short, long) and i + 1 < len(argv):
            values.append(argv[i + 1])
        elif word.startswith(f"{long}="):
            values.append(word.partition("=")[2])
        elif word.startswith(short) and len(word) > len(short) and not word.startswith("--"):
            values.append(word[len(short) :])
    return values


def pool_expected(argv: Sequence[str], cpus: int | None = None) -> bool | None:
    """Whether the command line ``argv`` (the words after ``odin-sim``) is a ``compare`` that
    will run a pool of worker processes; if so, whether it draws figures.

    A guess from the words, before argparse reads them: a wrong guess costs time only (a
    server started for nothing, or started later by ``RunPool``), never a result.

    Parameters
    ----------
    argv : Sequence[str]
        The command's arguments.
    cpus : int or None
        CPUs (None: ``os.cpu_count()``).

    Returns
    -------
    bool or None
        None when no pool is expected (another command, ``--help``, one controller, one job,
        one CPU); else whether ``--figures`` was given.
    """
    words = list(argv)
    if not words or words[0] != "compare" or {"-h", "--help"} & set(words):
        return None
    jobs = _option_values(words, "-j", "--jobs")
    try:
        count = int(jobs[-1]) if jobs else min(4, cpus or os.cpu_count() or 1)
    except ValueError:
        return None  # argparse will refuse it
    controllers = _option_values(words, "-c", "--controller")
    if count < 2 or len(controllers) == 1:
        return None
    return "--figures" in words


def start_early(argv: Sequence[str]) -> bool:
    """Start the fork server now if ``argv`` is a ``compare`` with a pool (:func:`pool_expected`),
    importing what its workers will need while this process goes on with its own imports.

    Parameters
    ----------
    argv : Sequence[str]
        The command's arguments (the words after ``odin-sim``).

    Returns
    -------
    bool
        Whether the server was started.
    """
    figures = pool_expected(argv)
    if figures is None:
        return False
    ensure_running(figures)
    return True
