"""Hard stops and long missions through the real command (subprocesses): SIGTERM and SIGHUP
like Ctrl-C, workers that die with a SIGKILLed parent, abandoned staging folders cleaned by
the next run, one writer per output folder, over-long runs rejected before anything runs."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from collections import namedtuple
from pathlib import Path

import pytest

from odin_sim.common import atomic
from odin_sim.runs import cli, comparison

# The window moved inside short runs (every shipped scenario has one).
WINDOW = [
    "--set", "current.window.start_s=1",
    "--set", "current.window.end_s=2.5",
    "--set", "current.window.ramp_s=0.2",
]  # fmt: skip
# Long enough that a compare is still running when the signal comes (~1 s of CPU per 100 s).
LONG = ["--set", "duration_s=900", *WINDOW]
SHORT = ["--set", "duration_s=3", *WINDOW]
CLI = (sys.executable, "-m", "odin_sim.runs.cli")
OUTPUTS = ["comparison.rrd", "metrics.json", "smc.rrd", "fuzzy_smc.rrd", "stsmc.rrd"]

Proc = namedtuple("Proc", "pid start cmdline")


def _processes() -> dict[int, tuple[int, str]]:
    """pid -> (parent pid, command line), from /proc."""
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        fields = stat.rpartition(")")[2].split()
        if fields[0] != "Z":
            table[int(entry.name)] = (int(fields[1]), cmdline)
    return table


def _descendants(root: int) -> list[Proc]:
    table = _processes()
    found, frontier = [], [root]
    while frontier:
        parent = frontier.pop()
        for pid, (ppid, cmdline) in table.items():
            if ppid == parent:
                start = atomic.process_start_time(pid)
                if start is not None:
                    found.append(Proc(pid, start, cmdline))
                    frontier.append(pid)
    return found


def _alive(procs: list[Proc]) -> list[Proc]:
    return [p for p in procs if atomic.process_start_time(p.pid) == p.start]


def _compare(out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [*CLI, "compare", "station-keeping", "--jobs", "2", "-q", "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: the test can always clean it up
    )


def _staging(out: Path) -> list[Path]:
    if not out.is_dir():
        return []
    return [p for p in out.iterdir() if p.name.startswith(atomic.STAGING_PREFIX)]


def _pool_workers(root: int) -> list[Proc]:
    """The pool's workers among ``root``'s descendants: spawned ones, or those forked by
    multiprocessing's fork server (runs.run_pool: the server's command line, and the server
    as their parent)."""
    table = _processes()
    server = "multiprocessing.forkserver"
    return [
        p for p in _descendants(root)
        if "spawn_main" in p.cmdline
        or (server in p.cmdline and server in table.get(table.get(p.pid, (0, ""))[0], (0, ""))[1])
    ]  # fmt: skip


def _wait_for_workers(process: subprocess.Popen, out: Path, timeout_s: float = 90) -> list[Proc]:
    """Wait until the compare has its staging folder and two pool workers running."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        workers = _pool_workers(process.pid)
        if len(workers) >= 2 and _staging(out):
            return workers
        time.sleep(0.1)
    pytest.fail("the compare never started its workers")


def _kill_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait(timeout=30)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_sigterm_and_sighup_stop_like_ctrl_c(tmp_path: Path, signum: int) -> None:
    out = tmp_path / "out"
    process = _compare(out, *LONG)
    try:
        _wait_for_workers(process, out)
        children = _descendants(process.pid)
        process.send_signal(signum)
        _, err = process.communicate(timeout=30)
        stopped = time.monotonic()
        while _alive(children) and time.monotonic() < stopped + 5.0:
            time.sleep(0.1)
        assert not _alive(children), _alive(children)
    finally:
        _kill_group(process)
    assert process.returncode == 128 + signum, err
    name = signal.Signals(signum).name
    assert err.strip().splitlines()[-1] == f"odin-sim: interrupted ({name}); no output was written"
    assert "Traceback" not in err
    assert not out.exists()  # created by the run, so removed with its staging folder


def test_sigkill_of_the_parent_ends_its_workers_and_the_next_run_cleans_up(
    tmp_path: Path,
) -> None:
    out = tmp_path / "out"
    process = _compare(out, *LONG)
    try:
        workers = _wait_for_workers(process, out)
        abandoned = _staging(out)
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
        killed = time.monotonic()
        while _alive(workers) and time.monotonic() < killed + 10.0:
            time.sleep(0.1)
        assert not _alive(workers), _alive(workers)
    finally:
        _kill_group(process)
    assert len(abandoned) == 1 and abandoned[0].is_dir()  # SIGKILL: no cleanup ran
    # a live writer's staging folder (this test's own pid and start time) must survive
    live = out / f"{atomic.STAGING_PREFIX}{os.getpid()}-{atomic.process_start_time(os.getpid())}-1"
    live.mkdir()
    done = subprocess.run(
        [*CLI, "run", "station-keeping", "-c", "smc", "-q", "--out", str(out), *SHORT],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 0, done.stderr
    assert not abandoned[0].exists() and live.is_dir()
    assert _staging(out) == [live]


def test_a_second_writer_to_the_same_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = _compare(out, "--seed", "5", "--set", "duration_s=300", *WINDOW)
    try:
        _wait_for_workers(first, out)
        second = subprocess.run(
            [
                *CLI,
                "compare",
                "station-keeping",
                "-q",
                "-j",
                "1",
                "--seed",
                "6",
                "--out",
                out,
                *SHORT,
            ],
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert first.poll() is None, "the first writer ended before the second started"
        _, first_err = first.communicate(timeout=300)
    finally:
        _kill_group(first)
    assert second.returncode == 2, second.stderr
    lines = second.stderr.splitlines()
    assert len(lines) == 1 and "is writing results here" in lines[0], second.stderr
    assert str(first.pid) in lines[0]
    assert first.returncode == 0, first_err
    # the set is the first writer's, whole
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "comparison.rrd",
            "metrics.json",
            "smc.rrd",
            "fuzzy_smc.rrd",
            "stsmc.rrd",
            "region_stsmc.rrd",
        ]
    )
    meta = json.loads((out / "metrics.json").read_text())["meta"]
    assert meta["seed"] == 5 and meta["duration_s"] == 300


def _limit_memory() -> None:
    # 4 GB of address space: an attempt to allocate for 1e12 s fails at once instead of
    # swapping the machine (the run must not get that far at all)
    resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))


def test_an_over_long_duration_exits_2_before_anything_runs(tmp_path: Path) -> None:
    out = tmp_path / "out"
    for override in ("duration_s=1e12", "duration_s=1.1e6"):
        started = time.monotonic()
        done = subprocess.run(
            [*CLI, "compare", "paper-constant", "--set", override, "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=120,
            preexec_fn=_limit_memory,
        )
        assert done.returncode == 2, done.stderr
        lines = done.stderr.splitlines()
        assert len(lines) == 1 and "duration_s: expected at most 1e+09 physics steps" in lines[0]
        assert "Traceback" not in done.stderr and not out.exists()
        assert time.monotonic() - started < 60


def test_recordings_larger_than_the_free_disk_exit_2(
    tmp_path: Path, monkeypatch, capsys, user_error
):
    def forbidden(*_args, **_kwargs):
        raise AssertionError("a run started although the output cannot fit")

    monkeypatch.setattr(comparison, "_run_closed_loop", forbidden)
    Usage = namedtuple("Usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: Usage(10**9, 10**9 - 10**6, 10**6))
    out = tmp_path / "out"
    line = user_error(["compare", "station-keeping", "--out", str(out)], out)
    assert "duration_s: the recordings would take about" in line and "0.001 GB free" in line
    # the same scenario fits when the disk has room
    monkeypatch.setattr(shutil, "disk_usage", lambda _p: Usage(10**12, 0, 10**12))
    assert cli.main(["compare", "station-keeping", "--jobs", "1", "-q", "--out", str(out)]) == 1
    assert "a run started although the output cannot fit" in capsys.readouterr().err
