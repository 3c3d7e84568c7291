"""The agent's slots in the closed loop: a controller whose kernel reads the agent's action,
and an allocation slot that passes eight thrusts through.

The environments do not simulate a plant of their own. Each agent step is one control tick of
the project's closed loop (``runs.loop.pipeline.STAGES``, the same stages in the same order), with
the agent in the controller's place:

- :data:`AGENT` is a controller plug-in (``control.interface``) whose kernel copies the first
  six entries of its parameter vector into τ [N, N m]. The environment writes the wrench the
  action asks for into that vector before each tick, so the allocation, the thruster faults,
  the thrusters, the hydrodynamics and MuJoCo run exactly as they do for any controller.
  :func:`constant_agent` is the same controller with a fixed wrench, for ``run``.
- :class:`DirectThrustSlot` is an allocation slot (``hydro.fault_allocation.allocation_stage``
  is chosen by the slot's type) that hands eight thrust commands [N] the agent chose to the
  thrusters, bypassing the allocator (action mode ``"thrusts"``); the agent's τ is then B·u.

Action scaling (:func:`wrench_limits`): a normalized action a ∈ [−1, 1]⁶ is the wrench
τ_i = a_i · τ_max,i, where τ_max,i [N or N m] is the largest pure wrench along axis i that the
blind allocation (the scaled pseudo-inverse, ``hydro.allocation``) realizes without scaling:
τ_max,i = min_k u_max,k / |B⁺_{k,i}|. A wrench along several axes at once may still exceed
what the thrusters give; the allocation then scales it down as it does for every controller
(``allocation_attainable`` in the metrics).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba import carray, njit, types
from numba.core.types import WrapperAddressProtocol
from numba.extending import overload, typeof_impl

from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_OK,
    KERNEL_SIGNATURE,
    OUT_SIZE,
    TICK_SIZE,
    Controller,
    ControllerContext,
    controller_kernel,
)
from odin_sim.hydro.fault_allocation import allocation_stage

AGENT_PARAMETERS = 14
"""Length of the agent's parameter vector: τ (6) [N, N m], then the eight thrusts u (8) [N]
of action mode ``"thrusts"`` (read by :class:`DirectThrustSlot`, zero otherwise)."""


@dataclass(frozen=True)
class AgentGains:
    """The agent has no gains: its action is written into its parameter vector each tick."""


@njit(cache=True, _nrt=True)
def agent_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """τ = ``parameters[0:6]`` [N, N m] into ``out``; the sliding slot is zero.

    Parameters
    ----------
    parameters : ndarray, shape (AGENT_PARAMETERS,)
        The action buffer: τ (6) [N, N m], then the thrusts (8) [N].
    state : ndarray, shape (0,)
        Not used (the agent has no state).
    tick : ndarray, shape (TICK_SIZE,)
        Not read: the agent chose τ from the observation already.
    out : ndarray, shape (OUT_SIZE,)
        Receives τ [N, N m] and zeros for s.

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` for fewer than 6 parameters.
    """
    if parameters.shape[0] < 6:
        return KERNEL_BAD_PARAMETERS
    for i in range(6):
        out[i] = parameters[i]
        out[6 + i] = 0.0
    return KERNEL_OK


@controller_kernel
def agent_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`agent_tick` (``control.interface.KERNEL_SIGNATURE``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: the action buffer; the (empty) state; the tick record; τ and s.
    n_parameters, n_state : int64
        Their lengths (of ``parameters`` and ``state``).

    Returns
    -------
    int64
        :func:`agent_tick`'s status.
    """
    return agent_tick(
        carray(parameters, (n_parameters,)),
        carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)),
        carray(out, (OUT_SIZE,)),
    )


def _zero_parameters(gains: object, context: ControllerContext) -> np.ndarray:
    del gains, context
    return np.zeros(AGENT_PARAMETERS)


AGENT = Controller(
    name="agent",
    description="the Gymnasium agent: τ is the wrench its action asks for (odin_sim.envs)",
    gains=AgentGains,
    state_size=0,
    kernel=agent_kernel,
    tick=agent_tick,
    parameters=_zero_parameters,
)
"""The agent in the controller's place (its parameter vector is the action buffer)."""


def constant_agent(wrench: np.ndarray, tracks_region: bool = False) -> Controller:
    """:data:`AGENT` with a fixed wrench τ (6,) [N, N m]: a run of ``run``/``run_streaming``
    that is what an episode of constant actions is (the environments' metrics are checked
    against it). ``tracks_region`` chooses the error the metrics measure.

    Parameters
    ----------
    wrench : ndarray, shape (6,)
        τ [N, N m] in B, every tick.
    tracks_region : bool
        Whether the metrics measure the distance to the scenario's region (else to p_d).

    Returns
    -------
    Controller
        A controller named ``agent`` whose parameter vector holds τ.
    """
    tau = np.zeros(AGENT_PARAMETERS)
    tau[:6] = np.asarray(wrench, dtype=float)

    def parameters(gains: object, context: ControllerContext) -> np.ndarray:
        del gains, context
        return tau.copy()

    return Controller(
        name="agent", description=AGENT.description, gains=AgentGains, state_size=0,
        kernel=agent_kernel, tick=agent_tick, parameters=parameters, tracks_region=tracks_region,
    )  # fmt: skip


class TypedKernel(WrapperAddressProtocol):
    """A controller kernel whose numba type is made once: numba types a function-pointer
    argument anew at every call (``numba.experimental.function_type``: a new ``FunctionType``,
    a sizeable part of a single agent step's Python cost); this handle's type is cached
    (:func:`_typeof_typed_kernel`), the same type, so the same compiled code.

    Parameters
    ----------
    kernel : Any
        A compiled controller kernel (``control.interface.ControllerKernel``).
    """

    def __init__(self, kernel: Any) -> None:
        self.kernel = kernel

    def __wrapper_address__(self) -> int:
        return self.kernel.__wrapper_address__()

    def signature(self) -> Any:
        """The kernel's numba signature.

        Returns
        -------
        numba.core.typing.templates.Signature
            :data:`KERNEL_SIGNATURE`.
        """
        return KERNEL_SIGNATURE


_KERNEL_TYPE = types.FunctionType(KERNEL_SIGNATURE)


@typeof_impl.register(TypedKernel)
def _typeof_typed_kernel(val: TypedKernel, c: Any) -> Any:
    return _KERNEL_TYPE


AGENT_KERNEL = TypedKernel(agent_kernel)
""":data:`AGENT`'s kernel as the agent step passes it (:class:`TypedKernel`)."""


class DirectThrustSlot(NamedTuple):
    """Allocation slot of action mode ``"thrusts"``: the commands are the agent's own.

    ``controller_parameters`` is the agent's parameter vector (:data:`AGENT_PARAMETERS`): the
    thrusts u [N] are its entries 6 … 13, already within ±``max_thrust``; the report is B·u and
    attainable.

    Attributes
    ----------
    configuration : ndarray, shape (6, 8)
        B [N, N m per N].
    max_thrust : ndarray, shape (8,)
        Thrust limits [N].
    controller_parameters : ndarray, shape (14,)
        The agent's parameter vector: τ = B u [N, N m], then u [N].
    """

    configuration: np.ndarray
    max_thrust: np.ndarray
    controller_parameters: np.ndarray


@njit(cache=True, _nrt=False)
def direct_thrust(slot: DirectThrustSlot, thrust_command: np.ndarray, report: np.ndarray) -> None:
    """The agent's eight thrusts [N] into ``thrust_command``; B·u and 1 into ``report``.

    Parameters
    ----------
    slot : DirectThrustSlot
        B and the agent's parameter vector.
    thrust_command : ndarray, shape (8,)
        Receives u [N].
    report : ndarray, shape (7,)
        Receives B u [N, N m] and 1 (attainable).
    """
    B = slot.configuration
    for k in range(8):
        thrust_command[k] = slot.controller_parameters[6 + k]
    for i in range(6):
        realized = 0.0
        for k in range(8):
            realized += B[i, k] * thrust_command[k]
        report[i] = realized
    report[6] = 1.0


@overload(allocation_stage, jit_options={"_nrt": False})
def _direct_thrust_stage(time_s, tau, slot, thrust_command, report):
    """numba's ``allocation_stage`` of a :class:`DirectThrustSlot` (the slot's type chooses,
    as for the project's two allocators)."""
    if getattr(slot, "instance_class", None) is not DirectThrustSlot:
        return None

    def direct(time_s, tau, slot, thrust_command, report):
        direct_thrust(slot, thrust_command, report)

    return direct


def wrench_limits(pinv: np.ndarray, max_thrust: np.ndarray) -> np.ndarray:
    """τ_max (6,) [N, N m]: per axis, the largest pure wrench the blind allocation realizes
    unscaled, min_k u_max,k / |B⁺_{k,i}| (``pinv`` (8, 6) B⁺, ``max_thrust`` (8,) [N]).

    Parameters
    ----------
    pinv : ndarray, shape (8, 6)
        The blind allocator's B⁺ [N per N, N m].
    max_thrust : ndarray, shape (8,)
        Thrust limits [N].

    Returns
    -------
    ndarray, shape (6,)
        τ_max [N for axes 0-2, N m for 3-5] (inf where no thruster acts on an axis).
    """
    with np.errstate(divide="ignore"):
        ratio = np.asarray(max_thrust, float)[:, None] / np.abs(np.asarray(pinv, float))
    return ratio.min(axis=0)


def thrust_wrench(configuration: np.ndarray, thrusts: np.ndarray) -> np.ndarray:
    """τ = B u (n, 6) [N, N m] of each row of ``thrusts`` (n, 8) [N], summed in the same order
    whatever n (so that the single and the vector environment agree bit for bit).

    Parameters
    ----------
    configuration : ndarray, shape (6, 8)
        B [N, N m per N].
    thrusts : ndarray, shape (n, 8)
        u [N].

    Returns
    -------
    ndarray, shape (n, 6)
        τ [N, N m] in B.
    """
    return np.sum(configuration[None, :, :] * thrusts[:, None, :], axis=2)
