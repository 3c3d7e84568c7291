"""The allocation stage: body wrench τ to eight thrust commands, blind or fault-tolerant.

``pseudo_inverse`` (the default, *blind*): ``hydro.allocation.allocate``, u = W⁻¹Bᵀ(BW⁻¹Bᵀ)⁻¹τ
scaled down as a whole if a command exceeds its limit; it never knows of a fault.

``box_qp`` (*fault-tolerant*): once fault k is known (t ≥ at_s + detected_after_s) its
thruster is modelled as u_k = g_k c_k + o_k (``hydro.thruster_faults``), so the allocator
solves, with A = B diag(g), b = τ − B o, |c_k| ≤ c_max,k and c_k = 0 where g_k = 0 (a dead
or stuck thruster is never commanded),

    stage 1: min ‖A c − b‖   (attainable when ≤ 1e-9 (1 + ‖b‖∞))
    stage 2: min Σ w_k c_k²  s.t.  A c = b   (only when attainable)

by ``hydro.box_allocation.box_allocate``. The weighted least-norm matrix of the known
configuration is cached in the slot and recomputed when the set of known faults changes; a
tick whose least-norm command is inside the box and exact (the usual case) costs one 8 × 6
product, otherwise the active set runs.

Both report the wrench they expect to realize (A c + B o; B c for the blind one, which
believes every thruster healthy) and whether the demanded τ was attainable (blind: no
scaling was needed).

Which allocator a slot is for is its type (:class:`BlindAllocationSlot` or
:class:`FaultTolerantAllocationSlot`, the same fields), and :func:`allocation_stage` chooses by
it: in Python at the call, in a compiled caller when numba types the call. A compiled loop of
a blind run therefore holds no trace of the box QP, which it would never call (compiling it is
about 10 s), and one of a fault-tolerant run is another entry of the same function in numba's
cache.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numba.extending import overload

from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.hydro.allocation import allocate
from odin_sim.hydro.box_allocation import box_allocate, least_norm_matrix
from odin_sim.hydro.thruster_faults import COL_KIND, COL_KNOWN, COL_VALUE, gain_offset

ALLOCATORS: tuple[str, ...] = ("pseudo_inverse", "box_qp")
_WORK_ROWS = 10
REPORT_SIZE = 7
"""Allocation report: the wrench the allocator expects [N, N m] (6), attainable (1) or not (0)."""


class AllocationSlot(NamedTuple):
    """The allocation stage's constants and its cache (``known``, ``least_norm``); a slot is
    one of the two subclasses, which say the allocator.

    Attributes
    ----------
    configuration : ndarray, shape (6, 8)
        B: the body wrench [N, N m] per newton of each thruster.
    pinv : ndarray, shape (8, 6)
        W⁻¹Bᵀ(BW⁻¹Bᵀ)⁻¹ (the blind allocator).
    max_thrust : ndarray, shape (8,)
        Thrust limits [N].
    weights : ndarray, shape (8,)
        W's diagonal [-].
    faults : ndarray, shape (8, 4)
        ``hydro.thruster_faults.fault_table``.
    known : ndarray, shape (8,)
        1 where the fault is known, else 0; -1 before the first tick.
    least_norm : ndarray, shape (8, 6)
        ``least_norm_matrix`` of the known configuration.
    work : ndarray, shape (10, 8)
        Scratch: A (rows 0-5), b (row 6), lo, hi, offset (rows 7-9).
    """

    configuration: np.ndarray
    pinv: np.ndarray
    max_thrust: np.ndarray
    weights: np.ndarray
    faults: np.ndarray
    known: np.ndarray
    least_norm: np.ndarray
    work: np.ndarray


class BlindAllocationSlot(AllocationSlot):
    """A slot of the blind allocator (``pseudo_inverse``): :func:`blind_allocation`."""

    __slots__ = ()


class FaultTolerantAllocationSlot(AllocationSlot):
    """A slot of the fault-tolerant allocator (``box_qp``): :func:`fault_tolerant_allocation`."""

    __slots__ = ()


SLOT_TYPES: dict[str, type[AllocationSlot]] = {
    "pseudo_inverse": BlindAllocationSlot,
    "box_qp": FaultTolerantAllocationSlot,
}
"""The slot type of each allocator of :data:`ALLOCATORS`."""


def allocation_slot(
    allocator: str,
    configuration: np.ndarray,
    pinv: np.ndarray,
    max_thrust: np.ndarray,
    faults: np.ndarray,
    weights: np.ndarray | None = None,
) -> AllocationSlot:
    """A fresh slot for ``allocator`` (one of :data:`ALLOCATORS`); W = I unless given.

    Parameters
    ----------
    allocator : str
        ``"pseudo_inverse"`` (blind) or ``"box_qp"`` (fault-tolerant); another is a ValueError.
    configuration : ndarray, shape (6, 8)
        B [N, N m per N].
    pinv : ndarray, shape (8, 6)
        The blind allocator's matrix (``hydro.allocation.allocation_matrix``).
    max_thrust : ndarray, shape (8,)
        Thrust limits [N].
    faults : ndarray, shape (8, 4)
        ``hydro.thruster_faults.fault_table``.
    weights : ndarray, shape (8,), or None
        W's diagonal [-]; None: ones.

    Returns
    -------
    AllocationSlot
        A ``BlindAllocationSlot`` or ``FaultTolerantAllocationSlot``, its arrays contiguous
        float64 copies, its cache empty.
    """
    if allocator not in ALLOCATORS:
        raise ValueError(f"allocator: expected one of {ALLOCATORS}, got {allocator!r}")
    return SLOT_TYPES[allocator](
        configuration=np.ascontiguousarray(configuration, dtype=float),
        pinv=np.ascontiguousarray(pinv, dtype=float),
        max_thrust=np.ascontiguousarray(max_thrust, dtype=float),
        weights=np.ones(8) if weights is None else np.ascontiguousarray(weights, dtype=float),
        faults=np.ascontiguousarray(faults, dtype=float),
        known=np.full(8, -1.0),
        least_norm=np.zeros((8, 6)),
        work=np.zeros((_WORK_ROWS, 8)),
    )


@lean_kernel
def blind_allocation(
    tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray, report: np.ndarray
) -> None:
    """The blind allocator (``pseudo_inverse``): the scaled pseudo-inverse, B c reported.

    Parameters
    ----------
    tau : ndarray, shape (>= 6,)
        The body wrench [N, N m] in its first six entries (the loop hands over the
        controller's whole output record, τ then s, to slice nothing at every tick).
    slot : AllocationSlot
        The stage's constants (B, the pseudo-inverse, the limits).
    thrust_command : ndarray, shape (8,)
        Receives the commands [N], scaled together to the limits.
    report : ndarray, shape (7,)
        Receives B c [N, N m] and 1 if no scaling was needed, else 0.
    """
    B = slot.configuration
    scale = allocate(tau, slot.pinv, slot.max_thrust, thrust_command)
    for i in range(6):
        realized = 0.0
        for k in range(8):
            realized += B[i, k] * thrust_command[k]
        report[i] = realized
    report[6] = 1.0 if scale >= 1.0 else 0.0


@njit(cache=True, _nrt=True)
def fault_tolerant_allocation(
    time_s: float, tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray,
    report: np.ndarray,
) -> None:  # fmt: skip
    """The fault-tolerant allocator (``box_qp``, module docstring); allocates when it
    refactorizes or runs the active set, so it is an ordinary kernel.

    Parameters
    ----------
    time_s : float
        The time [s]: a fault is known from its ``COL_KNOWN`` time on.
    tau : ndarray, shape (>= 6,)
        The body wrench [N, N m] in its first six entries, as in :func:`blind_allocation`.
    slot : AllocationSlot
        The stage's constants, its cache updated when the known faults change.
    thrust_command : ndarray, shape (8,)
        Receives the commands c [N], within the limits (0 for a known dead or stuck
        thruster, whose command has no effect).
    report : ndarray, shape (7,)
        Receives the wrench the allocator expects from c and the known faults [N, N m], and
        1 if τ is attainable, else 0.
    """
    B = slot.configuration
    A = slot.work[0:6]
    b = slot.work[6, 0:6]
    lo, hi, offset = slot.work[7], slot.work[8], slot.work[9]
    for i in range(6):
        b[i] = tau[i]
    changed = False
    for k in range(8):
        g, o = 1.0, 0.0
        known = 1.0 if time_s >= slot.faults[k, COL_KNOWN] else 0.0
        if known == 1.0:
            g, o = gain_offset(slot.faults[k, COL_KIND], slot.faults[k, COL_VALUE])
        if slot.known[k] != known:
            slot.known[k] = known
            changed = True
        offset[k] = o
        for i in range(6):
            A[i, k] = B[i, k] * g
            b[i] -= B[i, k] * o
        limit = slot.max_thrust[k] if g != 0.0 else 0.0
        lo[k], hi[k] = -limit, limit
    if changed:
        slot.least_norm[:, :] = least_norm_matrix(A, slot.weights)
    inside = True
    for k in range(8):
        c = 0.0
        for i in range(6):
            c += slot.least_norm[k, i] * b[i]
        thrust_command[k] = c
        if c > hi[k] or c < lo[k]:
            inside = False
    size = 0.0
    error = 0.0
    for i in range(6):
        size = max(size, abs(b[i]))
        r = -b[i]
        for k in range(8):
            r += A[i, k] * thrust_command[k]
        error = max(error, abs(r))
    attainable = inside and error <= 1e-9 * (1.0 + size)
    if not attainable:
        attainable, _ = box_allocate(A, b, slot.weights, lo, hi, thrust_command)
    for i in range(6):
        realized = 0.0
        for k in range(8):
            realized += A[i, k] * thrust_command[k] + B[i, k] * offset[k]
        report[i] = realized
    report[6] = 1.0 if attainable else 0.0


def allocation_stage(
    time_s: float, tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray,
    report: np.ndarray,
) -> None:  # fmt: skip
    """Thrust commands [N] for τ (6,) at ``time_s`` [s] into ``thrust_command`` (8,).

    The slot's type chooses :func:`blind_allocation` or :func:`fault_tolerant_allocation`:
    here at the call, and in compiled code when numba types the call (the overload below), so
    that a compiled caller holds only the allocator its slot's type names.

    Parameters
    ----------
    time_s : float
        The time [s] (read by the fault-tolerant allocator only).
    tau : ndarray, shape (>= 6,)
        The body wrench [N, N m] in its first six entries.
    slot : AllocationSlot
        A ``BlindAllocationSlot`` or ``FaultTolerantAllocationSlot``.
    thrust_command : ndarray, shape (8,)
        Receives the commands [N].
    report : ndarray, shape (7,)
        Receives the expected wrench [N, N m] and the attainability flag.

    Raises
    ------
    TypeError
        For a slot of neither type.
    """
    if isinstance(slot, BlindAllocationSlot):
        blind_allocation(tau, slot, thrust_command, report)
    elif isinstance(slot, FaultTolerantAllocationSlot):
        fault_tolerant_allocation(time_s, tau, slot, thrust_command, report)
    else:
        raise TypeError(f"allocation slot: expected one of {tuple(SLOT_TYPES.values())}")


@overload(allocation_stage, jit_options={"_nrt": False})
def _blind_allocation_stage(time_s, tau, slot, thrust_command, report):
    """numba's :func:`allocation_stage` of a :class:`BlindAllocationSlot`: the blind
    allocator, from a lean function (no reference counting, as the ideal measurement's
    overload in ``runs.loop.stages``)."""
    if getattr(slot, "instance_class", None) is not BlindAllocationSlot:
        return None

    def blind(time_s, tau, slot, thrust_command, report):
        blind_allocation(tau, slot, thrust_command, report)

    return blind


@overload(allocation_stage, inline="always")
def _fault_tolerant_allocation_stage(time_s, tau, slot, thrust_command, report):
    """numba's :func:`allocation_stage` of a :class:`FaultTolerantAllocationSlot`: the
    fault-tolerant allocator (which allocates, so it is called from the caller itself:
    inlined)."""
    if getattr(slot, "instance_class", None) is not FaultTolerantAllocationSlot:
        return None

    def fault_tolerant(time_s, tau, slot, thrust_command, report):
        fault_tolerant_allocation(time_s, tau, slot, thrust_command, report)

    return fault_tolerant
