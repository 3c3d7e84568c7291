"""Thruster faults: what a failed thruster produces, packed as one table the compiled stages read.

A thruster k with command c_k [N] produces, once its fault has happened (t ≥ at_s),

    dead:      u_k = 0
    stuck:     u_k = v          (v [N], held whatever the command)
    degraded:  u_k = e c_k      (efficiency e ∈ [0, 1])
    reversed:  u_k = −c_k

i.e. u_k = g_k c_k + o_k with (g_k, o_k) = (0, 0), (0, v), (e, 0), (−1, 0). The fault acts on
the actuator's *command* (MuJoCo's ``ctrl``): the actuator's first-order lag (``dyntype``
filterexact, T = ``time_constant_s``) still shapes the force, so a thruster that dies spins
down with the lag and a stuck one settles exactly at v (its ctrl is v) — our choice, the
physical reading of a propeller that loses or keeps its drive.

The allocator learns of the fault at at_s + detected_after_s (never: inf), from the same row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from odin_sim.common.lean_kernel import lean_kernel

KINDS: tuple[str, ...] = ("dead", "stuck", "degraded", "reversed")
HEALTHY, DEAD, STUCK, DEGRADED, REVERSED = 0.0, 1.0, 2.0, 3.0, 4.0
KIND_CODE = {"dead": DEAD, "stuck": STUCK, "degraded": DEGRADED, "reversed": REVERSED}

# Columns of the (8, 4) fault table.
COL_KIND, COL_AT, COL_VALUE, COL_KNOWN = 0, 1, 2, 3
N_THRUSTERS = 8


@dataclass(frozen=True)
class ThrusterFault:
    """One fault: thruster (1–8), kind, onset [s], detection delay [s] (inf: never), value.

    ``value`` is the stuck force [N] for "stuck", the efficiency [-] for "degraded", unused
    (0) otherwise.

    Attributes
    ----------
    thruster : int
        The thruster's number, 1–8.
    kind : str
        ``"dead"``, ``"stuck"``, ``"degraded"`` or ``"reversed"``.
    at_s : float
        Onset [s].
    detected_after_s : float
        Delay from the onset until the allocator knows of it [s]; inf: never.
    value : float
        The stuck force [N] or the efficiency [-] (see above).
    """

    thruster: int
    kind: str
    at_s: float
    detected_after_s: float = math.inf
    value: float = 0.0

    @property
    def known_at_s(self) -> float:
        """When the allocator knows of the fault [s] (inf: never)."""
        return self.at_s + self.detected_after_s


def fault_table(faults: tuple[ThrusterFault, ...]) -> np.ndarray:
    """(8, 4) rows [kind code, at_s [s], value, known_at_s [s]]; healthy: [0, inf, 0, inf].

    Parameters
    ----------
    faults : tuple[ThrusterFault, ...]
        At most one per thruster (a later one of the same thruster replaces an earlier).

    Returns
    -------
    ndarray, shape (8, 4)
        Row k is thruster k + 1's, columns ``COL_KIND``, ``COL_AT``, ``COL_VALUE``,
        ``COL_KNOWN``.
    """
    table = np.zeros((N_THRUSTERS, 4))
    table[:, COL_AT] = np.inf
    table[:, COL_KNOWN] = np.inf
    for f in faults:
        row = table[f.thruster - 1]
        row[COL_KIND], row[COL_AT], row[COL_VALUE] = KIND_CODE[f.kind], f.at_s, f.value
        row[COL_KNOWN] = f.known_at_s
    return table


@lean_kernel
def gain_offset(kind: float, value: float) -> tuple[float, float]:
    """(g, o) of u = g c + o for a fault row (module docstring); (1, 0) when healthy.

    Parameters
    ----------
    kind : float
        The row's kind code (``DEAD``, ``STUCK``, ``DEGRADED``, ``REVERSED``; 0: healthy).
    value : float
        The row's value: the stuck force [N] or the efficiency [-].

    Returns
    -------
    tuple[float, float]
        The gain g [-] and the offset o [N]: dead (0, 0), stuck (0, value), degraded
        (value, 0), reversed (−1, 0).
    """
    if kind == DEAD:
        return 0.0, 0.0
    if kind == STUCK:
        return 0.0, value
    if kind == DEGRADED:
        return value, 0.0
    if kind == REVERSED:
        return -1.0, 0.0
    return 1.0, 0.0


@lean_kernel
def apply_faults(
    time_s: float, thrust_command: np.ndarray, table: np.ndarray, ctrl: np.ndarray
) -> None:
    """Actuator commands [N]: ctrl_k = g_k c_k + o_k for the faults that have happened by t.

    Parameters
    ----------
    time_s : float
        The time t [s]: a fault acts from its onset on.
    thrust_command : ndarray, shape (8,)
        The allocator's commands c [N].
    table : ndarray, shape (8, 4) or (0, 4)
        :func:`fault_table`; no rows: no faults.
    ctrl : ndarray, shape (8,)
        Receives the commands the actuators get [N].
    """
    for k in range(N_THRUSTERS):
        g, o = 1.0, 0.0
        if table.shape[0] > 0 and time_s >= table[k, COL_AT]:
            g, o = gain_offset(table[k, COL_KIND], table[k, COL_VALUE])
        ctrl[k] = g * thrust_command[k] + o


def single_fault_capability(
    B: np.ndarray, max_thrust: np.ndarray, removed: int | None
) -> dict[str, object]:
    """Rank of B without thruster ``removed`` (0-based; None: all eight) and its margins.

    The attainable-wrench margin along each signed axis i is max t s.t. B u = t e_i,
    |u_k| ≤ max_thrust_k, u_removed = 0 (a linear programme, scipy's HiGHS): the largest pure
    force [N] along ±x, ±y, ±z and moment [N m] about them. Returned with the minima over
    the six force and the six moment directions.

    Parameters
    ----------
    B : ndarray, shape (6, 8)
        Configuration matrix [N, N m per N].
    max_thrust : ndarray, shape (8,)
        Thrust limits [N].
    removed : int or None
        The thruster to remove, 0-based; None keeps all eight.

    Returns
    -------
    dict[str, object]
        ``rank`` (int), ``margins`` (6, 2) [N for rows 0-2, N m for rows 3-5; columns +, −;
        0 where the programme fails], ``force_margin_N`` [N] and ``moment_margin_Nm`` [N m].
    """
    from scipy.optimize import linprog

    keep = [k for k in range(B.shape[1]) if k != removed]
    Bk = B[:, keep]
    bounds = [(-max_thrust[k], max_thrust[k]) for k in keep]
    margins = np.zeros((6, 2))
    for axis in range(6):
        for j, sign in enumerate((1.0, -1.0)):
            direction = np.zeros(6)
            direction[axis] = sign
            # variables [u (m), t]: maximize t, B u − t d = 0
            c = np.zeros(len(keep) + 1)
            c[-1] = -1.0
            A_eq = np.hstack([Bk, -direction[:, None]])
            res = linprog(
                c, A_eq=A_eq, b_eq=np.zeros(6), bounds=[*bounds, (0, None)], method="highs"
            )
            margins[axis, j] = res.x[-1] if res.status == 0 else 0.0
    return {
        "rank": int(np.linalg.matrix_rank(Bk)),
        "margins": margins,
        "force_margin_N": float(margins[:3].min()),
        "moment_margin_Nm": float(margins[3:].min()),
    }
