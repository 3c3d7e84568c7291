"""The Python function behind a numba kernel, for the interpreted reference paths.

``@njit`` functions carry their Python source as ``py_func``; with ``NUMBA_DISABLE_JIT=1``
they are plain Python functions already. The reference paths (``Simulator(compiled=False)``,
``runs.loop.closed_loop.run(..., compiled=False)``) call kernels through :func:`interpreted`, which
works in both cases. Only under ``NUMBA_DISABLE_JIT=1`` are the kernels a kernel calls
interpreted too (the independent reference of ``tests/runs/loop/test_closed_loop_reference.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def interpreted(kernel: Any) -> Callable:
    """``kernel.py_func`` for a numba dispatcher, ``kernel`` itself for a plain function.

    Parameters
    ----------
    kernel : Any
        An ``@njit`` dispatcher, or a plain function (``NUMBA_DISABLE_JIT=1``).

    Returns
    -------
    Callable
        The Python function, run by the interpreter.
    """
    return getattr(kernel, "py_func", kernel)
