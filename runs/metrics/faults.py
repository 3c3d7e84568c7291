"""Metrics of a run with thruster faults (additive to ``runs.metrics.run_metrics.compute_metrics``).

At the top level of the metrics, over the whole run:

* ``unattainable_fraction`` [-]: share of ticks whose demanded wrench the allocator could not
  realize (blind: it had to scale; box_qp: stage 1's residual exceeded 1e-9 (1 + ‖b‖∞));
* ``allocation_error_max``: max over ticks of ‖τ_allocated − τ_demanded‖₂ (force and moment
  rows together, [N] and [N m]).

Around the first fault's onset t_f, over the horizon [t_f, t_f + ``FAULT_HORIZON_S``], with
e = ‖p − p_d‖ and d(t) = |e(t) − e(t_f)| (what the fault adds to the error the current
already caused):

* ``fault_deviation_max_m`` [m]: max d;
* ``fault_recovery_time_s`` [s]: from t_f until d ≤ ``FAULT_TOLERANCE_M`` for the rest of
  the horizon (0 if it never left; None if it is still outside at the horizon's end).

All three fault keys are None without a fault. :func:`fault_metrics` computes them from a
run's whole signals; ``runs.metrics.stream`` from its chunks, with the same per-row terms
(:func:`allocation_gap`, :func:`fault_horizon_s`).
"""

from __future__ import annotations

import math

import numpy as np

from odin_sim.runs.metrics.row_norms import row_norm
from odin_sim.runs.signals import RunSignals

FAULT_HORIZON_S = 30.0
"""How long after the fault its effect is measured [s]: our choice."""
FAULT_TOLERANCE_M = 0.005
"""Deviation from the pre-fault error counted as recovered [m]: our choice (5 mm)."""


def allocation_gap(signals: RunSignals) -> np.ndarray:
    """(N,) ‖τ_allocated − τ_demanded‖₂ per row [N and N m together].

    Parameters
    ----------
    signals : RunSignals
        A run's signals with ``wrench_allocated`` recorded.

    Returns
    -------
    numpy.ndarray
        (N,) the norm of the 6-vector difference [N, N m mixed].
    """
    assert signals.wrench_allocated is not None
    return row_norm(signals.wrench_allocated - signals.wrench_command)


def fault_horizon_s(onset_s: float) -> float:
    """End of the horizon the fault is measured over, t_f + ``FAULT_HORIZON_S`` [s].

    Parameters
    ----------
    onset_s : float
        The fault's onset t_f [s].

    Returns
    -------
    float
        t_f + 30 s [s].
    """
    return onset_s + FAULT_HORIZON_S


def fault_metrics(signals: RunSignals) -> dict[str, float | None]:
    """The keys above; empty when the run recorded no allocation signals.

    Parameters
    ----------
    signals : RunSignals
        A run's signals (allocation signals, ``fault_onset_s`` [s], position errors [m]).

    Returns
    -------
    dict[str, float or None]
        ``unattainable_fraction`` [-], ``allocation_error_max`` [N, N m],
        ``fault_deviation_max_m`` [m] and ``fault_recovery_time_s`` [s] (None without a
        fault within the run, or, for the recovery, when it never settles).
    """
    if signals.allocation_attainable is None or signals.wrench_allocated is None:
        return {}
    gap = allocation_gap(signals)
    result: dict[str, float | None] = {
        "unattainable_fraction": float(np.mean(signals.allocation_attainable < 0.5)),
        "allocation_error_max": float(gap.max(initial=0.0)),
        "fault_deviation_max_m": None,
        "fault_recovery_time_s": None,
    }
    onset = float(signals.fault_onset_s)
    t = np.asarray(signals.time_s, dtype=float)
    if not math.isfinite(onset) or onset > t[-1]:
        return result
    rows = (t >= onset) & (t <= fault_horizon_s(onset))
    e = np.linalg.norm(np.asarray(signals.position_error, dtype=float)[rows], axis=1)
    d = np.abs(e - e[0])
    outside = np.flatnonzero(d > FAULT_TOLERANCE_M)
    result["fault_deviation_max_m"] = float(d.max())
    if outside.size == 0:
        result["fault_recovery_time_s"] = 0.0
    elif outside[-1] < d.size - 1:
        result["fault_recovery_time_s"] = float(t[rows][outside[-1] + 1] - onset)
    return result
