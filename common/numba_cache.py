"""Keep numba's on-disk cache of the compiled kernels in step with their source.

numba checks only the timestamp of the file a cached function is defined in. The closed loop
compiles the hydro forces, the controllers and the allocation into itself, so after an edit to
one of those files it would keep running stale machine code. The cache therefore lives in a
folder named after a hash of every file that holds a kernel: any edit gives a new folder.

Where (:func:`cache_folder`): ``$NUMBA_CACHE_DIR/odin-sim-<digest>`` when ``NUMBA_CACHE_DIR``
is set (the variable chooses the place, the digest still keys it), else
``$XDG_CACHE_HOME/odin-sim/numba/<digest>`` (``~/.cache`` when unset). The folder is created
and a file written in it before any kernel compiles. If that fails, numba would silently fall
back to ``__pycache__`` folders beside the sources (inside site-packages), keyed by timestamps
only; instead the cache moves to ``<temp>/odin-sim-numba-<user>/<digest>`` with a
``RuntimeWarning`` that names both folders, and if that fails too, importing the package
raises ``RuntimeError`` saying which folders were tried and how to choose one.
"""

from __future__ import annotations

import getpass
import hashlib
import os
import tempfile
import uuid
import warnings
from collections.abc import Mapping
from pathlib import Path

import numba

_ROOT = Path(__file__).resolve().parent.parent
KERNEL_SOURCES = ("common", "hydro", "hydro/sensing", "control", "runs/loop", "envs")
"""Files (or folders of ``*.py`` files) whose kernels may be compiled into one another."""
DIGEST_LENGTH = 16
"""Hex digits of the source digest in the folder name."""


def source_digest(root: Path = _ROOT) -> str:
    """SHA-256 of the kernel sources' paths and contents.

    Parameters
    ----------
    root : Path
        The folder that holds :data:`KERNEL_SOURCES` (the installed package's).

    Returns
    -------
    str
        64 hex digits over each file's relative path and bytes, in sorted order.
    """
    digest = hashlib.sha256()
    for entry in KERNEL_SOURCES:
        path = root / entry
        files = sorted(path.glob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(str(file.relative_to(root)).encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()


def preferred_folder(environ: Mapping[str, str], digest: str) -> Path:
    """The cache folder the environment asks for, keyed by ``digest`` (not yet checked).

    Parameters
    ----------
    environ : Mapping[str, str]
        The environment: ``NUMBA_CACHE_DIR``, else ``XDG_CACHE_HOME``, else ``~/.cache``.
    digest : str
        :func:`source_digest`; its first :data:`DIGEST_LENGTH` digits name the folder.

    Returns
    -------
    Path
        ``$NUMBA_CACHE_DIR/odin-sim-<key>``, or ``<cache home>/odin-sim/numba/<key>``.
    """
    key = digest[:DIGEST_LENGTH]
    if environ.get("NUMBA_CACHE_DIR"):
        return Path(environ["NUMBA_CACHE_DIR"]) / f"odin-sim-{key}"
    base = Path(environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "odin-sim" / "numba" / key


def fallback_folder(digest: str) -> Path:
    """``<temp>/odin-sim-numba-<user>/<digest>``: per user, keyed by the digest.

    Parameters
    ----------
    digest : str
        :func:`source_digest`; its first :data:`DIGEST_LENGTH` digits name the folder.

    Returns
    -------
    Path
        The folder under ``tempfile.gettempdir()`` (the user's name, else uid).
    """
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"odin-sim-numba-{user}" / digest[:DIGEST_LENGTH]


def _writable(folder: Path) -> bool:
    """Create ``folder`` and write and remove a probe file in it; False on any OSError."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError:
        return False
    return True


def cache_folder(environ: Mapping[str, str] | None = None, digest: str | None = None) -> Path:
    """A writable cache folder keyed by the kernel sources' digest (see the module docstring).

    Parameters
    ----------
    environ : Mapping[str, str] or None
        The environment to read (None: ``os.environ``).
    digest : str or None
        The sources' digest (None: :func:`source_digest` of the package).

    Returns
    -------
    Path
        :func:`preferred_folder`, or, with a ``RuntimeWarning``, :func:`fallback_folder`;
        created, and written to once.

    Raises
    ------
    RuntimeError
        When neither can be created and written.
    """
    environ = os.environ if environ is None else environ
    digest = source_digest() if digest is None else digest
    preferred = preferred_folder(environ, digest)
    if _writable(preferred):
        return preferred
    fallback = fallback_folder(digest)
    if _writable(fallback):
        warnings.warn(
            f"odin-sim: cannot create or write the numba cache folder {preferred}; compiled "
            f"kernels are cached in {fallback} instead (set NUMBA_CACHE_DIR to choose)",
            RuntimeWarning,
            stacklevel=2,
        )
        return fallback
    raise RuntimeError(
        f"odin-sim: cannot create or write a numba cache folder ({preferred}, nor {fallback}); "
        "set NUMBA_CACHE_DIR to a writable folder"
    )


def configure() -> None:
    """Point numba's cache at :func:`cache_folder` (before any kernel compiles)."""
    numba.config.CACHE_DIR = str(cache_folder())


configure()
