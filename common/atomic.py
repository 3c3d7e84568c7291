"""Atomic output: files replaced in one step, staged result folders, one writer per folder.

hydro is the lowest layer that writes files (the fuzzy surface cache in control, the results
in runs), so the helpers live here, for every command (``run``, ``compare``, ``sweep``, …):

- :func:`atomic_path` / :func:`write_text` / :func:`write_bytes`: a file appears complete or
  not at all. The data go to a hidden temporary name beside the target (same file system),
  are flushed to disk (``fsync``, if ``durable``) and renamed over the target with
  ``os.replace``; the folder is then synced so the rename survives a power cut. The
  temporary file is created with mode 0666 filtered by the umask, like any new file (not
  ``tempfile.mkstemp``'s 0600, which the rename would keep).
- :func:`make_staging`, :func:`commit_staging`, :func:`clean_abandoned_staging`: a result set
  is written into ``<out>/.odin-sim-staging-<pid>-<start>-<random>`` and moved into ``out``
  when it is complete. The name carries the owner's process id and its start time (clock
  ticks since boot, from ``/proc/<pid>/stat``), so a later run can prove a staging folder
  abandoned (its owner is gone, or the pid now belongs to another process) and remove it,
  while leaving a live writer's folder alone.
- :func:`output_lock`: one writer per output folder. An exclusive ``flock`` on
  ``<out>/.odin-sim.lock``, taken without waiting; the kernel releases it when the holder
  exits in any way (also ``SIGKILL``), so a crashed writer cannot leave it stuck.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

__all__ = [
    "LOCK_NAME",
    "STAGING_PREFIX",
    "FolderBusyError",
    "atomic_path",
    "clean_abandoned_staging",
    "commit_staging",
    "make_staging",
    "output_lock",
    "process_start_time",
    "write_bytes",
    "write_text",
]

STAGING_PREFIX = ".odin-sim-staging-"
"""Name prefix of staging folders inside an output folder."""

LOCK_NAME = ".odin-sim.lock"
"""Name of the lock file inside an output folder."""

_STAGING_NAME = re.compile(rf"^{re.escape(STAGING_PREFIX)}(\d+)-(\d+)-[0-9a-f]+$")


# --------------------------------------------------------------------------- files


def _fsync_path(path: Path, directory: bool = False) -> None:
    flags = os.O_RDONLY | (os.O_DIRECTORY if directory else 0)
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _temporary_name(path: Path, suffix: str) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.part{suffix}")


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike[str], *, suffix: str = "", durable: bool = True
) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` on success.

    On any exception (also KeyboardInterrupt) the temporary file is removed and ``path`` is
    left as it was.

    Parameters
    ----------
    path : the file to create or replace
    suffix : ending of the temporary name, for writers that insist on one (``np.savez``
        appends ``.npz`` to a name without it)
    durable : fsync the file before the rename and the folder after it (results); False
        for caches, where a lost file is only rebuilt

    Yields
    ------
    Path
        ``.<name>.<pid>-<random>.part<suffix>`` in ``path``'s folder, not yet created: the
        caller writes it, and it becomes ``path`` when the block ends without an exception.
    """
    target = Path(path)
    tmp = _temporary_name(target, suffix)
    try:
        yield tmp
        if durable:
            _fsync_path(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    if durable:
        with contextlib.suppress(OSError):  # some file systems cannot sync a folder
            _fsync_path(target.parent, directory=True)


def write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = True) -> None:
    """Create or replace ``path`` with ``data`` atomically (mode 0666 & ~umask).

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder must exist).
    data : bytes
        Its whole content.
    durable : bool
        fsync the file and its folder (:func:`atomic_path`); False for caches.
    """
    with atomic_path(path, durable=durable) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as f:
            f.write(data)


def write_text(path: str | os.PathLike[str], text: str, *, durable: bool = True) -> None:
    """Create or replace ``path`` with ``text`` (UTF-8) atomically (mode 0666 & ~umask).

    Parameters
    ----------
    path : str or os.PathLike
        The file (its folder must exist).
    text : str
        Its whole content, written as UTF-8.
    durable : bool
        fsync the file and its folder (:func:`atomic_path`); False for caches.
    """
    write_bytes(path, text.encode("utf-8"), durable=durable)


# --------------------------------------------------------------------------- staging


def process_start_time(pid: int) -> int | None:
    """Start time of process ``pid`` [clock ticks since boot], None if it does not exist.

    Read from ``/proc/<pid>/stat`` (Linux); elsewhere 0 for a live process (the pid alone
    then identifies the owner).

    Parameters
    ----------
    pid : int
        A process id.

    Returns
    -------
    int or None
        Field 22 of ``/proc/<pid>/stat`` [clock ticks since boot]; 0 for a live process
        whose start cannot be read; None for no such process, or a zombie.
    """
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return None
    except OSError:
        text = ""
    if text:
        fields = text.rpartition(")")[2].split()
        # fields[0] is field 3 (state); starttime is field 22
        if fields and fields[0] != "Z":
            return int(fields[19])
        return None  # a zombie has finished
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return 0


def make_staging(out: str | os.PathLike[str]) -> Path:
    """Create and return a new staging folder inside ``out`` (which must exist).

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.

    Returns
    -------
    Path
        ``out/<STAGING_PREFIX><pid>-<start>-<random>``, new and empty: its name records the
        owner process (:func:`is_abandoned`).
    """
    pid = os.getpid()
    start = process_start_time(pid) or 0
    staging = Path(out) / f"{STAGING_PREFIX}{pid}-{start}-{uuid.uuid4().hex}"
    staging.mkdir()
    return staging


def commit_staging(staging: Path, out: str | os.PathLike[str], names: Iterable[str]) -> list[Path]:
    """Move ``staging/<name>`` to ``out/<name>`` for each name (sub-folders must exist in
    ``out``); the folder is synced after the moves.

    Parameters
    ----------
    staging : Path
        The staging folder (:func:`make_staging`), on the same file system as ``out``.
    out : str or os.PathLike
        The output folder.
    names : Iterable[str]
        Relative names of the files to move, each replacing ``out/<name>`` atomically.

    Returns
    -------
    list[Path]
        The paths written, ``out/<name>``, in order.
    """
    out = Path(out)
    written = []
    for name in names:
        os.replace(staging / name, out / name)
        written.append(out / name)
    with contextlib.suppress(OSError):
        _fsync_path(out, directory=True)
    return written


def _staging_owner(name: str) -> tuple[int, int] | None:
    match = _STAGING_NAME.match(name)
    return (int(match.group(1)), int(match.group(2))) if match else None


def is_abandoned(staging: Path) -> bool:
    """True if ``staging``'s owner process is provably gone (dead, or its pid reused).

    Parameters
    ----------
    staging : Path
        A staging folder; its name carries the owner's pid and start time.

    Returns
    -------
    bool
        False when it cannot be proved (a name of another format, a live owner, an unknown
        start time).
    """
    owner = _staging_owner(staging.name)
    if owner is None:
        return False  # not ours, or an older format without an owner: cannot prove it
    pid, start = owner
    now = process_start_time(pid)
    return now is None or (start != 0 and now != 0 and now != start)


def clean_abandoned_staging(out: str | os.PathLike[str]) -> list[Path]:
    """Remove the staging folders in ``out`` whose owner is provably gone; return them.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder (missing or not a folder: nothing is removed).

    Returns
    -------
    list[Path]
        The folders removed.
    """
    removed = []
    with contextlib.suppress(FileNotFoundError, NotADirectoryError):
        for entry in Path(out).iterdir():
            if entry.name.startswith(STAGING_PREFIX) and entry.is_dir() and is_abandoned(entry):
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(entry)
    return removed


# --------------------------------------------------------------------------- lock


class FolderBusyError(OSError):
    """Another process holds the output folder's lock.

    Parameters
    ----------
    folder : the output folder
    holder : process id written by the holder into the lock file, or None if unknown

    Each is kept as the attribute of the same name; ``str()`` is one line naming both.
    """

    def __init__(self, folder: Path, holder: int | None) -> None:
        self.folder = folder
        self.holder = holder
        who = f"process {holder}" if holder else "another process"
        super().__init__(errno.EBUSY, f"{folder}: {who} is writing results here (lock {LOCK_NAME})")

    def __str__(self) -> str:
        return str(self.strerror)


def _same_file(fd: int, path: Path) -> bool:
    try:
        here = os.stat(path)
    except FileNotFoundError:
        return False
    mine = os.fstat(fd)
    return (mine.st_dev, mine.st_ino) == (here.st_dev, here.st_ino)


@contextlib.contextmanager
def output_lock(out: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold ``out``'s exclusive writer lock for the block (``out`` must exist).

    The lock file is removed when the block ends, so a folder gains nothing from it (a
    writer killed with SIGKILL leaves an unlocked, empty lock file that the next writer takes
    over). A lock taken on a file that its holder removed meanwhile is retaken on the new one.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.

    Yields
    ------
    Path
        The lock file, ``out/<LOCK_NAME>``, holding this process's id while the block runs.

    Raises
    ------
    FolderBusyError : another process holds it; nothing is waited for
    """
    path = Path(out) / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            os.close(fd)
            raise FolderBusyError(Path(out), int(holder) if holder.isdigit() else None) from None
        if _same_file(fd, path):
            break
        os.close(fd)  # the previous holder removed this file after we opened it: again
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        with contextlib.suppress(OSError):
            path.unlink()  # while still locked: a waiting opener sees a removed file
        os.close(fd)  # releases the lock
