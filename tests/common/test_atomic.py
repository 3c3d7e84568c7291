"""common.atomic: whole files or none, the umask's file mode, staging folders that a later run
can prove abandoned, and a writer lock that a killed holder cannot leave stuck."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from odin_sim.common import atomic


@pytest.fixture
def umask_027():
    old = os.umask(0o027)
    yield 0o027
    os.umask(old)


def _mode(path: Path) -> int:
    return path.stat().st_mode & 0o777


def test_new_files_get_the_umask_mode_not_0600(tmp_path: Path, umask_027) -> None:
    atomic.write_text(tmp_path / "a.json", "{}\n")
    with atomic.atomic_path(tmp_path / "b.npz", suffix=".npz", durable=False) as tmp:
        np.savez(tmp, x=np.arange(3))
    for name in ("a.json", "b.npz"):
        assert _mode(tmp_path / name) == 0o666 & ~umask_027  # 0640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.npz"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "metrics.json"
    atomic.write_text(target, "old\n")
    with pytest.raises(RuntimeError, match="disk full"):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("disk full")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_commit_moves_the_staged_set(tmp_path: Path) -> None:
    staging = atomic.make_staging(tmp_path)
    assert staging.name.startswith(f"{atomic.STAGING_PREFIX}{os.getpid()}-")
    (staging / "a.rrd").write_text("a")
    (staging / "metrics.json").write_text("{}")
    written = atomic.commit_staging(staging, tmp_path, ["a.rrd", "metrics.json"])
    assert written == [tmp_path / "a.rrd", tmp_path / "metrics.json"]
    assert list(staging.iterdir()) == []


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_only_provably_abandoned_staging_folders_are_removed(tmp_path: Path) -> None:
    live = atomic.make_staging(tmp_path)  # ours, alive
    start = atomic.process_start_time(os.getpid())
    dead = tmp_path / f"{atomic.STAGING_PREFIX}{_dead_pid()}-123-abc"
    reused = tmp_path / f"{atomic.STAGING_PREFIX}{os.getpid()}-{start + 1}-abc"  # pid reused
    unknown = tmp_path / f"{atomic.STAGING_PREFIX}0123456789abcdef"  # old format: no owner
    for folder in (dead, reused, unknown):
        folder.mkdir()
        (folder / "x.rrd").write_text("partial")
    removed = atomic.clean_abandoned_staging(tmp_path)
    assert sorted(removed) == sorted([dead, reused])
    assert live.is_dir() and unknown.is_dir() and not dead.exists() and not reused.exists()


HOLD = """
import sys, time
from odin_sim.common import atomic
with atomic.output_lock(sys.argv[1]):
    print("locked", flush=True)
    time.sleep(60)
"""


def test_the_lock_refuses_a_second_writer_and_dies_with_its_holder(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "locked"  # type: ignore[union-attr]
        with pytest.raises(atomic.FolderBusyError) as caught:
            with atomic.output_lock(tmp_path):
                pass
        assert caught.value.holder == holder.pid and str(holder.pid) in str(caught.value)
        holder.send_signal(signal.SIGKILL)  # no cleanup at all
        holder.wait(timeout=10)
    finally:
        holder.kill()
    deadline = time.monotonic() + 5.0
    while True:
        try:
            with atomic.output_lock(tmp_path):
                break
        except atomic.FolderBusyError:
            assert time.monotonic() < deadline, "the killed holder's lock stayed"
            time.sleep(0.05)
    assert not (tmp_path / atomic.LOCK_NAME).exists()  # released and removed
