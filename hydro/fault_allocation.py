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
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from odin_sim.hydro.allocation import allocate
from odin_sim.hydro.box_allocation import box_allocate, least_norm_matrix
from odin_sim.hydro.lean_kernel import lean_kernel
from odin_sim.hydro.thruster_faults import COL_KIND, COL_KNOWN, COL_VALUE, gain_offset

ALLOCATORS: tuple[str, ...] = ("pseudo_inverse", "box_qp")
PSEUDO_INVERSE, BOX_QP = 0.0, 1.0
_WORK_ROWS = 10
REPORT_SIZE = 7
"""Allocation report: the wrench the allocator expects [N, N m] (6), attainable (1) or not (0)."""


class AllocationSlot(NamedTuple):
    """The allocation stage's constants and its cache (``known``, ``least_norm``)."""

    mode: np.ndarray  # (1,) PSEUDO_INVERSE or BOX_QP
    configuration: np.ndarray  # (6, 8) B
    pinv: np.ndarray  # (8, 6) W⁻¹Bᵀ(BW⁻¹Bᵀ)⁻¹ (the blind allocator)
    max_thrust: np.ndarray  # (8,) [N]
    weights: np.ndarray  # (8,) W's diagonal [-]
    faults: np.ndarray  # (8, 4) hydro.thruster_faults.fault_table
    known: np.ndarray  # (8,) 1 where the fault is known; -1 before the first tick
    least_norm: np.ndarray  # (8, 6) least_norm_matrix of the known configuration
    work: np.ndarray  # (10, 8) scratch: A (rows 0-5), b (row 6), lo, hi, offset (rows 7-9)


def allocation_slot(
    allocator: str,
    configuration: np.ndarray,
    pinv: np.ndarray,
    max_thrust: np.ndarray,
    faults: np.ndarray,
    weights: np.ndarray | None = None,
) -> AllocationSlot:
    """A fresh slot for ``allocator`` (one of :data:`ALLOCATORS`); W = I unless given."""
    if allocator not in ALLOCATORS:
        raise ValueError(f"allocator: expected one of {ALLOCATORS}, got {allocator!r}")
    return AllocationSlot(
        mode=np.array([PSEUDO_INVERSE if allocator == "pseudo_inverse" else BOX_QP]),
        configuration=np.ascontiguousarray(configuration, dtype=float),
        pinv=np.ascontiguousarray(pinv, dtype=float),
        max_thrust=np.ascontiguousarray(max_thrust, dtype=float),
        weights=np.ones(8) if weights is None else np.ascontiguousarray(weights, dtype=float),
        faults=np.ascontiguousarray(faults, dtype=float),
        known=np.full(8, -1.0),
        least_norm=np.zeros((8, 6)),
        work=np.zeros((_WORK_ROWS, 8)),
    )


@njit(cache=True)
def allocation_stage(
    time_s: float, tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray,
    report: np.ndarray,
) -> None:  # fmt: skip
    """Thrust commands [N] for τ (6,) at ``time_s`` [s] into ``thrust_command`` (8,).

    ``report`` (7,) receives the expected wrench [N, N m] and the attainability flag. The
    slot's mode chooses :func:`blind_allocation` or :func:`fault_tolerant_allocation`; the
    compiled closed loop calls the lean blind one directly (``hydro.lean_kernel``).
    """
    if slot.mode[0] == PSEUDO_INVERSE:
        blind_allocation(tau, slot, thrust_command, report)
    else:
        fault_tolerant_allocation(time_s, tau, slot, thrust_command, report)


@lean_kernel
def blind_allocation(
    tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray, report: np.ndarray
) -> None:
    """The blind allocator (``pseudo_inverse``): the scaled pseudo-inverse, B c reported.

    ``tau``: the body wrench [N, N m] in its first six entries (the loop hands over the
    controller's whole output record, τ then s, to slice nothing at every tick).
    """
    B = slot.configuration
    scale = allocate(tau, slot.pinv, slot.max_thrust, thrust_command)
    for i in range(6):
        realized = 0.0
        for k in range(8):
            realized += B[i, k] * thrust_command[k]
        report[i] = realized
    report[6] = 1.0 if scale >= 1.0 else 0.0


@njit(cache=True)
def fault_tolerant_allocation(
    time_s: float, tau: np.ndarray, slot: AllocationSlot, thrust_command: np.ndarray,
    report: np.ndarray,
) -> None:  # fmt: skip
    """The fault-tolerant allocator (``box_qp``, module docstring); allocates when it
    refactorizes or runs the active set, so it is an ordinary kernel. ``tau`` as in
    :func:`blind_allocation`."""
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
