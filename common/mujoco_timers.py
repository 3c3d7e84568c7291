"""MuJoCo's profiling timers, off while a run steps the physics.

MuJoCo times the parts of every step (``mjData.timer``: position, velocity, constraint, …)
through its timer callback ``mjcb_time``. The Python bindings install one by default: a call
of the system clock at each timed part, about 1 µs per ``mj_step`` on this machine (2.1 µs
without it against 3.3 µs with it, measured through the bindings' ``mj_step``; 10–13 % of a
closed-loop run's CPU under ``perf``). No result of the simulator reads those timers.

:func:`timers_off` installs, for the duration of a block, a compiled callback that returns
0 s (``mujoco.set_mjcb_time`` with a native function pointer: MuJoCo calls it directly), and
then puts back whatever callback was there before (the bindings' default, or the user's).
The physics does not depend on it: the timers only accumulate durations. The callback is one
slot for the whole process, so the switch is counted: blocks in several threads share one
switch, set by the first to enter and restored by the last to leave. While a block runs, any
other MuJoCo simulation in the process reads zero timers too.

The callback is compiled (or loaded from numba's on-disk cache) at the first block, not at
import (:func:`zero_timer`). With ``NUMBA_DISABLE_JIT=1`` (the interpreted reference) nothing
is compiled and the timers are left as they are.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import mujoco
import numba
from numba import cfunc, types


def _zero_seconds() -> float:
    """The timer callback that measures nothing: 0 s."""
    return 0.0


TIMER_SIGNATURE = types.float64()
"""numba's signature of MuJoCo's timer callback ``mjcb_time``: seconds, no argument."""


@functools.cache
def zero_timer() -> Any:
    """The compiled callback of :func:`_zero_seconds` (a numba ``cfunc``), made once per
    process; None under ``NUMBA_DISABLE_JIT=1``.

    Returns
    -------
    numba.core.ccallback.CFunc or None
        A ``float64()`` callback that returns 0 s, or None.
    """
    if numba.config.DISABLE_JIT:
        return None
    return cfunc(TIMER_SIGNATURE, cache=True)(_zero_seconds)


_lock = threading.Lock()
_users = 0
_saved: object = None


@contextmanager
def timers_off() -> Iterator[None]:
    """Run the block with MuJoCo's profiling timers off (``mjData.timer`` stays unchanged).

    Yields
    ------
    None
        Once, with ``mjcb_time`` set to :func:`zero_timer` (the previous callback is back
        when the last nested block ends); nothing is changed under ``NUMBA_DISABLE_JIT=1``.
    """
    global _users, _saved
    callback = zero_timer()
    if callback is None:
        yield
        return
    with _lock:
        if _users == 0:
            _saved = mujoco.get_mjcb_time()
            mujoco.set_mjcb_time(callback.ctypes)
        _users += 1
    try:
        yield
    finally:
        with _lock:
            _users -= 1
            if _users == 0:
                mujoco.set_mjcb_time(_saved)
                _saved = None
