"""Desired position paths p_d(t) and the point reference velocity / sliding variable.

Paths are frozen dataclasses with one method, ``sample(t) -> (p, v, a)``, vectorized over a
time grid: a run precomputes p_d, ṗ_d and p̈_d on its control-rate grid before it starts, so
this part is plain NumPy. Positions are in the world frame W (z up), see
``docs/formulation.md`` §1; the desired attitude is zero and is not part of a
path.

- :class:`PointPath`: a fixed set point.
- :class:`PaperPath`: the paper's experiment (Section 4): reach the start-tracking point, then
  follow the straight line to the finish with a rest-to-rest minimum-jerk timing law.
- :class:`HelixPath`: a vertical-axis helix entered from rest with a smooth speed ramp.

The reference-velocity kernels (Eq. 35-37) are numba ``@njit(cache=True, _nrt=True)`` so a
closed-loop kernel can call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numba import njit

from odin_sim.common import validation as check
from odin_sim.control.kinematics import jacobian_inv_into, wrap_angle

__all__ = [
    "PAPER_FINISH_M",
    "PAPER_INITIAL_M",
    "PAPER_START_TRACKING_M",
    "HelixPath",
    "PaperPath",
    "PathSample",
    "PointPath",
    "PositionPath",
    "minimum_jerk",
    "point_reference_velocity",
    "point_reference_velocity_into",
    "pose_error",
    "pose_error_into",
    "sliding_variable",
]

PAPER_INITIAL_M: tuple[float, float, float] = (0.0, 1.0, 0.0)
"""Vehicle's initial position in the paper's experiment [m] (Section 4)."""
PAPER_START_TRACKING_M: tuple[float, float, float] = (1.5, 0.0, -1.2)
"""Start-tracking point of the paper's experiment [m] (Section 4)."""
PAPER_FINISH_M: tuple[float, float, float] = (10.0, 0.0, 0.0)
"""Finish point of the paper's experiment, where the run ends [m] (Section 4)."""

PathSample = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(p, v, a): desired position [m], velocity [m/s], acceleration [m/s²], each shape (N, 3)."""


class PositionPath(Protocol):
    """What every desired position path provides."""

    def sample(self, t: np.ndarray) -> PathSample:
        """Desired position, velocity and acceleration at times ``t`` [s].

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s] (a scalar is taken as one time); a non-finite time is a ValueError.

        Returns
        -------
        PathSample
            p (N, 3) [m], v (N, 3) [m/s] and a (N, 3) [m/s²], in W.
        """
        ...


# --------------------------------------------------------------------------- validation


def _vector3(owner: str, name: str, value: object) -> np.ndarray:
    """Three finite numbers as a read-only float64 (3,) array (rules: common.validation)."""
    return check.vector(name, value, 3, owner=owner)


def _scalar(owner: str, name: str, value: object, *, positive: bool) -> float:
    """A finite real number (> 0 if ``positive``) as a float (rules: common.validation)."""
    return check.real(name, value, owner=owner, gt=0.0 if positive else None)


def _time_grid(owner: str, t: np.ndarray) -> np.ndarray:
    """Return t as a 1-D finite float64 array (a scalar becomes length 1) or raise."""
    arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if arr.ndim != 1:
        raise ValueError(f"{owner}.sample: t must be a scalar or 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{owner}.sample: t must be finite")
    return arr


# --------------------------------------------------------------------------- timing law


def minimum_jerk(t: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest minimum-jerk (quintic) timing law and its derivatives.

    .. math::

        s(\\tau) = 10\\tau^3 - 15\\tau^4 + 6\\tau^5, \\qquad \\tau = \\operatorname{clip}(t/T, 0, 1)

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time since the start of the move [s]; values outside [0, T] are clamped.
    duration_s : float
        Duration T of the move [s], > 0.

    Returns
    -------
    s, s_dot, s_ddot : ndarray, shape (N,)
        Progress [-], its rate [1/s] and its second derivative [1/s²]; s goes 0 → 1 and both
        derivatives vanish at both ends.
    """
    tau = np.clip(np.asarray(t, dtype=np.float64) / duration_s, 0.0, 1.0)
    tau2 = tau * tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    s_dot = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / duration_s
    s_ddot = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2) / duration_s**2
    return s, s_dot, s_ddot


def _segment(t: np.ndarray, start: np.ndarray, end: np.ndarray, duration_s: float) -> PathSample:
    """Minimum-jerk straight-line move from start to end over [0, duration_s], clamped outside."""
    s, s_dot, s_ddot = minimum_jerk(t, duration_s)
    d = end - start
    return (
        start + s[:, None] * d,
        s_dot[:, None] * d,
        s_ddot[:, None] * d,
    )


# --------------------------------------------------------------------------- paths


@dataclass(frozen=True)
class PointPath:
    """Constant desired position.

    Attributes
    ----------
    position_m : (3,) set point [m] in W.
    """

    position_m: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_m", _vector3("PointPath", "position_m", self.position_m))

    def sample(self, t: np.ndarray) -> PathSample:
        """Desired position, velocity and acceleration at times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times [s].

        Returns
        -------
        p, v, a : ndarray, shape (N, 3)
            [m], [m/s] (zero), [m/s²] (zero).
        """
        n = _time_grid("PointPath", t).shape[0]
        return np.tile(self.position_m, (n, 1)), np.zeros((n, 3)), np.zeros((n, 3))


@dataclass(frozen=True)
class PaperPath:
    """The paper's experiment path (Section 4): approach, straight line, hold.

    - ``0 <= t < approach_duration_s``: approach. ``"step"`` holds the start-tracking point as
      a set point from t = 0 (the paper's literal reading: the vehicle is released at
      ``initial_m`` with the set point elsewhere); ``"smooth"`` moves the desired position from
      ``initial_m`` to ``start_tracking_m`` with a rest-to-rest minimum-jerk law.
    - ``tracking_start_s <= t < end_s``: rest-to-rest minimum-jerk move along the straight line
      from ``start_tracking_m`` to ``finish_m``.
    - ``t >= end_s``: holds ``finish_m``. Times before 0 give the t = 0 value.

    Attributes
    ----------
    initial_m : (3,) vehicle's initial position [m] (paper: [0, 1, 0]).
    start_tracking_m : (3,) start of the line [m] (paper: [1.5, 0, -1.2]).
    finish_m : (3,) end of the line [m] (paper: [10, 0, 0]).
    approach : "step" or "smooth", see above.
    approach_duration_s : duration of the approach phase [s], > 0.
    line_duration_s : duration of the line move [s], > 0. The paper gives no speed; the
        peak speed is ``1.875 * |finish - start| / line_duration_s``.
    """

    initial_m: np.ndarray
    start_tracking_m: np.ndarray
    finish_m: np.ndarray
    approach: Literal["step", "smooth"]
    approach_duration_s: float
    line_duration_s: float

    def __post_init__(self) -> None:
        for name in ("initial_m", "start_tracking_m", "finish_m"):
            object.__setattr__(self, name, _vector3("PaperPath", name, getattr(self, name)))
        check.choice("approach", self.approach, ("step", "smooth"), owner="PaperPath")
        for name in ("approach_duration_s", "line_duration_s"):
            value = _scalar("PaperPath", name, getattr(self, name), positive=True)
            object.__setattr__(self, name, value)

    @classmethod
    def from_paper(
        cls,
        approach: Literal["step", "smooth"],
        approach_duration_s: float,
        line_duration_s: float,
    ) -> PaperPath:
        """The path with the paper's three points; the timing is the caller's choice.

        Parameters
        ----------
        approach : {"step", "smooth"}
            The approach phase's law (see the class).
        approach_duration_s : float
            Duration of the approach [s], > 0.
        line_duration_s : float
            Duration of the line move [s], > 0.

        Returns
        -------
        PaperPath
            Initial point [0, 1, 0] m, start-tracking point [1.5, 0, −1.2] m and finish
            point [10, 0, 0] m in W (Section 4).
        """
        return cls(
            initial_m=np.array(PAPER_INITIAL_M),
            start_tracking_m=np.array(PAPER_START_TRACKING_M),
            finish_m=np.array(PAPER_FINISH_M),
            approach=approach,
            approach_duration_s=approach_duration_s,
            line_duration_s=line_duration_s,
        )

    @property
    def tracking_start_s(self) -> float:
        """Time at which the line move begins [s]."""
        return self.approach_duration_s

    @property
    def end_s(self) -> float:
        """Time at which the desired position reaches the finish [s]."""
        return self.approach_duration_s + self.line_duration_s

    def sample(self, t: np.ndarray) -> PathSample:
        """Desired position, velocity and acceleration at times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times [s].

        Returns
        -------
        p, v, a : ndarray, shape (N, 3)
            [m], [m/s], [m/s²] in W.
        """
        t = _time_grid("PaperPath", t)
        p, v, a = _segment(
            t - self.tracking_start_s, self.start_tracking_m, self.finish_m, self.line_duration_s
        )
        approaching = t < self.tracking_start_s
        if np.any(approaching):
            if self.approach == "smooth":
                pa, va, aa = _segment(
                    t[approaching], self.initial_m, self.start_tracking_m, self.approach_duration_s
                )
            else:
                n = int(np.count_nonzero(approaching))
                pa, va, aa = np.tile(self.start_tracking_m, (n, 1)), 0.0, 0.0
            p[approaching], v[approaching], a[approaching] = pa, va, aa
        return p, v, a


@dataclass(frozen=True)
class HelixPath:
    """Vertical-axis helix entered from rest.

    .. math::

        p_d(t) = c + \\begin{bmatrix} r\\cos(\\varphi_0 + \\sigma\\varphi(t)) \\\\
            r\\sin(\\varphi_0 + \\sigma\\varphi(t)) \\\\ h\\,\\varphi(t) / 2\\pi \\end{bmatrix}

    with σ = +1 (counterclockwise seen from above) or -1, and phase φ(t) whose rate ramps from 0
    to Ω = 2π / period_s over ``ramp_duration_s`` along the minimum-jerk profile, so that φ̇ and
    φ̈ vanish at t = 0: p, v and a are continuous there with the hold at p_d(0) for t < 0.

    Attributes
    ----------
    center_m : (3,) point on the helix axis at the starting height [m] in W.
    radius_m : helix radius r [m], > 0.
    rise_per_turn_m : height gained per turn h [m]; negative descends, 0 gives a circle.
    period_s : duration of one turn at full speed [s], > 0.
    ramp_duration_s : duration of the speed ramp [s], > 0; default one period.
    phase0_rad : azimuth of the starting point about the axis [rad].
    counterclockwise : direction of travel seen from above (+z).
    """

    center_m: np.ndarray
    radius_m: float
    rise_per_turn_m: float
    period_s: float
    ramp_duration_s: float | None = None
    phase0_rad: float = 0.0
    counterclockwise: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_m", _vector3("HelixPath", "center_m", self.center_m))
        for name, positive in (
            ("radius_m", True),
            ("rise_per_turn_m", False),
            ("period_s", True),
            ("phase0_rad", False),
        ):
            value = _scalar("HelixPath", name, getattr(self, name), positive=positive)
            object.__setattr__(self, name, value)
        ramp = self.period_s if self.ramp_duration_s is None else self.ramp_duration_s
        ramp = _scalar("HelixPath", "ramp_duration_s", ramp, positive=True)
        object.__setattr__(self, "ramp_duration_s", ramp)
        check.boolean("counterclockwise", self.counterclockwise, owner="HelixPath")

    @property
    def angular_speed_rad_s(self) -> float:
        """Full-speed phase rate Ω = 2π / period_s [rad/s]."""
        return 2.0 * math.pi / self.period_s

    def phase(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Phase φ(t) [rad] travelled since t = 0 and its first two derivatives.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times [s]; φ = 0 for t <= 0.

        Returns
        -------
        phi, phi_dot, phi_ddot : ndarray, shape (N,)
            [rad], [rad/s], [rad/s²].
        """
        t = _time_grid("HelixPath", t)
        T = float(self.ramp_duration_s)  # type: ignore[arg-type]
        omega = self.angular_speed_rad_s
        s, s_dot, _ = minimum_jerk(t, T)
        tau = np.clip(t / T, 0.0, 1.0)
        # ∫ s dt over the ramp: T (2.5 τ⁴ - 3 τ⁵ + τ⁶); afterwards linear at Ω.
        ramp_integral = T * tau**4 * (2.5 - 3.0 * tau + tau * tau)
        phi = omega * (ramp_integral + np.maximum(t - T, 0.0))
        return phi, omega * s, omega * s_dot

    def sample(self, t: np.ndarray) -> PathSample:
        """Desired position, velocity and acceleration at times ``t``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Times [s].

        Returns
        -------
        p, v, a : ndarray, shape (N, 3)
            [m], [m/s], [m/s²] in W.
        """
        phi, dphi, ddphi = self.phase(t)
        sigma = 1.0 if self.counterclockwise else -1.0
        ang = self.phase0_rad + sigma * phi
        c, s = np.cos(ang), np.sin(ang)
        r = self.radius_m
        k = self.rise_per_turn_m / (2.0 * math.pi)
        p = np.empty((phi.shape[0], 3))
        v = np.empty_like(p)
        a = np.empty_like(p)
        p[:, 0] = self.center_m[0] + r * c
        p[:, 1] = self.center_m[1] + r * s
        p[:, 2] = self.center_m[2] + k * phi
        w = sigma * dphi
        dw = sigma * ddphi
        v[:, 0] = -r * s * w
        v[:, 1] = r * c * w
        v[:, 2] = k * dphi
        a[:, 0] = -r * (s * dw + c * w * w)
        a[:, 1] = r * (c * dw - s * w * w)
        a[:, 2] = k * ddphi
        return p, v, a


# --------------------------------------------------------------------------- kernels


@njit(cache=True, _nrt=True)
def pose_error_into(eta: np.ndarray, eta_d: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write Δη = η − η_d into out, angles wrapped (see :func:`pose_error`).

    Parameters
    ----------
    eta, eta_d : ndarray, shape (6,)
        Actual and desired pose [m, rad].
    out : ndarray, shape (6,)
        Overwritten with Δη.

    Returns
    -------
    ndarray, shape (6,)
        ``out``: position rows [m] in W, angle rows [rad] wrapped to (−π, π].
    """
    for i in range(3):
        out[i] = eta[i] - eta_d[i]
    for i in range(3, 6):
        out[i] = wrap_angle(eta[i] - eta_d[i])
    return out


@njit(cache=True, _nrt=True)
def pose_error(eta: np.ndarray, eta_d: np.ndarray) -> np.ndarray:
    """Pose error Δη = η − η_d (Eq. 37) with the angle rows wrapped to (-π, π].

    Parameters
    ----------
    eta, eta_d : ndarray, shape (6,)
        Actual and desired pose [m, rad].

    Returns
    -------
    ndarray, shape (6,)
        [m, rad].
    """
    return pose_error_into(eta, eta_d, np.empty(6))


@njit(cache=True, _nrt=True)
def point_reference_velocity_into(
    eta: np.ndarray,
    eta_d: np.ndarray,
    eta_d_dot: np.ndarray,
    lam: float,
    jinv_work: np.ndarray,
    out: np.ndarray,
) -> np.ndarray:
    """Allocation-free :func:`point_reference_velocity`.

    Parameters
    ----------
    eta, eta_d : ndarray, shape (6,)
        Actual and desired pose [m, rad].
    eta_d_dot : ndarray, shape (6,)
        Desired pose rate [m/s, rad/s] in W / Euler rates.
    lam : float
        Error gain λ [1/s].
    jinv_work : ndarray, shape (6, 6)
        Scratch; holds :math:`J^{-1}(\\eta)` on return.
    out : ndarray, shape (6,)
        Overwritten with ν_r.

    Returns
    -------
    ndarray, shape (6,)
        ``out``: ν_r [m/s, rad/s] in B.

    Raises
    ------
    ValueError
        Near the Euler singularity (see :mod:`control.kinematics`).
    """
    jacobian_inv_into(eta, jinv_work)
    # out temporarily holds eta_r_dot = eta_d_dot - lam * delta_eta
    pose_error_into(eta, eta_d, out)
    for i in range(6):
        out[i] = eta_d_dot[i] - lam * out[i]
    e0, e1, e2, e3, e4, e5 = out[0], out[1], out[2], out[3], out[4], out[5]
    for i in range(6):
        out[i] = (
            jinv_work[i, 0] * e0
            + jinv_work[i, 1] * e1
            + jinv_work[i, 2] * e2
            + jinv_work[i, 3] * e3
            + jinv_work[i, 4] * e4
            + jinv_work[i, 5] * e5
        )
    return out


@njit(cache=True, _nrt=True)
def point_reference_velocity(
    eta: np.ndarray, eta_d: np.ndarray, eta_d_dot: np.ndarray, lam: float
) -> np.ndarray:
    """Body-frame reference velocity of the point controllers (Eq. 35-37, section 5 reading).

    .. math::

        \\nu_r = J^{-1}(\\eta)\\,(\\dot\\eta_d - \\lambda\\,\\Delta\\eta),
        \\qquad \\Delta\\eta = \\eta - \\eta_d \\text{ (angles wrapped)}

    The paper's Eq. 36 has λ = 1 implicitly and calls the result η̇_r; it is a body-frame
    velocity because the sliding variable compares it with ν.

    Parameters
    ----------
    eta, eta_d : ndarray, shape (6,)
        Actual and desired pose [m, rad].
    eta_d_dot : ndarray, shape (6,)
        Desired pose rate [m/s, rad/s] in W / Euler rates.
    lam : float
        Error gain λ [1/s].

    Returns
    -------
    ndarray, shape (6,)
        ν_r [m/s, rad/s] in B.

    Raises
    ------
    ValueError
        Near the Euler singularity (see :mod:`control.kinematics`).
    """
    return point_reference_velocity_into(eta, eta_d, eta_d_dot, lam, np.empty((6, 6)), np.empty(6))


@njit(cache=True, _nrt=True)
def sliding_variable(nu: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """Sliding variable s = ν − ν_r (Eq. 35, body frame).

    Parameters
    ----------
    nu, nu_r : ndarray, shape (6,)
        Body velocity and reference velocity [m/s, rad/s].

    Returns
    -------
    ndarray, shape (6,)
        [m/s, rad/s].
    """
    return nu - nu_r
