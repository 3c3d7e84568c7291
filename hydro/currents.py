"""Ocean currents: the water velocity V_c(t) in the world frame and its derivative V̇_c(t).

A current is a frozen description; ``realize(dt, n)`` turns it into the velocities and
accelerations at the times k·dt, k = 0 … n−1, the values the physics reads at the start of
step k. ``sampler(dt)`` gives the same samples piece by piece: a stateful
:class:`CurrentSampler` whose ``next(n)`` returns the next n samples, so that a long run
realizes its current one chunk at a time (``runs.loop.closed_loop``) in memory that does not grow
with its duration. The pieces concatenate to ``realize(dt, n)`` bit for bit, whatever their
sizes (``realize`` is itself ``sampler(dt).next(n)``).

Every kind implements both. A kind that is a pure function of time (no state, no random
draws) implements ``at_times(t) -> (V_c, V̇_c)`` for an (n,) array of times and inherits
``realize`` and ``sampler`` from :class:`TimeFunctionCurrent`; a kind with state (a filter,
a random generator) writes its own sampler that carries the state across calls, as
``SineNoiseCurrent`` does. Kinds:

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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numba import njit

from odin_sim.common import validation as check


class CurrentSampler(Protocol):
    """The samples of one current on the grid k·dt, handed out in order, piece by piece."""

    def next(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """V_c and V̇_c at the next n grid times (k = taken … taken + n − 1).

        Parameters
        ----------
        n : int
            Samples to hand out, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        ...


class Current(Protocol):
    """Anything that can produce the current's samples on a uniform time grid."""

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration of the water at t = k·dt, k = 0 … n − 1.

        Parameters
        ----------
        dt : float
            The grid's step [s] (the physics step).
        n : int
            Samples, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        ...

    def sampler(self, dt: float) -> CurrentSampler:
        """A sampler of the grid k·dt from k = 0: its pieces concatenate to ``realize``.

        Parameters
        ----------
        dt : float
            The grid's step [s].

        Returns
        -------
        CurrentSampler
            Its ``next(n)`` hands out the next n samples.
        """
        ...


def require_current(name: str, value: object) -> Current:
    """``value`` if it is a current (``realize`` and ``sampler``); else a ValueError naming
    ``name``.

    Parameters
    ----------
    name : str
        The field the value was given for (the error names it).
    value : object
        The candidate current.

    Returns
    -------
    Current
        ``value`` itself.
    """
    if not all(callable(getattr(value, m, None)) for m in ("realize", "sampler")):
        raise ValueError(
            f"{name}: expected a current (NoCurrent, ConstantCurrent, WindowedCurrent, "
            f"SineNoiseCurrent, PerAxisCurrent or TidalCurrent: realize(dt, n) and sampler(dt)), "
            f"got {value!r}"
        )
    return value  # type: ignore[return-value]


def _vector3(name: str, value: object) -> tuple[float, float, float]:
    """Three finite numbers (or one, broadcast) as a tuple [m/s]."""
    x, y, z = check.vector(name, value, 3, broadcast=True).tolist()
    return (x, y, z)


class TimeGridSampler:
    """The grid times k·dt [s] of a sampler, handed out in order (the shared clock of the
    samplers below): ``next(n)`` gives k = taken … taken + n − 1, computed as
    ``np.arange(k0, k0 + n) * dt``, the same floats as ``np.arange(N) * dt`` at those k.

    Parameters
    ----------
    dt : float
        The grid's step [s], > 0 (a ValueError otherwise).
    """

    def __init__(self, dt: float) -> None:
        self.dt = check.positive("dt", dt)
        self.taken = 0

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` grid times; the count handed out so far (``taken``) grows by ``n``.

        Parameters
        ----------
        n : int
            Times to hand out, >= 0 (a ValueError otherwise).

        Returns
        -------
        numpy.ndarray
            Times (n,) [s]: k·dt for k = taken … taken + n − 1.
        """
        n = check.integer("n", n, ge=0)
        t = np.arange(self.taken, self.taken + n) * self.dt
        self.taken += n
        return t


class _TimeFunctionSampler:
    """Sampler of a current that is a pure function of time (``at_times``)."""

    def __init__(self, at_times: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
                 dt: float) -> None:  # fmt: skip
        self._at_times = at_times
        self._clock = TimeGridSampler(dt)

    def next(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        return self._at_times(self._clock.next(n))


class TimeFunctionCurrent:
    """Base of the kinds that are pure functions of time: ``at_times`` is all they write.

    ``realize(dt, n)`` is ``at_times`` on the grid k·dt, k = 0 … n − 1, and ``sampler(dt)``
    the same grid piece by piece (each piece the grid's own floats: bit-identical).
    """

    def at_times(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        """The current at the given times.

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        raise NotImplementedError

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``at_times`` at t = k·dt, k = 0 … n − 1 (``sampler(dt).next(n)``).

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.
        n : int
            Samples, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        return self.sampler(dt).next(n)

    def sampler(self, dt: float) -> CurrentSampler:
        """``at_times`` on the grid k·dt from k = 0, piece by piece (no state but the clock).

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.

        Returns
        -------
        CurrentSampler
            Its ``next(n)`` evaluates ``at_times`` at the next n grid times.
        """
        return _TimeFunctionSampler(self.at_times, dt)


@dataclass(frozen=True)
class NoCurrent(TimeFunctionCurrent):
    """Still water."""

    def at_times(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Zero velocity and acceleration at every time.

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s] (only their count is read).

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W, all zeros.
        """
        n = t.shape[0]
        return np.zeros((n, 3)), np.zeros((n, 3))


@dataclass(frozen=True)
class ConstantCurrent(TimeFunctionCurrent):
    """A uniform current of constant velocity ``velocity_mps`` [m/s] in W.

    Attributes
    ----------
    velocity_mps : tuple[float, float, float]
        V_c in W [m/s]; one number is broadcast to the three axes.
    """

    velocity_mps: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_mps", _vector3("velocity_mps", self.velocity_mps))

    def at_times(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``velocity_mps`` at every time, and no acceleration.

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s] (only their count is read).

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] in W, each row ``velocity_mps``, and V̇_c (n, 3) [m/s²], zeros.
        """
        n = t.shape[0]
        return np.tile(np.asarray(self.velocity_mps), (n, 1)), np.zeros((n, 3))


@dataclass(frozen=True)
class WindowedCurrent:
    """``inner`` active from ``start_s`` to ``end_s`` [s], with raised-cosine ramps of ``ramp_s``.

    The ramp up ends at ``start_s + ramp_s``; the ramp down starts at ``end_s``. Outside the
    window the water is still.

    Attributes
    ----------
    inner : Current
        The current while the window is open.
    start_s : float
        Start of the ramp up [s], >= 0.
    end_s : float
        Start of the ramp down [s], > ``start_s``.
    ramp_s : float
        Duration of each raised-cosine ramp [s], 0 <= ramp_s <= end_s − start_s.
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
        """Window weight w(t) in [0, 1] and its derivative ẇ(t) [1/s].

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            w (n,) [-] and ẇ (n,) [1/s].
        """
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
        """The windowed current at t = k·dt, k = 0 … n − 1 (``sampler(dt).next(n)``).

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.
        n : int
            Samples, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c = w·V_inner (n, 3) [m/s] and V̇_c = w·V̇_inner + ẇ·V_inner (n, 3) [m/s²] in W.
        """
        return self.sampler(dt).next(n)

    def sampler(self, dt: float) -> CurrentSampler:
        """The inner current's sampler on the grid k·dt, times the window's envelope.

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.

        Returns
        -------
        CurrentSampler
            Its ``next(n)`` hands out the next n windowed samples.
        """
        return _WindowedSampler(self, dt)


class _WindowedSampler:
    """The inner current's sampler times the window's envelope on the same grid."""

    def __init__(self, current: WindowedCurrent, dt: float) -> None:
        self._current = current
        self._inner = current.inner.sampler(dt)
        self._clock = TimeGridSampler(dt)

    def next(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        t = self._clock.next(n)
        velocity, acceleration = self._inner.next(n)
        w, w_dot = self._current.envelope(t)
        return w[:, None] * velocity, w[:, None] * acceleration + w_dot[:, None] * velocity


@dataclass(frozen=True)
class SineNoiseCurrent:
    """V_c = mean + amplitude · sin(2π f t + phase) + filtered Gauss–Markov noise, per axis.

    Attributes
    ----------
    amplitude_mps : tuple[float, float, float]
        Sine amplitude per axis [m/s].
    frequency_hz : float
        Sine frequency f [Hz], >= 0.
    mean_mps : tuple[float, float, float]
        Constant part per axis [m/s].
    phase_rad : float
        Sine phase [rad].
    noise_std_mps : tuple[float, float, float]
        Stationary standard deviation of the Gauss–Markov process per axis [m/s], >= 0.
    noise_correlation_time_s : float
        Its correlation time T_c [s], > 0.
    noise_filter_time_s : float
        Time constant T_f of the low-pass filter after it [s], > 0; bounds |d/dt noise| by
        |n − n_f| / T_f.
    seed : int
        Seed of the noise (NumPy PCG64), >= 0.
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
        """The sine and the noise at t = k·dt, k = 0 … n − 1 (``sampler(dt).next(n)``).

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0; the noise is discretized exactly at this step, so
            another ``dt`` draws another noise.
        n : int
            Samples, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W; the same ``seed`` and ``dt`` give the
            same samples, bit for bit.
        """
        return self.sampler(dt).next(n)

    def sampler(self, dt: float) -> CurrentSampler:
        """A sampler from k = 0 with its own generator (``seed``) and filter state.

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.

        Returns
        -------
        CurrentSampler
            Its ``next(n)`` continues the noise from the previous call: the pieces
            concatenate to ``realize(dt, N)`` bit for bit.
        """
        return _SineNoiseSampler(self, dt)


class _SineNoiseSampler:
    """The sine on the grid, and the noise with its generator and filter state carried over.

    The white noise is drawn from one ``Generator(PCG64(seed))``, (n, 3) per call: NumPy's
    Generator keeps no cached draw, so successive draws concatenate to one draw of the total.
    The Gauss–Markov process and its filter continue from the last sample of the previous
    call (:func:`_gauss_markov_filtered`).
    """

    def __init__(self, current: SineNoiseCurrent, dt: float) -> None:
        self._current = current
        self._clock = TimeGridSampler(dt)
        self._std = np.asarray(current.noise_std_mps)
        self._noisy = bool(np.any(self._std > 0))
        self._rng = np.random.Generator(np.random.PCG64(current.seed))
        self._decay = math.exp(-dt / current.noise_correlation_time_s)
        self._innovation_std = self._std * math.sqrt(1.0 - self._decay * self._decay)
        self._alpha = 1.0 - math.exp(-dt / current.noise_filter_time_s)
        self._last = np.zeros((2, 3))  # the previous sample's (n, n_f) [m/s]
        self._started = False

    def next(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        c = self._current
        t = self._clock.next(n)
        omega = 2.0 * np.pi * c.frequency_hz
        amplitude = np.asarray(c.amplitude_mps)
        velocity = np.asarray(c.mean_mps) + np.sin(omega * t + c.phase_rad)[:, None] * amplitude
        acceleration = omega * np.cos(omega * t + c.phase_rad)[:, None] * amplitude
        noise, noise_rate = self._filtered_noise(n)
        return velocity + noise, acceleration + noise_rate

    def _filtered_noise(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Filtered Gauss–Markov noise (n, 3) [m/s] and its exact derivative [m/s^2]."""
        if n == 0 or not self._noisy:
            return np.zeros((n, 3)), np.zeros((n, 3))
        white = self._rng.standard_normal((n, 3))
        gauss_markov, filtered = _gauss_markov_filtered(
            white, self._std, self._decay, self._innovation_std, self._alpha, self._last,
            self._started,
        )  # fmt: skip
        self._last[0], self._last[1] = gauss_markov[-1], filtered[-1]
        self._started = True
        rate = (gauss_markov - filtered) / self._current.noise_filter_time_s
        return filtered, rate


@dataclass(frozen=True)
class PerAxisCurrent:
    """Each world axis from its own current: x from ``x``'s x component, and so on.

    Attributes
    ----------
    x, y, z : Current
        The currents whose x, y and z components [m/s] make this one (default: still water).
    """

    x: Current = field(default_factory=NoCurrent)
    y: Current = field(default_factory=NoCurrent)
    z: Current = field(default_factory=NoCurrent)

    def __post_init__(self) -> None:
        for axis in ("x", "y", "z"):
            require_current(axis, getattr(self, axis))

    def realize(self, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The three currents at t = k·dt, k = 0 … n − 1, one component of each.

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.
        n : int
            Samples, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W: column i from the i-th current.
        """
        return self.sampler(dt).next(n)

    def sampler(self, dt: float) -> CurrentSampler:
        """One sampler of each axis's current on the grid k·dt, advanced together.

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.

        Returns
        -------
        CurrentSampler
            Its ``next(n)`` takes n samples of each of the three and keeps one column of each.
        """
        return _PerAxisSampler((self.x.sampler(dt), self.y.sampler(dt), self.z.sampler(dt)))


class _PerAxisSampler:
    """Three samplers, one component of each."""

    def __init__(self, samplers: tuple[CurrentSampler, CurrentSampler, CurrentSampler]) -> None:
        self._samplers = samplers

    def next(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        velocity = np.zeros((n, 3))
        acceleration = np.zeros((n, 3))
        for axis, sampler in enumerate(self._samplers):
            v, a = sampler.next(n)
            velocity[:, axis] = v[:, axis]
            acceleration[:, axis] = a[:, axis]
        return velocity, acceleration


@njit(cache=True, _nrt=True)
def _gauss_markov_filtered(
    white: np.ndarray, std: np.ndarray, decay: float, innovation_std: np.ndarray, alpha: float,
    last: np.ndarray, started: bool,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Exact discretizations of the Gauss–Markov process n and its low-pass filtered n_f.

    n[k] = e^{−dt/T_c} n[k−1] + σ √(1 − e^{−2dt/T_c}) w[k], started in the stationary law;
    n_f[k] = n_f[k−1] + (1 − e^{−dt/T_f}) (n[k−1] − n_f[k−1]), started at n[0]. ``white``
    holds w for the samples of this call; with ``started``, ``last`` (2, 3) = (n, n_f) of the
    sample before them, which the first row continues from (else the first row starts both).
    """
    n = white.shape[0]
    gauss_markov = np.empty((n, 3))
    filtered = np.empty((n, 3))
    for i in range(3):
        if started:
            gauss_markov[0, i] = decay * last[0, i] + innovation_std[i] * white[0, i]
            filtered[0, i] = last[1, i] + alpha * (last[0, i] - last[1, i])
        else:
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
class TidalCurrent(TimeFunctionCurrent):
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
    major_mps : float
        a, the current's speed along the major axis at full strength [m/s], >= 0.
    minor_mps : float
        b, along the minor axis [m/s], 0 <= b <= a.
    orientation_rad : float
        θ, the direction of the major axis from +x, counterclockwise seen from above [rad].
    phase_rad : float
        φ: the phase at t = 0 is −φ [rad].
    period_s : float
        T [s], > 0; default :data:`M2_PERIOD_S`.
    counterclockwise : bool
        σ = +1 if true, −1 if false.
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
        """The tide at the given times.

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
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

        Parameters
        ----------
        dt : float
            The grid's step [s], > 0.
        first : int
            The first row's step index k, >= 0.
        n : int
            Rows, >= 0.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        check.positive("dt", dt)
        first = check.integer("first", first, ge=0)
        n = check.integer("n", n, ge=0)
        return self.at(np.arange(first, first + n) * dt)

    def at_times(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`at`: a pure function of time (``realize`` and ``sampler`` from it).

        Parameters
        ----------
        t : numpy.ndarray
            Times (n,) [s].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            V_c (n, 3) [m/s] and V̇_c (n, 3) [m/s²] in W.
        """
        return self.at(t)
