"""``compare``'s fork server started before the command's imports (runs.fork_server,
runs.launch): which command lines start it, and that the entry point starts it before numba."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from odin_sim.runs import fork_server


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["compare", "paper-constant"], False),
        (["compare", "paper-constant", "--figures"], True),
        (["compare", "paper-constant", "-j", "2", "--figures"], True),
        (["compare", "paper-constant", "--jobs=3"], False),
        (["compare", "paper-constant", "-c", "smc", "-c", "stsmc"], False),
        (["compare", "paper-constant", "-j", "1"], None),
        (["compare", "paper-constant", "-j1", "--figures"], None),
        (["compare", "paper-constant", "--jobs", "1"], None),
        (["compare", "paper-constant", "--jobs=1"], None),
        (["compare", "paper-constant", "-c", "smc"], None),
        (["compare", "paper-constant", "--controller=smc"], None),
        (["compare", "paper-constant", "-j", "two"], None),
        (["compare", "--help"], None),
        (["run", "paper-constant", "-c", "smc"], None),
        (["list"], None),
        ([], None),
    ],
)
def test_a_pool_is_expected_only_for_a_compare_with_two_workers(
    argv: list[str], expected: bool | None
) -> None:
    assert fork_server.pool_expected(argv, cpus=2) is expected


def test_one_cpu_runs_in_the_command_process() -> None:
    assert fork_server.pool_expected(["compare", "paper-constant"], cpus=1) is None


def test_the_preload_names_the_figure_modules_only_with_figures() -> None:
    assert fork_server.preload(False) == list(fork_server.WORKER_MODULES)
    assert fork_server.preload(True) == [*fork_server.WORKER_MODULES, *fork_server.FIGURE_MODULES]


def test_the_server_names_what_the_figures_and_the_cli_name() -> None:
    """runs.fork_server and runs.launch restate two names so as to import nothing heavy: the
    figure module's drawing imports, and the command's name in messages."""
    from odin_sim.runs import launch
    from odin_sim.runs.errors import PROG
    from odin_sim.runs.outputs.figures import DRAWING_MODULES

    assert fork_server.FIGURE_MODULES == ("odin_sim.runs.outputs.figures", *DRAWING_MODULES)
    assert launch.PROG == PROG


CODE = """
import sys
from multiprocessing import forkserver
import odin_sim.runs.launch  # the entry point's module
from odin_sim.runs import fork_server
before = sorted(m for m in ("numba", "mujoco", "numpy") if m in sys.modules)
started = fork_server.start_early(sys.argv[1:])
print(before, started, forkserver._forkserver._forkserver_pid is not None)
"""


@pytest.mark.parametrize(
    ("argv", "server"),
    [(["compare", "paper-constant", "--figures"], True), (["list"], False)],
)
def test_the_entry_point_starts_the_server_before_importing_numba(
    argv: list[str], server: bool
) -> None:
    done = subprocess.run([sys.executable, "-c", CODE, *argv], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["[]", str(server), str(server)]


@pytest.mark.parametrize("after_s", [0.0, 0.4, 1.0, 2.0])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=["SIGINT", "SIGTERM", "SIGHUP"])  # fmt: skip
def test_a_stop_to_the_process_group_during_the_start_up_is_one_line(
    signum: signal.Signals, after_s: float, tmp_path
) -> None:
    """Ctrl-C, or SIGTERM or SIGHUP, to the terminal's process group (the command, its fork
    server, multiprocessing's resource tracker, the workers) while they import and the pool
    forks its workers, before and after the CLI handles stops itself: exit 128 + the signal,
    the CLI's one line, no traceback from any process, no output."""
    command = Path(sys.executable).parent / "odin-sim"
    argv = [str(command), "compare", "paper-constant", "--figures", "--out", str(tmp_path)]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not psutil.Process(process.pid).children():  # the helper processes start
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.005)
        time.sleep(after_s)
        os.killpg(process.pid, signum)
        _, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 128 + signum, err
    assert "Traceback" not in err, err
    assert f"odin-sim: interrupted ({signum.name}); no output was written" in err
    assert not list(tmp_path.iterdir())


RERUN_WHILE_THE_POOL_STARTS = """
import json, sys, threading
from odin_sim.runs import comparison
real = comparison.RunPool.__init__
seen = []
def init(self, *args, **kwargs):
    seen.append((sorted(t.name for t in threading.enumerate()), "rerun" in sys.modules))
    real(self, *args, **kwargs)
    seen.append("rerun" in sys.modules)
comparison.RunPool.__init__ = init
comparison.compare("paper-constant", ["smc", "stsmc"], sys.argv[1], jobs=2,
                   overrides=["duration_s=3", "current.window.start_s=1",
                              "current.window.end_s=2.5", "current.window.ramp_s=0.2"])
print(json.dumps(seen))
"""


def test_rerun_is_imported_by_a_thread_while_the_pool_waits_for_the_server(
    tmp_path: Path,
) -> None:
    """The recordings' import (Rerun's SDK) starts in a thread before ``RunPool`` waits for the
    fork server's imports, and is not what the command imports after it (on a busy core)."""
    done = subprocess.run([sys.executable, "-c", RERUN_WHILE_THE_POOL_STARTS, str(tmp_path)],
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    threads, imported_before = json.loads(done.stdout)[0]
    assert "import odin_sim.runs.outputs.recording" in threads
    assert not imported_before
