"""Estimation-error metrics: how far what the controllers were given is from the truth.

Over the rows ``rows`` (the perturbation window, or the whole run):

- ``estimation_error_rms_m`` = √mean ‖p̂ − p‖² [m];
- ``estimation_error_rms_mps`` = √mean ‖v̂ − v‖² [m/s] of the linear body velocity the
  controllers measure (over ground, or relative to the water: ``nu_measured_truth``);
- ``estimation_error_rms_deg`` = √mean ϑ² [deg], ϑ the angle of R̂ᵀ R,
  ϑ = atan2(‖vee(E − Eᵀ)‖/2, (tr E − 1)/2), E = R̂ᵀ R.

In ideal mode all three are zero (up to rounding in the water-relative velocity).

:func:`estimation_errors` computes them from a run's whole signals; ``runs.metrics.stream``
from its chunks, with the same per-row terms (:func:`squared_errors`) summed as they arrive.
"""

from __future__ import annotations

import math

import numpy as np

from odin_sim.common.frames import rotation_matrices
from odin_sim.runs.signals import RunSignals


def attitude_error_rad(eta_hat: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """(n,) angle ϑ [rad] of E = R̂ᵀ R: ϑ = atan2(‖vee(E − Eᵀ)‖ / 2, (tr E − 1) / 2).

    Parameters
    ----------
    eta_hat, eta : numpy.ndarray
        (n, 6) estimated and true poses; only the ZYX Euler angles (columns 3-5) [rad] are
        read.

    Returns
    -------
    numpy.ndarray
        (n,) the angle of the rotation between them [rad], in [0, π].
    """
    Rh = rotation_matrices(eta_hat[:, 3], eta_hat[:, 4], eta_hat[:, 5])
    R = rotation_matrices(eta[:, 3], eta[:, 4], eta[:, 5])
    E = np.einsum("nji,njk->nik", Rh, R)
    skew = np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]])
    sin = 0.5 * np.linalg.norm(skew, axis=0)
    cos = 0.5 * (E[:, 0, 0] + E[:, 1, 1] + E[:, 2, 2] - 1.0)
    return np.arctan2(sin, cos)


KEYS = ("estimation_error_rms_m", "estimation_error_rms_mps", "estimation_error_rms_deg")


def _rms(x: np.ndarray) -> float | None:
    return float(math.sqrt(np.mean(x))) if x.size else None


def squared_errors(
    signals: RunSignals, rows: slice | np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Per row of ``rows``: ‖p̂ − p‖² [m²], ‖v̂ − v‖² [m²/s²], ϑ² [rad²]; None without an
    estimate.

    Where the measurement equals the truth bit for bit (ideal sensing), the three are zeros
    without the rotation matrices: the formulas give exactly 0 there (E = Rᵀ R is then
    symmetric to the last bit, so vee(E − Eᵀ) = 0 and ϑ = atan2(0, cos ϑ) = 0; tested).

    Parameters
    ----------
    signals : RunSignals
        A run's signals; ``eta_measured`` and ``nu_measured`` hold the estimate.
    rows : slice or numpy.ndarray
        The rows to take.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray] or None
        The squared position error [m²] (in W), the squared body-velocity error [m²/s²]
        (against ``nu_measured_truth`` when recorded, else ν) and the squared attitude
        error [rad²], each (len(rows),); None when no estimate was recorded.
    """
    if signals.eta_measured is None or signals.nu_measured is None:
        return None
    eta, eta_hat = signals.eta[rows], signals.eta_measured[rows]
    truth = signals.nu if signals.nu_measured_truth is None else signals.nu_measured_truth
    v_hat, v = signals.nu_measured[rows, :3], truth[rows, :3]
    if np.array_equal(eta_hat, eta) and np.array_equal(v_hat, v):
        zeros = np.zeros(eta.shape[0])
        return zeros, zeros.copy(), zeros.copy()
    dv = v_hat - v
    dp = eta_hat[:, :3] - eta[:, :3]
    angle = attitude_error_rad(eta_hat, eta)
    return np.sum(dp * dp, axis=1), np.sum(dv * dv, axis=1), angle**2


def estimation_errors(signals: RunSignals, rows: slice | np.ndarray) -> dict[str, float | None]:
    """The three RMS estimation errors over ``rows`` (None when no estimate was recorded).

    Parameters
    ----------
    signals : RunSignals
        A run's signals.
    rows : slice or numpy.ndarray
        The rows to average over.

    Returns
    -------
    dict[str, float or None]
        ``estimation_error_rms_m`` [m], ``estimation_error_rms_mps`` [m/s],
        ``estimation_error_rms_deg`` [deg]; each None without an estimate or rows.
    """
    terms = squared_errors(signals, rows)
    if terms is None:
        return dict.fromkeys(KEYS)
    dp2, dv2, angle2 = terms
    return {
        KEYS[0]: _rms(dp2),
        KEYS[1]: _rms(dv2),
        KEYS[2]: None if angle2.size == 0 else math.degrees(math.sqrt(np.mean(angle2))),
    }
