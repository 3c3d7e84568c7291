"""The heavy dependencies that odin-sim imports inside functions, and only those.

Everything else is imported at the top of a module. These few are imported where they are
used, so that a command or a process that does not need them never pays for them:

- ``dask``, ``distributed``: the cluster of ``odin-sim sweep``/``tune`` (~0.8 s, ~30 MB);
- ``optuna``: ``odin-sim tune``'s study (~0.6 s);
- ``pyarrow``: campaign tables (``runs.parquet``), ~0.3 s;
- ``matplotlib``: figures (~0.5 s), drawn only with ``--figures`` and by sweeps;
- ``rerun``: the Rerun SDK (~1 s, ~30 MB), loaded by the process that writes recordings, never
  by a worker that only runs simulations (memory per run);
- ``skfuzzy``: scikit-fuzzy (~1.3 s), only to build the fuzzy gain surface when numba's cache
  folder does not hold it (``control.fuzzy_surface_cache``);
- ``trimesh``: the recording's meshes, when they are not in the mesh cache;
- ``scipy.stats``, ``scipy.optimize``: a campaign's Latin hypercube and the fault allocation's
  linear program, each in one function (~0.3-0.5 s to import);
- ``odin_sim.runs.cli``: the command line itself (numba, MuJoCo, the controllers: ~1 s), imported
  by the entry point ``runs.launch`` once it has started ``compare``'s fork server, so that the
  server's imports and the command's run at once.

An odin_sim module that imports one of these at its top (``runs.outputs.recording`` imports
``rerun``, ``runs.sweep.engine`` imports ``pyarrow``, ...) counts as heavy too: it may be
imported inside a function for the same reason. ``tests/packaging/test_imports.py`` scans every
module's syntax tree and fails on any other function-local import.
"""

from __future__ import annotations

HEAVY_IMPORTS: tuple[str, ...] = (
    "dask",
    "distributed",
    "optuna",
    "pyarrow",
    "matplotlib",
    "rerun",
    "skfuzzy",
    "trimesh",
    "scipy.stats",
    "scipy.optimize",
    "odin_sim.runs.cli",
)
"""Modules (and their submodules) that may be imported inside a function."""


def is_heavy(module: str) -> bool:
    """Whether ``module`` is one of :data:`HEAVY_IMPORTS` or a submodule of one.

    Parameters
    ----------
    module : str
        A dotted module name, e.g. ``"scipy.stats"``.

    Returns
    -------
    bool
        True for a heavy module, which may be imported inside a function only.
    """
    return any(module == name or module.startswith(f"{name}.") for name in HEAVY_IMPORTS)
