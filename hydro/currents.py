"""Ocean currents: the water velocity V_c(t) in the world frame and its derivative V̇_c(t).

A current is a frozen description; ``realize(dt, n)`` turns it into the velocities and
accelerations at the times k·dt, k = 0 … n−1, the values the physics reads at the start of
step k. Kinds:

- ``NoCurrent``, ``ConstantCurrent``;
- ``WindowedCurrent``: another current switched on and off with raised-cosine ramps, the
  paper's "perturbation in the middle of the tracking" (a step would make V̇_c, and with it
  the added-mass force, an impulse);
- ``SineNoiseCurrent``: a sine plus coloured noise. The noise is a first-order Gauss–Markov
  (Ornstein–Uhlenbeck) process passed through a first-order low-pass filter, so that the
  current's derivative stays bounded (the Gauss–Markov process alone is not differentiable).
  Both are discretized exactly at the step dt; the same seed gives the same samples, bit for
  bit;
- ``PerAxisCurrent``: the x, y and z components each from a current of its own;
- ``TidalCurrent``: a horizontal current turning on a tidal ellipse once per M2 period, a pure
  function of time (``realize_range`` gives any sub-range of steps, equal bit for bit to the
  same rows of ``realize``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit

from odin_sim.hydro import validation as check


class Current(Protocol):
    """Anything that can produce the current's samples on a uniform time grid."""

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Velocity V_c (n, 3) [m/s] and acceleration V̇_c (n, 3) [m/s^2] at t = k dt."""
        ...


def require_current(name: str, value: object) -> Current:
    """``value`` if it is a current (has ``realize``); otherwise a ValueError naming ``name``."""
    if not callable(getattr(value, "realize", None)):
        raise ValueError(
            f"{name}: expected a current (NoCurrent, ConstantCurrent, WindowedCurrent, "
            f"SineNoiseCurrent, PerAxisCurrent or TidalCurrent), got {value!r}"
        )
    return value  # type: ignore[return-value]


def _vector3(name: str, value: object) -> tuple[float, float, float]:
    """Three finite numbers (or one, broadcast) as a tuple [m/s]."""
    x, y, z = check.vector(name, value, 3, broadcast=True).tolist()
    return (x, y, z)


def _times(dt: float, n: int) -> np.ndarray:
    """The sample times k·dt [s], k = 0 … n−1."""
    dt = check.positive("dt", dt)
    return np.arange(check.integer("n", n, ge=0)) * dt


@dataclass(frozen=True)
class NoCurrent:
    """Still water."""

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        _times(dt, n)
        return np.zeros((n, 3)), np.zeros((n, 3))


@dataclass(frozen=True)
class ConstantCurrent:
    """A uniform current of constant velocity ``velocity_mps`` [m/s] in W."""

    velocity_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_mps", _vector3("velocity_mps", self.velocity_mps))

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        _times(dt, n)
        return np.tile(np.asarray(self.velocity_mps), (n, 1)), np.zeros((n, 3))


@dataclass(frozen=True)
class WindowedCurrent:
    """``inner`` active from ``start_s`` to ``end_s`` [s], with raised-cosine ramps of ``ramp_s``.

    The ramp up ends at ``start_s + ramp_s``; the ramp down starts at ``end_s``. Outside the
    window the water is still.
    """

    inner: Current
    start_s: float
    end_s: float
    ramp_s: float = 1.0

    def __post_init__(self) -> None:
        require_current("inner", self.inner)
        check.nonnegative("start_s", self.start_s)
        check.real("end_s", self.end_s, gt=self.start_s)
        # The ramp up [start, start + ramp] and the ramp down [end, end + ramp] must not
        # overlap, and the full strength must be reached before the ramp down begins: with
        # ramp_s > end_s − start_s the envelope would jump from < 1 to 1 at start + ramp (or
        # from 1 to the ramp-down value at end), a step in V_c whose impulse V̇_c misses.
        check.real("ramp_s", self.ramp_s, ge=0.0, le=self.end_s - self.start_s)

    def envelope(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Window weight w(t) in [0, 1] and its derivative ẇ(t) [1/s]."""
        w = np.zeros_like(t)
        w_dot = np.zeros_like(t)
        ramp = self.ramp_s
        full = (t >= self.start_s + ramp) & (t <= self.end_s)
        w[full] = 1.0
        if ramp > 0:
            up = (t >= self.start_s) & (t < self.start_s + ramp)
            phase = (t[up] - self.start_s) / ramp
            w[up] = 0.5 * (1.0 - np.cos(np.pi * phase))
            w_dot[up] = 0.5 * np.pi / ramp * np.sin(np.pi * phase)
            down = (t > self.end_s) & (t < self.end_s + ramp)
            phase = (t[down] - self.end_s) / ramp
            w[down] = 0.5 * (1.0 + np.cos(np.pi * phase))
            w_dot[down] = -0.5 * np.pi / ramp * np.sin(np.pi * phase)
        return w, w_dot

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        t = _times(dt, n)
        velocity, acceleration = self.inner.realize(dt, n)
        w, w_dot = self.envelope(t)
        return w[:, None] * velocity, w[:, None] * acceleration + w_dot[:, None] * velocity


@dataclass(frozen=True)
class SineNoiseCurrent:
    """V_c = mean + amplitude · sin(2π f t + phase) + filtered Gauss–Markov noise, per axis.

    Attributes
    ----------
    amplitude_mps : (3,) sine amplitude [m/s]
    frequency_hz : sine frequency f [Hz]
    mean_mps : (3,) constant part [m/s]
    phase_rad : sine phase [rad]
    noise_std_mps : (3,) stationary standard deviation of the Gauss–Markov process [m/s]
    noise_correlation_time_s : its correlation time T_c [s]
    noise_filter_time_s : time constant T_f of the low-pass filter after it [s]; bounds
        |d/dt noise| by |n − n_f| / T_f
    seed : seed of the noise (NumPy PCG64)
    """

    amplitude_mps: tuple[float, float, float]
    frequency_hz: float
    mean_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phase_rad: float = 0.0
    noise_std_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise_correlation_time_s: float = 5.0
    noise_filter_time_s: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude_mps", _vector3("amplitude_mps", self.amplitude_mps))
        object.__setattr__(self, "mean_mps", _vector3("mean_mps", self.mean_mps))
        sx, sy, sz = check.vector(
            "noise_std_mps", self.noise_std_mps, 3, ge=0.0, broadcast=True
        ).tolist()
        object.__setattr__(self, "noise_std_mps", (sx, sy, sz))
        check.nonnegative("frequency_hz", self.frequency_hz)
        check.real("phase_rad", self.phase_rad)
        check.positive("noise_correlation_time_s", self.noise_correlation_time_s)
        check.positive("noise_filter_time_s", self.noise_filter_time_s)
        check.integer("seed", self.seed, ge=0)

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        t = _times(dt, n)
        omega = 2.0 * np.pi * self.frequency_hz
        amplitude = np.asarray(self.amplitude_mps)
        velocity = (
            np.asarray(self.mean_mps) + np.sin(omega * t + self.phase_rad)[:, None] * amplitude
        )
        acceleration = omega * np.cos(omega * t + self.phase_rad)[:, None] * amplitude
        noise, noise_rate = self._filtered_noise(dt, n)
        return velocity + noise, acceleration + noise_rate

    def _filtered_noise(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Filtered Gauss–Markov noise (n, 3) [m/s] and its exact derivative [m/s^2]."""
        std = np.asarray(self.noise_std_mps)
        if n == 0 or not np.any(std > 0):
            return np.zeros((n, 3)), np.zeros((n, 3))
        rng = np.random.Generator(np.random.PCG64(self.seed))
        decay = math.exp(-dt / self.noise_correlation_time_s)
        innovation_std = std * math.sqrt(1.0 - decay * decay)
        white = rng.standard_normal((n, 3))
        alpha = 1.0 - math.exp(-dt / self.noise_filter_time_s)
        gauss_markov, filtered = _gauss_markov_filtered(white, std, decay, innovation_std, alpha)
        rate = (gauss_markov - filtered) / self.noise_filter_time_s
        return filtered, rate


@dataclass(frozen=True)
class PerAxisCurrent:
    """Each world axis from its own current: x from ``x``'s x component, and so on."""

    x: Current = field(default_factory=NoCurrent)
    y: Current = field(default_factory=NoCurrent)
    z: Current = field(default_factory=NoCurrent)

    def __post_init__(self) -> None:
        for axis in ("x", "y", "z"):
            require_current(axis, getattr(self, axis))

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        velocity = np.zeros((n, 3))
        acceleration = np.zeros((n, 3))
        for axis, current in enumerate((self.x, self.y, self.z)):
            v, a = current.realize(dt, n)
            velocity[:, axis] = v[:, axis]
            acceleration[:, axis] = a[:, axis]
        return velocity, acceleration


@njit(cache=True)
def _gauss_markov_filtered(
    white: np.ndarray, std: np.ndarray, decay: float, innovation_std: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretizations of the Gauss–Markov process n and its low-pass filtered n_f.

    n[k] = e^{−dt/T_c} n[k−1] + σ √(1 − e^{−2dt/T_c}) w[k], started in the stationary law;
    n_f[k] = n_f[k−1] + (1 − e^{−dt/T_f}) (n[k−1] − n_f[k−1]), started at n[0].
    """
    n = white.shape[0]
    gauss_markov = np.empty((n, 3))
    filtered = np.empty((n, 3))
    for i in range(3):
        gauss_markov[0, i] = std[i] * white[0, i]
        filtered[0, i] = gauss_markov[0, i]
    for k in range(1, n):
        for i in range(3):
            gauss_markov[k, i] = decay * gauss_markov[k - 1, i] + innovation_std[i] * white[k, i]
            filtered[k, i] = filtered[k - 1, i] + alpha * (
                gauss_markov[k - 1, i] - filtered[k - 1, i]
            )
    return gauss_markov, filtered


M2_PERIOD_S = 12.42 * 3600.0
"""Period of the principal lunar semidiurnal tide M2, 12.42 h = 44712 s [s] (the constituent's
period is 12.4206 h = 44714.2 s; 12.42 h is the rounding the survey mission is specified with)."""


@dataclass(frozen=True)
class TidalCurrent:
    """A horizontal tidal current on an ellipse, turning once per ``period_s`` (M2 by default).

    .. math::

        V_c(t) = R(\\theta) \\begin{bmatrix} a \\cos(\\omega t - \\varphi) \\\\
            \\sigma b \\sin(\\omega t - \\varphi) \\\\ 0 \\end{bmatrix}, \\qquad
        \\dot V_c(t) = \\omega R(\\theta) \\begin{bmatrix} -a \\sin(\\omega t - \\varphi)
            \\\\ \\sigma b \\cos(\\omega t - \\varphi) \\\\ 0 \\end{bmatrix},
        \\qquad \\omega = 2\\pi / T

    in W (z up), R(θ) the rotation by θ about +z. The tip of V_c runs along the tidal ellipse of
    semi-axes a (major) and b (minor): at full strength a along the major axis (direction θ from
    +x, counterclockwise seen from above) at t = φ/ω (+ kT), b along the minor axis (θ + 90°
    times σ) a quarter period later. σ = +1 turns counterclockwise seen from above (+z), −1
    clockwise; b = 0 is a rectilinear (reversing) tide. V̇_c is the exact derivative, no
    random state: the value at step k depends on k·dt alone.

    Attributes
    ----------
    major_mps : a, current speed along the major axis at full strength [m/s], >= 0
    minor_mps : b, along the minor axis [m/s], 0 <= b <= a
    orientation_rad : θ, direction of the major axis from +x, counterclockwise seen from above
        [rad]
    phase_rad : φ, the phase at t = 0 is −φ [rad]
    period_s : T [s], > 0; default :data:`M2_PERIOD_S`
    counterclockwise : σ = +1 if true, −1 if false
    """

    major_mps: float
    minor_mps: float = 0.0
    orientation_rad: float = 0.0
    phase_rad: float = 0.0
    period_s: float = M2_PERIOD_S
    counterclockwise: bool = True

    def __post_init__(self) -> None:
        major = check.nonnegative("major_mps", self.major_mps)
        object.__setattr__(self, "major_mps", major)
        object.__setattr__(
            self, "minor_mps", check.real("minor_mps", self.minor_mps, ge=0.0, le=major)
        )
        object.__setattr__(
            self, "orientation_rad", check.real("orientation_rad", self.orientation_rad)
        )
        object.__setattr__(self, "phase_rad", check.real("phase_rad", self.phase_rad))
        object.__setattr__(self, "period_s", check.positive("period_s", self.period_s))
        check.boolean("counterclockwise", self.counterclockwise)

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] at the times ``t`` (n,) [s]."""
        t = np.asarray(t, dtype=np.float64)
        omega = 2.0 * math.pi / self.period_s
        angle = omega * t - self.phase_rad
        cos, sin = np.cos(angle), np.sin(angle)
        sigma_b = self.minor_mps if self.counterclockwise else -self.minor_mps
        c, s = math.cos(self.orientation_rad), math.sin(self.orientation_rad)
        along, across = self.major_mps * cos, sigma_b * sin  # in the ellipse's axes [m/s]
        along_rate, across_rate = -omega * self.major_mps * sin, omega * sigma_b * cos
        velocity = np.zeros((t.shape[0], 3))
        acceleration = np.zeros((t.shape[0], 3))
        velocity[:, 0] = c * along - s * across
        velocity[:, 1] = s * along + c * across
        acceleration[:, 0] = c * along_rate - s * across_rate
        acceleration[:, 1] = s * along_rate + c * across_rate
        return velocity, acceleration

    def realize_range(self, dt: float, first: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``first`` … ``first + n − 1`` of ``realize(dt, ·)``: the values at k·dt [s].

        Each row is computed from its own k alone, so any split of a run into ranges gives
        the whole run's rows bit for bit.
        """
        check.positive("dt", dt)
        first = check.integer("first", first, ge=0)
        n = check.integer("n", n, ge=0)
        return self.at(np.arange(first, first + n) * dt)

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        return self.realize_range(dt, 0, n)
