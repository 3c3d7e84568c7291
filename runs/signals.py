"""The signals one closed-loop run produces, at the control rate: what metrics and recordings read.

Every array has one row per control step; rows are in time order. Frames follow
``docs/formulation.md`` §1: W is the world frame (z up), B the body frame.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from odin_sim.control.regions import Region


@dataclass(frozen=True)
class RunSignals:
    """Full-rate time series of one run.

    Attributes
    ----------
    time_s : (N,) sample times [s]
    eta : (N, 6) pose [x, y, z (m, in W); phi, theta, psi (rad, ZYX Euler)]
    nu : (N, 6) body velocity [u, v, w (m/s); p, q, r (rad/s)], over ground, in B
    position_desired : (N, 3) desired position p_d [m] in W (the region's centre for the
        region controller)
    position_error : (N, 3) p - p_d [m] in W
    wrench_command : (N, 6) body wrench the controller asked for [N, N m] in B
    wrench_realized : (N, 6) body wrench the thrusters produced, B @ thrust [N, N m] in B
    thrust_command : (N, 8) thruster commands after allocation and saturation [N]
    thrust : (N, 8) realized (lagged) thruster forces [N]
    current : (N, 3) water velocity V_c [m/s] in W
    sliding : (N, 6) sliding variable s [m/s, rad/s]
    region_radius_m : bounding radius of the objective region [m] for the region controller
        (inf for a box with a free axis), NaN for point controllers; figures and recordings
        draw a sphere of it
    perturbation_window_s : (start, end) of the perturbation [s]; (nan, nan) when none
    eta_measured, nu_measured : (N, 6) the pose and body velocity the controller was given
        (the measurement stage's output; ``eta`` and ``nu`` are the truth); None when not
        recorded
    region : the objective region itself for the region controller (its inside test and
        distance give the metrics), None for point controllers; None with a finite
        ``region_radius_m`` means a sphere of that radius
    wrench_allocated : (N, 6) the wrench the allocator expected to realize [N, N m] in B (its
        own model of the thrusters: B·u for the blind allocator); None when not recorded
    allocation_attainable : (N,) 1 where the demanded wrench was attainable (blind: no
        scaling), else 0; None when not recorded
    fault_onset_s : onset of the first thruster fault [s]; nan without faults
    nu_measured_truth : (N, 6) the true value of what ``nu_measured`` measures: ν over ground,
        or relative to the water with ``velocity_feedback = "water"``; None when not recorded
    """

    time_s: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    position_desired: np.ndarray
    position_error: np.ndarray
    wrench_command: np.ndarray
    wrench_realized: np.ndarray
    thrust_command: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    sliding: np.ndarray
    region_radius_m: float
    perturbation_window_s: tuple[float, float]
    eta_measured: np.ndarray | None = None
    nu_measured: np.ndarray | None = None
    region: Region | None = None
    wrench_allocated: np.ndarray | None = None
    allocation_attainable: np.ndarray | None = None
    fault_onset_s: float = float("nan")
    nu_measured_truth: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        """Number of rows."""
        return int(self.time_s.shape[0])

    @property
    def sample_rate_hz(self) -> float:
        """Rate of the rows [Hz] (uniform sampling is assumed)."""
        return float((self.n_samples - 1) / (self.time_s[-1] - self.time_s[0]))


def downsample_indices(signals: RunSignals, rate_hz: float) -> np.ndarray:
    """Row indices kept at ``rate_hz``: every k-th row from the first, k >= 1.

    k = round(sample rate / rate); all rows when the run is slower than that.
    """
    n = signals.n_samples
    if n < 2:
        return np.arange(n)
    stride = max(1, round(signals.sample_rate_hz / rate_hz))
    return np.arange(0, n, stride)


def downsampled(signals: RunSignals, rate_hz: float) -> RunSignals:
    """``signals`` with only the rows of ``downsample_indices(signals, rate_hz)``."""
    rows = downsample_indices(signals, rate_hz)
    return RunSignals(
        **{
            f.name: value[rows] if isinstance(value, np.ndarray) else value
            for f in fields(signals)
            for value in (getattr(signals, f.name),)
        }
    )
