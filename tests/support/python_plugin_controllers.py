"""Plain-Python controllers the tests load from this file: one that works, and broken ones.

None of them has a kernel: each ``tick`` is an ordinary Python function of numpy arrays that
the compiled loop calls through ``control.python_tick``. ``HOLD_PY`` is the compiled
``HOLD_WRENCH`` of ``plugin_controllers.py`` in Python (a constant surge force from the
nominal model). The others fail on purpose: an exception at t = 0.5 s raised one call below
the tick, a tick that returns no status, one that refuses its state vector, and one that
leaves a mark when it starts and then runs long (the stop-signal test).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odin_sim.common.validation import require_nonnegative
from odin_sim.control.interface import (
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_TAU,
    TICK_TIME,
    Controller,
    ControllerContext,
)

RAISE_AT_S = 0.5
"""When ``RAISES`` raises [s]."""


@dataclass(frozen=True)
class HoldGains:
    """accel_x: the surge acceleration asked of the nominal mass [m/s²]."""

    accel_x: float = 0.05

    def __post_init__(self) -> None:
        require_nonnegative("hold_py", "accel_x", self.accel_x)


def hold_parameters(gains: HoldGains, context: ControllerContext) -> np.ndarray:
    """[F_x] = M̂₁₁ · accel_x [N]: uses the nominal model from the context."""
    return np.array([context.nominal.mass_matrix[0, 0] * gains.accel_x])


def hold_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """τ = [F_x, 0, 0, 0, 0, 0], s = 0 (HOLD_WRENCH's law)."""
    out[:] = 0.0
    out[OUT_TAU] = parameters[0]
    return KERNEL_OK


HOLD_PY = Controller(
    name="hold_py",
    description="test plug-in in plain Python: a constant surge force M11 * accel_x",
    gains=HoldGains,
    state_size=0,
    tick=hold_tick,
    parameters=hold_parameters,
)


def _inverse_of_remaining(tick: np.ndarray) -> float:
    remaining = RAISE_AT_S - tick[TICK_TIME]
    if remaining <= 0.0:
        raise ZeroDivisionError(f"no time left at t = {tick[TICK_TIME]:.3f} s")  # RAISES HERE
    return 1.0 / remaining


def raising_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """Runs until t = 0.5 s, then raises one call below (in :func:`_inverse_of_remaining`)."""
    out[:] = 0.0
    out[OUT_TAU] = 1e-3 * _inverse_of_remaining(tick)  # CALLS HERE
    return KERNEL_OK


RAISES = Controller(
    name="raises_py",
    description="raises ZeroDivisionError at t = 0.5 s",
    gains=HoldGains,
    state_size=0,
    tick=raising_tick,
)


def none_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray):
    """Writes τ and forgets to return a status."""
    out[:] = 0.0


RETURNS_NONE = Controller(
    name="returns_none",
    description="returns None instead of a status",
    gains=HoldGains,
    state_size=0,
    tick=none_tick,
)


def state_checking_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """Expects a state of 3 floats."""
    if state.shape[0] != 3:
        return KERNEL_BAD_STATE
    out[:] = 0.0
    return KERNEL_OK


WRONG_STATE_PY = Controller(
    name="wrong_state_py",
    description="declares a state of 2 for a tick that expects 3",
    gains=HoldGains,
    state_size=2,
    tick=state_checking_tick,
)


def marking_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """Holds still; at its first call it creates the file ``$ODIN_TEST_MARK`` (if set)."""
    if state[0] == 0.0:
        state[0] = 1.0
        mark = os.environ.get("ODIN_TEST_MARK")
        if mark:
            Path(mark).touch()
    out[:] = 0.0
    return KERNEL_OK


MARKS = Controller(
    name="marks_py",
    description="marks its start in $ODIN_TEST_MARK, then holds still",
    gains=HoldGains,
    state_size=1,
    tick=marking_tick,
)
