"""Hard stops: SIGTERM and SIGHUP handled like Ctrl-C, and workers that die with their parent.

For every command that runs simulations (``run``, ``compare``, ``sweep``, ``tune``):

- :func:`handling`: inside the block SIGINT, SIGTERM and SIGHUP raise :class:`StopRequested`
  (a ``KeyboardInterrupt``) in the main thread, so the code that cleans up after Ctrl-C
  (pool workers terminated, staging folder removed) cleans up after the others too. A second
  signal while the first one's cleanup runs is ignored, so the cleanup is not cut short.
  :func:`exit_status` gives 128 + the signal number (130 for Ctrl-C, 143 for SIGTERM, 129 for
  SIGHUP).
- :func:`deferred`: a block that a stop signal must not interrupt (moving a complete result
  set into place); a signal received inside it is raised when the block ends.
- :func:`watch_parent`: in a worker process, a daemon thread that polls every
  ``interval_s`` and ends the worker (``os._exit``) once the command's process is gone, e.g.
  killed with SIGKILL, which no handler sees: once that process no longer exists, or once the
  worker's own parent (the command's process, or the fork server between them) has ended.
  Chosen over Linux's ``prctl(PR_SET_PDEATHSIG)``: portable, and PDEATHSIG fires when the
  *thread* that started the worker exits, which in a process pool need not be the main thread.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

__all__ = [
    "STOP_SIGNALS",
    "ResumableStop",
    "StopRequested",
    "deferred",
    "end_process",
    "exit_status",
    "handling",
    "resumable",
    "signal_name",
    "take_pending",
    "watch_parent",
]

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that stop a command cleanly."""


class StopRequested(KeyboardInterrupt):
    """A stop signal arrived. ``signum``: its number; ``exit_status``: 128 + ``signum``.

    Parameters
    ----------
    signum : int
        The signal's number (kept as ``signum``).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
        self.exit_status = 128 + signum


class ResumableStop(StopRequested):
    """A stop (a signal, or a plain Ctrl-C: SIGINT) that ended a campaign or a tuning whose
    work so far is kept in the folder ``out`` for ``--resume``; ``kept``: the runs stored
    there [-] (None: not known).

    Parameters
    ----------
    signum : int
        The signal's number.
    out : Path
        The output folder.
    kept : int or None
        The runs (or trials) stored there [-].
    """

    def __init__(self, signum: int, out: Path, kept: int | None = None) -> None:
        super().__init__(signum)
        self.out = out
        self.kept = kept


def resumable(exc: BaseException, out: Path, kept: int | None = None) -> ResumableStop:
    """``exc`` (a :class:`StopRequested` or a plain KeyboardInterrupt) as a
    :class:`ResumableStop` of the folder ``out``.

    Parameters
    ----------
    exc : BaseException
        The stop (its ``signum``; SIGINT for a plain KeyboardInterrupt).
    out : Path
        The output folder kept for ``--resume``.
    kept : int or None
        The runs stored there [-].

    Returns
    -------
    ResumableStop
        The stop to raise.
    """
    return ResumableStop(getattr(exc, "signum", signal.SIGINT), out, kept)


class _State:
    stopping = False
    deferring = 0
    pending: int | None = None


_state = _State()


def _handler(signum: int, _frame: object) -> None:
    if _state.stopping:
        return  # already stopping: let the cleanup finish
    if _state.deferring:
        if _state.pending is None:
            _state.pending = signum
        return
    _state.stopping = True
    raise StopRequested(signum)


@contextlib.contextmanager
def handling() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP raise :class:`StopRequested` inside the block.

    The previous handlers are restored at the end. Outside the main thread (where Python
    cannot set handlers) the block runs unchanged.

    Yields
    ------
    None
        Once, with the handlers installed.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    _state.stopping, _state.deferring, _state.pending = False, 0, None
    for s in STOP_SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)
        _state.stopping, _state.deferring, _state.pending = False, 0, None


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A block a stop signal does not interrupt; one received inside is raised at its end.

    Yields
    ------
    None
        Once; the first signal received meanwhile is raised as :class:`StopRequested` when
        the outermost deferred block ends.
    """
    _state.deferring += 1
    try:
        yield
    finally:
        _state.deferring -= 1
    if not _state.deferring and _state.pending is not None and not _state.stopping:
        signum, _state.pending = _state.pending, None
        _state.stopping = True
        raise StopRequested(signum)


def exit_status(exc: BaseException) -> int:
    """128 + the signal number of a :class:`StopRequested`; 130 (SIGINT) for a plain Ctrl-C.

    Parameters
    ----------
    exc : BaseException
        A stop.

    Returns
    -------
    int
        The command's exit status.
    """
    return getattr(exc, "exit_status", 128 + signal.SIGINT)


def signal_name(exc: BaseException) -> str:
    """``SIGTERM``, ``SIGHUP``, … of a :class:`StopRequested`; ``SIGINT`` for a plain Ctrl-C.

    Parameters
    ----------
    exc : BaseException
        A stop.

    Returns
    -------
    str
        The signal's name.
    """
    return signal.Signals(getattr(exc, "signum", signal.SIGINT)).name


def take_pending() -> StopRequested | None:
    """The stop received inside a :func:`deferred` block that an exception is leaving, if any
    (the block then raises the exception, not the stop): for a caller whose failure the stop
    itself caused, such as a fork server killed by the same signal.

    Returns
    -------
    StopRequested or None
        The stop, now taken (it is not raised again), or None.
    """
    if _state.pending is None or _state.stopping:
        return None
    signum, _state.pending = _state.pending, None
    _state.stopping = True
    return StopRequested(signum)


def watch_parent(
    parent: int | None = None, interval_s: float = 0.5, exit_code: int = 1
) -> threading.Thread:
    """Start a daemon thread that ends this process once the process ``parent`` is gone.

    Parameters
    ----------
    parent : the command's process id as it knows it (``os.getpid()`` there), so that a
        parent that died before the worker got here is noticed too; it may be the parent's
        parent (a worker forked by multiprocessing's fork server, ``runs.run_pool``). None:
        ``os.getppid()`` now
    interval_s : polling period [s]; the worker ends within about this time of its parent
    exit_code : the status the worker ends with (nobody is left to read it)

    Returns
    -------
    threading.Thread
        The watching thread, started.
    """
    direct = os.getppid()
    if parent is None:
        parent = direct

    def alive() -> bool:
        if os.getppid() != direct:  # the parent ended: this process was handed to another
            return False
        if parent == direct:
            return True
        try:
            os.kill(parent, 0)  # signal 0: does the process exist?
        except ProcessLookupError:
            return False
        except PermissionError:  # it exists (another user's: not ours, but not gone)
            pass
        return True

    def watch() -> None:
        while alive():
            time.sleep(interval_s)
        os._exit(exit_code)

    thread = threading.Thread(target=watch, name="odin-sim-parent-watch", daemon=True)
    thread.start()
    return thread


def end_process(status: int) -> NoReturn:
    """End this process now with exit status ``status``: for a command whose work is done.

    Standard output and error are flushed and the exit handlers run (``atexit``:
    multiprocessing's, which reaps its helper processes, and the libraries'); what is skipped
    is the interpreter's teardown, which frees every module and object one by one: about 0.5 s
    of CPU time once numba, MuJoCo, Rerun and matplotlib are loaded (measured on this
    project's 2-core machine), paid by every command for nothing.

    Parameters
    ----------
    status : int
        The exit status.
    """
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):  # the command's output, and the handlers'
        with contextlib.suppress(Exception):  # a closed pipe (``odin-sim list | head``)
            stream.flush()
    os._exit(status)
