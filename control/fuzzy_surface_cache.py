"""The fuzzy SMC's gain surface kept on disk between processes (numba's cache folder).

``control.fuzzy_gain`` (which loads scikit-fuzzy) builds the surface; this module stores it
and reads it back, importing ``control.fuzzy_gain`` only when the stored table is missing or
damaged, so that a process that runs from the stored table never loads scikit-fuzzy.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numba
import numpy as np

from odin_sim.common.atomic import atomic_path
from odin_sim.common.numba_cache import source_digest
from odin_sim.control.fuzzy_surface import FuzzyGainSurface


def cached_fuzzy_gain_surface(cache_dir: Path | None = None) -> FuzzyGainSurface:
    """The surface of ``control.fuzzy_gain.fuzzy_gain_surface``, kept on disk between processes.

    Building it needs scikit-fuzzy (about 1.3 s to import) and about 0.5 s of inference, in
    every worker that runs the fuzzy controller; the table is the same each time. It is stored
    as ``fuzzy_surface-<digest>.npz`` in numba's cache folder, the digest being that of the
    kernel sources (``common.numba_cache``), which include ``control/fuzzy_gain.py``: an edit of
    the fuzzy system gives a new file. A missing, unreadable or unwritable cache only means the
    surface is built here.

    Parameters
    ----------
    cache_dir : Path or None
        The folder of the file; None: numba's cache folder (``numba.config.CACHE_DIR``, which
        ``common.numba_cache`` sets), and no file at all when that is empty.

    Returns
    -------
    FuzzyGainSurface
        The read-only surface: K_f [N or N m] on the grids of s and ṡ.
    """
    folder = Path(cache_dir if cache_dir is not None else (numba.config.CACHE_DIR or ""))
    path = folder / f"fuzzy_surface-{source_digest()[:16]}.npz" if str(folder) else None
    if path is not None and path.is_file():
        try:
            with np.load(path) as stored:
                arrays = [stored[name].copy() for name in ("s_grid", "s_dot_grid", "table")]
            for array in arrays:
                array.flags.writeable = False
            return FuzzyGainSurface(*arrays)
        except (OSError, KeyError, ValueError):
            pass  # a damaged file: build anew below and overwrite it
    from odin_sim.control.fuzzy_gain import fuzzy_gain_surface  # loads scikit-fuzzy

    surface = fuzzy_gain_surface()
    if path is not None:
        with contextlib.suppress(OSError):
            path.parent.mkdir(parents=True, exist_ok=True)
            # a cache: atomic (readers never see half a file) but not fsynced
            with atomic_path(path, suffix=".npz", durable=False) as partial:
                np.savez(
                    partial,
                    s_grid=surface.s_grid,
                    s_dot_grid=surface.s_dot_grid,
                    table=surface.table,
                )
    return surface
