"""``odin-sim view``: open recordings in the Rerun viewer, native or served on 127.0.0.1."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from odin_sim.runs.errors import PROG, UserError, is_dir, is_file


def _rerun_executable() -> str:
    beside = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise UserError(
            f"the Rerun viewer ('rerun') was not found next to {sys.executable} or on PATH "
            "(it comes with the rerun-sdk package)"
        )
    return found


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _check_port(option: str, port: int) -> int:
    if not 0 <= port <= 65535:
        raise UserError(f"{option}: expected a port 0-65535, got {port}")
    if port == 0:
        return _free_port()
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            raise UserError(
                f"{option} {port}: port is in use on 127.0.0.1 (choose another, or 0 for a "
                "free one)"
            ) from None
    return port


def _wait_for_port(port: int, process: subprocess.Popen, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            return False
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.1)
    return False


def _stop_on_sigterm() -> Any:
    """Turn SIGTERM into KeyboardInterrupt (so the viewer child is stopped); the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(_signum: int, _frame: object) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)


def _view_files(path: Path) -> list[Path]:
    if is_dir(path):
        files = sorted(path.glob("*.rrd"))
        if not files:
            raise UserError(f"{path}: no .rrd recordings in this directory")
        return files
    if is_file(path):
        if path.suffix != ".rrd":
            raise UserError(f"{path}: expected a .rrd recording or a directory of them")
        return [path]
    raise UserError(f"{path}: no such file or directory (expected a .rrd recording)")


def view(path: Path, web: bool, port: int, web_viewer_port: int) -> int:
    """Open the recording(s) at ``path`` in the Rerun viewer; with ``web``, serve it on 127.0.0.1.

    Parameters
    ----------
    path : Path
        A ``.rrd`` recording, or a folder of them.
    web : bool
        Serve the web viewer instead of opening the native one.
    port : int
        The port Rerun serves the recordings on (web only; 0: a free one).
    web_viewer_port : int
        The web viewer's HTTP port (web only).

    Returns
    -------
    int
        The exit status: the viewer's, or 0 after Ctrl-C for the web viewer.

    Raises
    ------
    UserError
        No such recording, or a bad port.
    """
    files = [str(f) for f in _view_files(path)]
    rerun = _rerun_executable()
    if not web:
        code = subprocess.call([rerun, *files])
        if code != 0:
            no_display = os.name != "nt" and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            )
            hint = " (no display? try 'odin-sim view --web')" if no_display else ""
            print(f"{PROG}: the Rerun viewer exited with status {code}{hint}", file=sys.stderr)
        return code
    port = _check_port("--port", port)
    web_port = _check_port("--web-viewer-port", web_viewer_port)
    command = [
        rerun, "--serve-web", "--bind", "127.0.0.1", "--port", str(port),
        "--web-viewer-port", str(web_port), *files,
    ]  # fmt: skip
    # The venv's "rerun" is a Python wrapper that starts the real binary as its child: give
    # them a process group of their own and stop the whole group.
    process = subprocess.Popen(command, start_new_session=os.name == "posix")
    previous = _stop_on_sigterm()
    try:
        if not _wait_for_port(web_port, process, timeout_s=60.0):
            code = process.poll()
            print(f"{PROG}: the Rerun web viewer did not start (status {code})", file=sys.stderr)
            return code or 1
        url = f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port}%2Fproxy"
        print(f"Rerun web viewer: {url}", flush=True)
        print("serving on 127.0.0.1 only; press Ctrl-C to stop", flush=True)
        return process.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        _stop_process_group(process)


def _stop_process_group(process: subprocess.Popen) -> None:
    """Terminate ``process`` and, on POSIX, every process of its group (kill after 5 s)."""

    def send(sig: int) -> None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            if os.name == "posix":
                os.killpg(process.pid, sig)
            elif process.poll() is None:
                process.send_signal(sig)

    # While the leader is unreaped its pid names the group, so signalling the group is safe.
    if process.poll() is None:
        send(signal.SIGTERM)
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        send(signal.SIGKILL)
        process.wait()
