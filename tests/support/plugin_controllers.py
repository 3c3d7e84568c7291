"""Controllers the plug-in tests load from this file: one unlike any built-in, and broken ones.

``HOLD_WRENCH`` is deliberately different from the built-ins: no state, no reference, a
parameter vector built from the run context (it commands a constant body wrench in proportion
to the nominal model's mass, so the context provably reaches ``parameters()``). The broken
controllers reuse real kernels with a declaration that does not match them: the loop must
refuse to run them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import carray, njit

from odin_sim.common.validation import require_nonnegative
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_SIZE,
    OUT_TAU,
    TICK_SIZE,
    Controller,
    ControllerContext,
    controller_kernel,
)
from odin_sim.control.smc import CONTROLLER as SMC


@dataclass(frozen=True)
class HoldWrenchGains:
    """accel_x: the surge acceleration asked of the nominal mass [m/s²]."""

    accel_x: float = 0.05

    def __post_init__(self) -> None:
        require_nonnegative("hold_wrench", "accel_x", self.accel_x)


def hold_wrench_parameters(gains: HoldWrenchGains, context: ControllerContext) -> np.ndarray:
    """[F_x] = M̂₁₁ · accel_x [N]: uses the nominal model from the context."""
    return np.array([context.nominal.mass_matrix[0, 0] * gains.accel_x])


@njit(cache=True)
def hold_wrench_tick(
    parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
) -> int:
    """τ = [F_x, 0, 0, 0, 0, 0], s = 0."""
    if parameters.shape[0] != 1:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != 0:
        return KERNEL_BAD_STATE
    for i in range(OUT_SIZE):
        out[i] = 0.0
    out[OUT_TAU] = parameters[0]
    return KERNEL_OK


@controller_kernel
def hold_wrench_kernel(parameters, n_parameters, state, n_state, tick, out):
    """Compiled :func:`hold_wrench_tick`."""
    return hold_wrench_tick(
        carray(parameters, (n_parameters,)),
        carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)),
        carray(out, (OUT_SIZE,)),
    )


HOLD_WRENCH = Controller(
    name="hold_wrench",
    description="test plug-in: a constant surge force M11 * accel_x",
    gains=HoldWrenchGains,
    state_size=0,
    kernel=hold_wrench_kernel,
    tick=hold_wrench_tick,
    parameters=hold_wrench_parameters,
)

WRONG_STATE = Controller(
    name="wrong_state",
    description="SMC's kernel declared with a state of 5 instead of 6",
    gains=SMC.gains,
    state_size=5,
    kernel=SMC.kernel,
    tick=SMC.tick,
)

WRONG_PARAMETERS = Controller(
    name="wrong_parameters",
    description="SMC's kernel handed HOLD_WRENCH's one-number parameter vector",
    gains=HoldWrenchGains,
    state_size=SMC.state_size,
    kernel=SMC.kernel,
    tick=SMC.tick,
    parameters=hold_wrench_parameters,
)

NOT_A_CONTROLLER = "a string"
