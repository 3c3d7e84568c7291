"""Survey metrics of a lawnmower run: cross-track error per leg and energy per kilometre.

A streaming accumulator: :class:`SurveyMetrics` is fed consecutive rows of one run's signals
(``update(chunk)``, a :class:`~runs.signals.RunSignals` holding rows k₀ … k₁ − 1, the first
call the first rows) and gives the figures at the end (``result()``). Every sum is taken in
sample order from the previous chunk's running value (``numpy.add.accumulate``), so feeding a
run in any number of chunks gives the same figures, bit for bit, as one update with the whole
run.

Definitions, with the segment flown at the sample's time (``LawnmowerPath.segment_index``):
samples k at times t_k (the control rate), p_k the vehicle's position, p_d,k the desired one,
leg i with start S_i and unit direction D_i (horizontal):

- cross-track error x_k = D_i × (p_k − S_i) (the z component of the 2-D cross product) [m]:
  the horizontal perpendicular distance from the leg's line, positive to the left of the
  direction of travel. Per leg: RMS √(Σ x²/n), max |x|, mean x (a steady offset, e.g. the
  current's set) over the leg's samples.
- along-track error a_k = D_i · (p_k − p_d,k) [m]: ahead (+) or behind (−) the desired point.
  Per leg: RMS.
- depth error z_k − z_d [m]: per leg, RMS.
- ``turn_error_max_m``: max horizontal ‖p − p_d‖ over the turns' samples [m].
- energy E = ∫ P dt (trapezoidal) over the whole run [J], with the ideal actuator-disk
  (momentum theory) power of each thruster at zero inflow,

      P = Σ_j |T_j|^{3/2} / √(2 ρ A),   A = π D² / 4,

  T_j the realized thrust [N], ρ the water density [kg/m³], D = ``propeller_diameter_m``
  (0.10 m, an assumption: the thruster pod's diameter, ``assets/README.md``). It is an ideal
  lower bound on the shaft power of a thruster held still (bollard condition): a real
  propeller, motor and drive draw several times more, and an axial inflow adds to it. Compare
  controllers by ratio, not by the absolute number.
- distance d = Σ ‖p_{k+1} − p_k‖ (3-D, over ground) [m]; ``energy_per_km_J`` = E / (d / 1000 m)
  [J/km]. A vehicle that falls behind, cuts corners or chatters travels another distance
  than the path: ``path_distance_m`` is the desired path's arc length from the first to the
  last sample's time [m], and ``energy_per_path_km_J`` = E per kilometre of it [J/km].
- the quadratic model's figures: ``effort_sq_N2s`` = ∫ Σ_j T_j² dt [N² s]
  (``runs.metrics.run_metrics``' ``thruster_effort_sq``; the electrical energy is c · this
  under P = c Σ_j T_j²) and
  ``effort_sq_per_km_N2s`` = it per kilometre travelled [N² s/km].
- Per leg, the interval [t_k, t_k+1] counts for the leg flown at t_k: ``energy_J``,
  ``distance_m`` and their ratio ``energy_per_km_J``.

A leg with no samples (a run cut short) has None in every per-leg list; None stands for
undefined everywhere, never NaN.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import TYPE_CHECKING

import numpy as np

from odin_sim.common import validation as check
from odin_sim.control.lawnmower import SEGMENT_KINDS, LawnmowerPath
from odin_sim.runs.signals import RunSignals

if TYPE_CHECKING:
    from odin_sim.runs.config.scenario import Scenario

PROPELLER_DIAMETER_M = 0.10
"""Propeller disk diameter of each thruster [m]: an assumption, the thruster pod's diameter
(``tools/build_meshes.py``: a cylinder of 0.05 m radius); ``assets/README.md``."""

POWER_MODEL = "actuator disk at zero inflow: P = sum_j |T_j|^1.5 / sqrt(2 rho A), A = pi D^2 / 4"
"""The power model of ``energy_J``, as stated in metrics.json."""

FEED_ROWS = 1 << 16
"""Rows per update when :func:`survey_section` feeds a whole run (bounds the temporaries)."""

_LEG = SEGMENT_KINDS.index("leg")
_TURN = SEGMENT_KINDS.index("turn")
_PER_LEG = (
    "samples",
    "cross_track_rms_m",
    "cross_track_max_m",
    "cross_track_mean_m",
    "along_track_rms_m",
    "depth_error_rms_m",
    "distance_m",
    "energy_J",
    "energy_per_km_J",
)


def _accumulate(total: float, values: np.ndarray) -> float:
    """total + v₀ + v₁ + … added one after the other, in order (chunk-split invariant)."""
    if values.size == 0:
        return total
    return float(np.add.accumulate(np.concatenate(([total], values)))[-1])


def _num(x: float | None) -> float | None:
    """A JSON-ready float: None for None or a non-finite value."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


class SurveyMetrics:
    """Streaming survey metrics of one run on a :class:`~control.lawnmower.LawnmowerPath`.

    Parameters
    ----------
    path : the run's desired path
    water_density_kg_m3 : ρ of the power model [kg/m³] > 0
    propeller_diameter_m : D of the power model [m] > 0
    """

    def __init__(
        self,
        path: LawnmowerPath,
        water_density_kg_m3: float,
        propeller_diameter_m: float = PROPELLER_DIAMETER_M,
    ) -> None:
        if not isinstance(path, LawnmowerPath):
            raise TypeError(f"SurveyMetrics: expected a LawnmowerPath, got {path!r}")
        self.path = path
        self.water_density_kg_m3 = check.positive("water_density_kg_m3", water_density_kg_m3)
        self.propeller_diameter_m = check.positive("propeller_diameter_m", propeller_diameter_m)
        disk_area = math.pi * self.propeller_diameter_m**2 / 4.0
        self._power_scale = 1.0 / math.sqrt(2.0 * self.water_density_kg_m3 * disk_area)
        segments = path.segments
        self._kind = np.array([s.kind_code for s in segments])
        self._number = np.array([s.number for s in segments])
        self._start = np.array([s.start_m for s in segments])
        self._direction = np.array([s.direction for s in segments])
        n = path.legs
        self._count = np.zeros(n, dtype=np.int64)
        self._sums = {
            name: np.zeros(n)
            for name in ("cross", "cross_sq", "along_sq", "depth_sq", "energy", "distance")
        }
        self._cross_max = np.zeros(n)
        self._turn_error_max: float | None = None
        self._energy = 0.0
        self._effort_sq = 0.0
        self._distance = 0.0
        self._first_time: float | None = None
        self._last: tuple[float, float, float, np.ndarray, int] | None = None  # t, P, ΣT², p, seg

    # ------------------------------------------------------------------ feeding

    def power_W(self, thrust: np.ndarray) -> np.ndarray:
        """Ideal power Σ_j |T_j|^{3/2} / √(2ρA) [W] of each row of an (n, 8) thrust array [N].

        Parameters
        ----------
        thrust : numpy.ndarray
            (n, 8) thrusts T_j [N].

        Returns
        -------
        numpy.ndarray
            (n,) ideal (actuator-disk) power [W], ρ the water density [kg/m³] and A the
            propeller disk area [m²].
        """
        u = np.abs(np.asarray(thrust, dtype=float))
        return np.sum(u * np.sqrt(u), axis=1) * self._power_scale

    def update(self, chunk: RunSignals) -> None:
        """Add the next consecutive rows of the run.

        Reads ``time_s``, ``eta`` (its position), ``position_error`` and ``thrust``; keeps the
        last row (copied) for the interval to the next chunk, nothing else of the chunk.

        Parameters
        ----------
        chunk : RunSignals
            The run's next rows (times [s], positions and errors [m] in W, thrusts [N]); an
            empty chunk changes nothing.
        """
        t = np.asarray(chunk.time_s, dtype=float)
        if t.shape[0] == 0:
            return
        position = np.asarray(chunk.eta, dtype=float)[:, :3]
        error = np.asarray(chunk.position_error, dtype=float)
        thrust = np.asarray(chunk.thrust, dtype=float)
        segment = self.path.segment_index(t)
        self._samples(segment, position, error)

        power = self.power_W(thrust)
        effort_sq = np.sum(thrust * thrust, axis=1)
        if self._first_time is None:
            self._first_time = float(t[0])
        if self._last is not None:  # the interval between the previous chunk and this one
            t0, p0, q0, x0, s0 = self._last
            t = np.concatenate(([t0], t))
            power = np.concatenate(([p0], power))
            effort_sq = np.concatenate(([q0], effort_sq))
            position = np.concatenate((x0[None, :], position))
            segment = np.concatenate(([s0], segment))
        self._intervals(t, power, effort_sq, position, segment)
        last = (float(t[-1]), float(power[-1]), float(effort_sq[-1]), position[-1].copy())
        self._last = (*last, int(segment[-1]))  # copied: a streaming loop may reuse the chunk

    def _samples(self, segment: np.ndarray, position: np.ndarray, error: np.ndarray) -> None:
        """Per-sample figures: cross-, along-track and depth errors on legs, turn errors."""
        kind = self._kind[segment]
        on_leg = kind == _LEG
        if np.any(on_leg):
            seg = segment[on_leg]
            leg = self._number[seg]
            offset = position[on_leg, :2] - self._start[seg]
            direction = self._direction[seg]
            cross = direction[:, 0] * offset[:, 1] - direction[:, 1] * offset[:, 0]
            along = np.sum(direction * error[on_leg, :2], axis=1)
            depth = error[on_leg, 2]
            for i in np.unique(leg):
                rows = leg == i
                self._count[i] += int(np.count_nonzero(rows))
                for name, values in (
                    ("cross", cross[rows]),
                    ("cross_sq", cross[rows] ** 2),
                    ("along_sq", along[rows] ** 2),
                    ("depth_sq", depth[rows] ** 2),
                ):
                    self._sums[name][i] = _accumulate(self._sums[name][i], values)
                self._cross_max[i] = max(self._cross_max[i], float(np.max(np.abs(cross[rows]))))
        turning = kind == _TURN
        if np.any(turning):
            largest = float(np.max(np.linalg.norm(error[turning, :2], axis=1)))
            previous = self._turn_error_max
            self._turn_error_max = largest if previous is None else max(previous, largest)

    def _intervals(
        self,
        t: np.ndarray,
        power: np.ndarray,
        effort_sq: np.ndarray,
        position: np.ndarray,
        segment: np.ndarray,
    ) -> None:
        """Per-interval figures: energy, ∫ΣT², distance; each interval to its left sample's leg."""
        if t.shape[0] < 2:
            return
        dt = np.diff(t)
        energy = 0.5 * (power[1:] + power[:-1]) * dt
        quadratic = 0.5 * (effort_sq[1:] + effort_sq[:-1]) * dt
        step = np.linalg.norm(np.diff(position, axis=0), axis=1)
        self._energy = _accumulate(self._energy, energy)
        self._effort_sq = _accumulate(self._effort_sq, quadratic)
        self._distance = _accumulate(self._distance, step)
        left = segment[:-1]
        on_leg = self._kind[left] == _LEG
        leg = self._number[left]
        for i in np.unique(leg[on_leg]):
            rows = on_leg & (leg == i)
            self._sums["energy"][i] = _accumulate(self._sums["energy"][i], energy[rows])
            self._sums["distance"][i] = _accumulate(self._sums["distance"][i], step[rows])

    # ------------------------------------------------------------------ result

    def result(self) -> dict:
        """The figures so far, JSON-ready (see the module docstring).

        Returns
        -------
        dict
            Cross-, along-track and depth errors [m], mission time [s], distances [m],
            energy [J], power [W] and ∫ΣT² [N² s], overall and ``per_leg``; None where a
            figure has no samples.
        """
        n = self._count
        sums = self._sums
        has = n > 0
        safe = np.where(has, n, 1)

        def per_leg(values: np.ndarray) -> list[float | None]:
            return [_num(v) if ok else None for v, ok in zip(values, has, strict=True)]

        def per_km(energy: float, distance: float) -> float | None:
            return _num(energy / (distance / 1000.0)) if distance > 0 else None

        legs = {
            "samples": [int(c) for c in n],
            "cross_track_rms_m": per_leg(np.sqrt(sums["cross_sq"] / safe)),
            "cross_track_max_m": per_leg(self._cross_max),
            "cross_track_mean_m": per_leg(sums["cross"] / safe),
            "along_track_rms_m": per_leg(np.sqrt(sums["along_sq"] / safe)),
            "depth_error_rms_m": per_leg(np.sqrt(sums["depth_sq"] / safe)),
            "distance_m": per_leg(sums["distance"]),
            "energy_J": per_leg(sums["energy"]),
            "energy_per_km_J": [
                per_km(e, d) if ok else None
                for e, d, ok in zip(sums["energy"], sums["distance"], has, strict=True)
            ],
        }
        total = int(n.sum())

        def overall_rms(name: str) -> float | None:
            return _num(math.sqrt(_accumulate(0.0, sums[name][has]) / total)) if total else None

        duration = path_distance = None
        if self._last is not None and self._first_time is not None:
            duration = self._last[0] - self._first_time
            covered = self.path.arc_length(np.array([self._first_time, self._last[0]]))[0]
            path_distance = float(covered[1] - covered[0])
        return {
            "legs": self.path.legs,
            "leg_samples": total,
            "cross_track_rms_m": overall_rms("cross_sq"),
            "cross_track_max_m": _num(self._cross_max[has].max()) if total else None,
            "along_track_rms_m": overall_rms("along_sq"),
            "depth_error_rms_m": overall_rms("depth_sq"),
            "turn_error_max_m": _num(self._turn_error_max),
            "mission_time_s": _num(duration),
            "distance_m": _num(self._distance),
            "energy_J": _num(self._energy),
            "energy_per_km_J": per_km(self._energy, self._distance),
            "path_distance_m": _num(path_distance),
            "energy_per_path_km_J": per_km(self._energy, path_distance or 0.0),
            "mean_power_W": _num(self._energy / duration) if duration else None,
            "effort_sq_N2s": _num(self._effort_sq),
            "effort_sq_per_km_N2s": per_km(self._effort_sq, self._distance),
            "power_model": POWER_MODEL,
            "propeller_diameter_m": self.propeller_diameter_m,
            "water_density_kg_m3": self.water_density_kg_m3,
            "per_leg": legs,
        }


def survey_section(scenario: Scenario, signals: RunSignals) -> dict:
    """``{"survey": …}`` for a run on a lawnmower path, else {}.

    For a run's whole signals (beside ``compute_metrics``, the Python API). ``odin-sim``
    (metrics.json, and the campaign's rows as ``metrics.survey.*`` columns) computes the same
    section as the run goes: :class:`SurveyMetrics` is one of ``runs.metrics.stream``'s
    accumulators, fed the run's chunks.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (its path; the water density [kg/m³]).
    signals : RunSignals
        The run's whole signals.

    Returns
    -------
    dict
        ``{"survey": SurveyMetrics.result()}``, or {} for another path.
    """
    if not isinstance(scenario.path, LawnmowerPath):
        return {}
    survey = SurveyMetrics(scenario.path, scenario.hydro.water_density)
    n = signals.n_samples
    for start in range(0, n, FEED_ROWS):  # the same figures as one update, in bounded memory
        survey.update(signal_rows(signals, start, min(start + FEED_ROWS, n)))
    return {"survey": survey.result()}


def signal_rows(signals: RunSignals, start: int, stop: int) -> RunSignals:
    """Rows ``start`` … ``stop − 1`` of a run's signals (views, no copy).

    Parameters
    ----------
    signals : RunSignals
        A run's signals.
    start, stop : int
        The rows, start <= stop.

    Returns
    -------
    RunSignals
        The arrays sliced, the scalars (``first_row`` too) unchanged.
    """
    return replace(
        signals,
        **{
            f.name: value[start:stop]
            for f in fields(signals)
            if isinstance(value := getattr(signals, f.name), np.ndarray)
        },
    )
