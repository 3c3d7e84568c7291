"""The Python function behind a numba kernel, for the interpreted reference paths.

``@njit`` functions carry their Python source as ``py_func``; with ``NUMBA_DISABLE_JIT=1``
they are plain Python functions already. The reference paths (``Simulator(compiled=False)``,
``runs.loop.closed_loop.run(..., compiled=False)``) call kernels through :func:`interpreted`, which
works in both cases. Only under ``NUMBA_DISABLE_JIT=1`` are the kernels a kernel calls
interpreted too (the independent reference of ``tests/runs/loop/test_closed_loop_reference.py``).
"""

from __future__ import annotations

import types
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


def rebound(kernel: Any, **names: Callable) -> Callable:
    """``kernel``'s Python function with some of the global names it calls bound to others.

    The same code run by the interpreter with other implementations of the functions it
    calls: how a loop written once (``hydro.stepping.physics_steps``, the closed loop's chunk
    of ``runs.loop.driver``) is also the reference loop. Each name must be a global the
    function uses (a misspelt one would silently change nothing): ``ValueError`` otherwise.

    Parameters
    ----------
    kernel : Any
        A compiled kernel (a numba dispatcher) or a plain Python function.
    **names : Callable
        Global name → the function to call under that name instead.

    Returns
    -------
    Callable
        A new Python function with ``kernel``'s code, defaults and closure, whose globals are
        the kernel's with ``names`` replaced (the kernel's own globals are not changed).

    Raises
    ------
    ValueError
        When a name is not a global that the function uses.
    """
    function = interpreted(kernel)
    unknown = sorted(set(names) - set(function.__code__.co_names))
    if unknown:
        raise ValueError(f"rebound: {function.__name__} uses no global named {unknown}")
    return types.FunctionType(
        function.__code__,
        {**function.__globals__, **names},
        function.__name__,
        function.__defaults__,
        function.__closure__,
    )
