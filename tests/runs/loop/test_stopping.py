"""runs.stopping: which signals stop, with which status, what defers them (in one process);
when a worker ends with the process it watches (in subprocesses)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from odin_sim.runs import stopping


def _deliver(signum: int) -> None:
    os.kill(os.getpid(), signum)
    time.sleep(0.05)  # the handler runs at the next bytecode of the main thread


@pytest.mark.parametrize(
    ("signum", "status"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130)]
)
def test_a_stop_signal_raises_a_keyboard_interrupt_with_128_plus_n(signum, status) -> None:
    before = signal.getsignal(signum)
    with pytest.raises(KeyboardInterrupt) as caught:
        with stopping.handling():
            _deliver(signum)
    assert stopping.exit_status(caught.value) == status
    assert stopping.signal_name(caught.value) == signal.Signals(signum).name
    assert signal.getsignal(signum) is before  # restored


def test_a_second_signal_does_not_cut_the_cleanup_short() -> None:
    cleaned = False
    with pytest.raises(stopping.StopRequested) as caught:
        with stopping.handling():
            try:
                _deliver(signal.SIGTERM)
            finally:
                _deliver(signal.SIGHUP)  # during the cleanup: ignored
                cleaned = True
    assert cleaned and caught.value.signum == signal.SIGTERM


def test_a_signal_inside_deferred_waits_for_its_end() -> None:
    steps = []
    with pytest.raises(stopping.StopRequested) as caught:
        with stopping.handling():
            with stopping.deferred():
                _deliver(signal.SIGTERM)
                steps.append("moved every file")
            steps.append("after")
    assert steps == ["moved every file"] and caught.value.exit_status == 143


def test_plain_ctrl_c_is_130() -> None:
    assert stopping.exit_status(KeyboardInterrupt()) == 130


_WATCHER = (
    "import sys, time\n"
    "from odin_sim.runs import stopping\n"
    "stopping.watch_parent(int(sys.argv[1]), interval_s=0.05)\n"
    "print('watching', flush=True)\n"
    "time.sleep(60)\n"
)


def _ends_within(process: subprocess.Popen, seconds: float) -> bool:
    try:
        process.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        return False
    return True


def test_a_worker_ends_when_the_process_it_watches_ends_though_its_parent_lives() -> None:
    """A fork server's worker watches the command's process, its grandparent (runs.run_pool)."""
    watched = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    worker = subprocess.Popen([sys.executable, "-c", _WATCHER, str(watched.pid)],
                              stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert worker.stdout is not None and worker.stdout.readline() == "watching\n"
        assert not _ends_within(worker, 0.5)  # its parent (this test) and the watched live
        watched.kill()
        watched.wait()
        assert _ends_within(worker, 10.0)
    finally:
        for process in (watched, worker):
            process.kill()
            process.wait()


def test_a_worker_ends_when_its_parent_ends_though_the_watched_process_lives() -> None:
    """The fork server gone (the command's process a zombie, or the server killed alone)."""
    middle = subprocess.Popen(
        [sys.executable, "-c",
         "import subprocess, sys, time\n"
         f"w = subprocess.Popen([sys.executable, '-c', {_WATCHER!r}, '{os.getpid()}'])\n"
         "print(w.pid, flush=True)\n"
         "time.sleep(60)\n"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert middle.stdout is not None
    worker = int(middle.stdout.readline())
    try:
        assert middle.stdout.readline() == "watching\n"  # the worker's (it shares the pipe)
        time.sleep(0.5)
        assert _alive(worker)
        middle.kill()
        middle.wait()
        deadline = time.monotonic() + 10.0
        while _alive(worker) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(worker)
    finally:
        middle.kill()
        middle.wait()
        if _alive(worker):
            os.kill(worker, signal.SIGKILL)


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (not a zombie, nor gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_end_process_flushes_runs_the_exit_handlers_and_ends_with_the_status() -> None:
    code = (
        "import atexit, sys\n"
        "atexit.register(lambda: print('exit handler ran'))\n"  # first: it runs last
        "from odin_sim.runs import stopping\n"
        "print('x' * 100000)\n"  # more than a pipe's buffer: flushed by end_process, not lost
        "sys.stderr.write('to stderr')\n"
        "stopping.end_process(3)\n"
        "print('never')\n"
    )
    buffered = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, env=buffered)  # fmt: skip
    assert done.returncode == 3, done.stderr
    assert done.stdout == "x" * 100000 + "\nexit handler ran\n"
    assert done.stderr == "to stderr"
