"""``odin-sim compare``'s worker processes: started at once, kept for the whole command.

The pool is a ``concurrent.futures.ProcessPoolExecutor`` of processes forked from
multiprocessing's *fork server*: a process started afresh (as "spawn" starts one), with one
Python thread, that imports once what every worker needs (``runs.fork_server.WORKER_MODULES``:
the run's modules and numba's compiler state; ``FIGURE_MODULES`` with figures) and then forks each
worker from itself. The server never makes a MuJoCo model, compiles or loads a kernel, or
starts a thread of its own (numpy's and SciPy's OpenBLAS start theirs at import, and handle a
fork); each worker loads the kernels it runs from numba's cache itself. So the pool never
forks a process that holds a simulation, a loaded kernel or a lock another thread may hold,
such as the command's own process (Rerun's, the queue's and the executor's threads). Each
worker ends itself if the command's process dies (``runs.stopping.watch_parent``) and reports
progress through one queue; a worker forked by the server leaves with ``os._exit``
(multiprocessing's own way for a forked child), without the interpreter's teardown.

What makes a command cheaper than a pool per step:

- ``odin-sim`` starts the server before its own imports (``runs.fork_server.start_early``,
  from ``runs.launch``), so that the server's imports and the command's overlap;
- the modules are imported and numba's compiler state made once, by the server, while the
  command's own process checks the kernels and prepares the runs; a forked worker starts
  ready (:func:`prepare_worker` has nothing left to do);
- the kernels numba's cache lacks are compiled before any run, the longest first, each by one
  worker (:meth:`RunPool.warm_up`): not once by every worker whose run needs it;
- after the runs, the same workers draw the figures (each in its own process: they share
  nothing) while the command's process writes the recordings (each run's own as soon as the
  run is back).

Leaving the block terminates any worker still running (an error, Ctrl-C, a signal) and waits
for all of them.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import importlib
import os
import signal
from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import Any

from odin_sim.runs import stopping
from odin_sim.runs.fork_server import FIGURE_MODULES, WORKER_MODULES, ensure_running
from odin_sim.runs.loop.kernel_needs import compile_quietly

_QUEUE: Any = None
"""The progress queue, in a worker process."""


def _init_worker(queue: Any, parent: int) -> None:
    """Worker start-up: the progress queue, SIGINT ignored (a Ctrl-C reaches the terminal's
    whole process group; the command's process handles it and ends its workers, which would
    otherwise each print a traceback), and an end to the worker if ``parent`` dies."""
    global _QUEUE
    _QUEUE = queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # as the server started
    stopping.watch_parent(parent)


def report(name: Hashable, fraction: float) -> None:
    """In a worker: tell the command's process that run ``name`` is ``fraction`` done.

    Parameters
    ----------
    name : Hashable
        The run's key (picklable: e.g. its scenario's index and its controller's name).
    fraction : float
        Its fraction done [-], 0 to 1 (nothing is sent outside a worker).
    """
    if _QUEUE is not None:
        _QUEUE.put((name, fraction))


def prepare_worker() -> None:
    """Make this worker ready for its first run (``runs.loop.numba_ready``): nothing to do in a
    worker forked from a server that imported it, all of it in one forked from a server that
    did not (a later pool of the same command)."""
    for module in WORKER_MODULES:
        importlib.import_module(module)


def prepare_figures() -> None:
    """Import matplotlib and the figure module, if the server has not (a worker with nothing
    left to run does this while the others finish, before the figures are handed out)."""
    for module in FIGURE_MODULES:
        importlib.import_module(module)


class RunPool:
    """``workers`` processes forked from the fork server, started now (the server first, if
    this process has none yet: it imports ``runs.fork_server.WORKER_MODULES``, and
    ``FIGURE_MODULES`` if ``figures``); use as a context manager.

    Parameters
    ----------
    workers : int
        Processes, >= 1.
    figures : bool
        Whether the server also imports the figure modules (a command that draws).
    """

    def __init__(self, workers: int, figures: bool = False) -> None:
        # Only the server's first start reads the preload; a server started early
        # (``runs.launch``) or by an earlier pool of the same process is used as it is (a
        # worker imports what it lacks itself).
        mp_context = ensure_running(figures)
        self.queue = mp_context.Queue()
        self.workers = workers
        self.executor = cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=mp_context, initializer=_init_worker,
            initargs=(self.queue, os.getpid()),
        )  # fmt: skip
        try:
            # A stop waits until the workers are forked and known, so that leaving ends them
            # all (one forked but not yet known would start after the command had gone).
            with stopping.deferred():
                for _ in range(workers):  # a process is spawned per task while none is idle
                    self.executor.submit(prepare_worker)
        except BaseException as exc:
            self.__exit__(type(exc))
            stop = stopping.take_pending()  # the same signal killed the server: a stop
            if stop is not None:
                raise stop from None
            raise

    def __enter__(self) -> RunPool:
        return self

    def __exit__(self, kind: type | None, *_rest: object) -> None:
        if kind is not None:
            for process in list(getattr(self.executor, "_processes", {}).values()):
                with contextlib.suppress(Exception):
                    process.terminate()
            self.executor.shutdown(wait=True, cancel_futures=True)
        self.executor.shutdown(wait=True)
        self.queue.close()
        self.queue.join_thread()

    def submit(self, function: Callable, *args: object) -> cf.Future:
        """Run ``function(*args)`` in a worker.

        Parameters
        ----------
        function : Callable
            A picklable function.
        *args : object
            Its (picklable) arguments.

        Returns
        -------
        concurrent.futures.Future
            Its result, or its exception.
        """
        return self.executor.submit(function, *args)

    def drain(self, update: Callable[[Any, float], None]) -> None:
        """Hand every progress report received so far to ``update(name, fraction)``.

        Parameters
        ----------
        update : Callable[[Any, float], None]
            E.g. ``Progress.update``.
        """
        while True:
            try:
                name, fraction = self.queue.get_nowait()
            except Exception:  # queue.Empty, or a queue closed under us
                return
            update(name, fraction)

    def warm_up(self, needs: Sequence[Any]) -> None:
        """Compile ``needs`` (``runs.loop.kernel_needs``, the longest first) in the workers and wait
        for them all: each kernel is compiled once, by one worker; the others load it from
        numba's cache. A kernel that fails to compile fails again in its run, which reports
        it.

        Parameters
        ----------
        needs : Sequence[Any]
            The kernels the runs need (``runs.loop.kernel_needs``).
        """
        wait_all(self.submit(compile_quietly, need) for need in needs)


def wait_all(futures: Iterable[cf.Future]) -> None:
    """Wait for ``futures`` in short steps (Ctrl-C and signals are handled between them).

    Parameters
    ----------
    futures : Iterable[concurrent.futures.Future]
        The futures (their exceptions are not raised here).
    """
    pending = set(futures)
    while pending:
        _done, pending = cf.wait(pending, timeout=0.1)
