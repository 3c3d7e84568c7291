"""MuJoCo's C step functions, declared for numba so that compiled loops can call them.

The Python bindings cost about a microsecond per call; a compiled loop that computes the
forces and calls ``mj_step`` directly stays close to MuJoCo's own step time. The shared library
that the ``mujoco`` package ships is loaded into the process's symbol table, and ``mj_step``
is declared as an external function resolved by name when numba links, which keeps the
compiled loops cacheable on disk (a ctypes pointer would be baked into the machine code). The
model and data are passed as their C addresses (``MjModel._address``, ``MjData._address``);
the arrays a loop reads and writes (``qpos``, ``qvel``, ``ctrl``, ...) are the bindings' NumPy
views of the same memory.
"""

from __future__ import annotations

from pathlib import Path

import llvmlite.binding as llvm
import mujoco
from numba import types


def _library_path() -> Path:
    package = Path(mujoco.__file__).parent
    candidates = sorted(package.glob("libmujoco.so*")) + sorted(package.glob("libmujoco*.dylib"))
    candidates += sorted(package.glob("mujoco*.dll"))
    if not candidates:
        raise ImportError(f"no MuJoCo shared library found in {package}")
    return candidates[0]


llvm.load_library_permanently(str(_library_path()))

mj_step = types.ExternalFunction("mj_step", types.void(types.intp, types.intp))
"""``void mj_step(const mjModel* m, mjData* d)``, called from numba with the two addresses."""


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int]:
    """C addresses of ``model`` and ``data`` for the functions above.

    Parameters
    ----------
    model : mujoco.MjModel
        The model (kept alive by the caller while the addresses are used).
    data : mujoco.MjData
        Its data.

    Returns
    -------
    tuple[int, int]
        The ``mjModel*`` and ``mjData*`` addresses.
    """
    return int(model._address), int(data._address)
