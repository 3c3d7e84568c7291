"""Keep numba's on-disk cache of the compiled kernels in step with their source.

numba checks only the timestamp of the file a cached function is defined in. The closed loop
compiles the hydro forces, the controllers and the allocation into itself, so after an edit to
one of those files it would keep running stale machine code. The cache therefore lives in a
folder named after a hash of every file that holds a kernel: any edit gives a new folder.
``NUMBA_CACHE_DIR``, when set, wins.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_ROOT = Path(__file__).resolve().parent.parent
KERNEL_SOURCES = ("hydro", "control", "sensing", "runs/closed_loop.py")
"""Files (or folders of ``*.py`` files) whose kernels may be compiled into one another."""


def source_digest(root: Path = _ROOT) -> str:
    """SHA-256 of the kernel sources' paths and contents."""
    digest = hashlib.sha256()
    for entry in KERNEL_SOURCES:
        path = root / entry
        files = sorted(path.glob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(str(file.relative_to(root)).encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()


def configure() -> None:
    """Point numba's cache at ``$XDG_CACHE_HOME/odin-sim/numba/<digest>`` (before any kernel)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    numba.config.CACHE_DIR = str(base / "odin-sim" / "numba" / source_digest()[:16])


configure()
