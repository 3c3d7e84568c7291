"""A lawnmower survey path: parallel legs joined by semicircular turns, at one depth and speed.

Geometry (horizontal, in the world frame W, z up; ``docs/formulation.md`` §1). The first leg
starts at ``origin_m`` and runs along the heading ψ (from +x, counterclockwise seen from above)
for ``leg_length_m``; leg i lies i · ``spacing_m`` to the ``side`` of the first one and runs
the other way from leg i − 1. Leg i ends where a semicircle of radius r = spacing / 2, centred
half a spacing across, takes the path to the start of leg i + 1. With n legs the pattern
covers ``leg_length_m`` × (n − 1) · ``spacing_m`` and is

    L_pattern = n · leg_length_m + (n − 1) · π · r   [m]

long (11 legs of 200 m, 10 m apart: 2200 + 10 · 5π = 2357.08 m). The desired depth is
constant: z_d = −``depth_m`` (W's z is up, so a depth of 5 m is z = −5 m).

Timing: the path starts at rest at t = 0. A straight lead-in of length V · T_r / 2 ends at the
first leg's start; on it the speed rises from 0 to V along the minimum-jerk profile over
T_r = ``ramp_duration_s``. The pattern is flown at exactly V = ``speed_mps``; a lead-out of
the same length along the last leg's direction brings the speed back to 0 over T_r, and the
path holds its end point from ``end_s`` = 2 T_r + L_pattern / V on.

Continuity: p_d and v_d are continuous everywhere (the turns leave and enter the legs
tangentially at the same speed). The acceleration is 0 on straight segments at constant speed
and V² / r towards the turn's centre in a turn (0.05 m/s² at 0.5 m/s and r = 5 m): it jumps at
each join (the curvature does), and stays bounded. The ramps' peak acceleration is 1.875 V / T_r.

For the metrics the path names the segment flown at any time (:meth:`segment_index`) and
gives each segment's geometry (:attr:`segments`): kind (``lead_in``, ``leg``, ``turn``,
``lead_out``), number, start, direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from odin_sim.common import validation as check
from odin_sim.common.limits import MAX_DISTANCE_M, MAX_LAWNMOWER_LEGS
from odin_sim.control.reference import PathSample, _time_grid, minimum_jerk

__all__ = ["SEGMENT_KINDS", "LawnmowerPath", "PathSegment"]

SEGMENT_KINDS = ("lead_in", "leg", "turn", "lead_out")
"""Kinds of the path's segments, in the order of :attr:`PathSegment.kind_code`."""

_BLOCK = 1 << 16
"""Rows sampled at a time (bounds the temporaries of a long run's grid; the rows are
independent, so the block size does not change any value)."""


@dataclass(frozen=True)
class PathSegment:
    """One straight segment or turn of the path (horizontal geometry, in W).

    Attributes
    ----------
    kind : "lead_in", "leg", "turn" or "lead_out"
    number : the leg's or turn's number, from 0 (0 for the lead-in and lead-out)
    start_arc_m : arc length of the path at the segment's start [m]
    length_m : its length [m]
    start_m : (2,) its first point [m]
    direction : (2,) unit tangent at its first point [-] (a straight segment's direction)
    center_m : (2,) a turn's centre [m]; None for straight segments
    """

    kind: str
    number: int
    start_arc_m: float
    length_m: float
    start_m: np.ndarray
    direction: np.ndarray
    center_m: np.ndarray | None = None

    @property
    def kind_code(self) -> int:
        """Index of ``kind`` in :data:`SEGMENT_KINDS`."""
        return SEGMENT_KINDS.index(self.kind)


@dataclass(frozen=True)
class LawnmowerPath:
    """A lawnmower pattern at constant depth and speed, entered and left from rest.

    Attributes
    ----------
    origin_m : start of the first leg, horizontal (x, y) in W [m]; stored as a tuple
    depth_m : depth of the pattern [m] >= 0; z_d = −depth_m (W's z is up)
    heading_rad : direction of the first leg from +x, counterclockwise seen from above [rad]
    leg_length_m : length of each leg [m], in (0, 1e7] (``common.limits.MAX_DISTANCE_M``)
    spacing_m : distance between neighbouring legs [m], in (0, 1e7]; the turns' radius is
        half of it
    legs : number of legs, 1 to 10 000 (``common.limits.MAX_LAWNMOWER_LEGS``)
    speed_mps : speed along the path over the pattern [m/s] > 0
    ramp_duration_s : duration of the speed ramps from rest and back to rest [s] > 0
    side : "left" or "right": the side of the first leg (facing along its heading) on which
        the next legs lie
    """

    origin_m: tuple[float, float]
    depth_m: float
    heading_rad: float
    leg_length_m: float
    spacing_m: float
    legs: int
    speed_mps: float
    ramp_duration_s: float
    side: Literal["left", "right"] = "left"
    _segments: tuple[PathSegment, ...] = field(init=False, repr=False, compare=False)
    _table: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        owner = "LawnmowerPath"
        set_ = object.__setattr__
        x, y = check.vector("origin_m", self.origin_m, 2, owner=owner).tolist()
        set_(self, "origin_m", (x, y))  # a tuple: the path compares and hashes by value
        set_(self, "depth_m", check.real("depth_m", self.depth_m, owner=owner, ge=0.0))
        set_(self, "heading_rad", check.real("heading_rad", self.heading_rad, owner=owner))
        for name in ("leg_length_m", "spacing_m", "speed_mps", "ramp_duration_s"):
            set_(self, name, check.positive(name, getattr(self, name), owner=owner))
        # Bounded so that the geometry stays finite (1e4 legs of 1e7 m span 1e11 m) and the
        # segments are built in bounded time and memory (common.limits).
        for name in ("leg_length_m", "spacing_m"):
            check.real(name, getattr(self, name), owner=owner, gt=0.0, le=MAX_DISTANCE_M)
        legs = check.integer("legs", self.legs, owner=owner, ge=1, le=MAX_LAWNMOWER_LEGS)
        set_(self, "legs", legs)
        check.choice("side", self.side, ("left", "right"), owner=owner)
        segments = self._build_segments()
        set_(self, "_segments", segments)
        set_(self, "_table", _segment_table(segments))

    # ------------------------------------------------------------------ geometry

    @property
    def along(self) -> np.ndarray:
        """(2,) unit vector along the first leg [-]."""
        return np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])

    @property
    def across(self) -> np.ndarray:
        """(2,) unit vector from the first leg towards the next ones [-]."""
        sign = 1.0 if self.side == "left" else -1.0
        return sign * np.array([-math.sin(self.heading_rad), math.cos(self.heading_rad)])

    @property
    def turn_radius_m(self) -> float:
        """Radius of the turns, spacing / 2 [m]."""
        return 0.5 * self.spacing_m

    @property
    def lead_length_m(self) -> float:
        """Length of the lead-in and of the lead-out, V · T_r / 2 [m]."""
        return 0.5 * self.speed_mps * self.ramp_duration_s

    @property
    def pattern_length_m(self) -> float:
        """Legs and turns: n · leg_length + (n − 1) · π · r [m]."""
        turns = self.legs - 1
        return self.legs * self.leg_length_m + turns * math.pi * self.turn_radius_m

    @property
    def total_length_m(self) -> float:
        """Lead-in, pattern and lead-out [m]."""
        return self.pattern_length_m + 2.0 * self.lead_length_m

    @property
    def pattern_start_s(self) -> float:
        """Time the first leg begins, T_r [s]."""
        return self.ramp_duration_s

    @property
    def pattern_end_s(self) -> float:
        """Time the last leg ends, T_r + L_pattern / V [s]."""
        return self.ramp_duration_s + self.pattern_length_m / self.speed_mps

    @property
    def end_s(self) -> float:
        """Time the path comes to rest at its end point, 2 T_r + L_pattern / V [s]."""
        return self.pattern_end_s + self.ramp_duration_s

    @property
    def depth_z_m(self) -> float:
        """The desired z in W, −depth_m [m]."""
        return -self.depth_m

    @property
    def segments(self) -> tuple[PathSegment, ...]:
        """Lead-in, leg 0, turn 0, leg 1, …, leg n − 1, lead-out."""
        return self._segments

    def leg_segments(self) -> tuple[PathSegment, ...]:
        """The legs alone, by number.

        Returns
        -------
        tuple[PathSegment, ...]
            The ``legs`` segments of kind ``"leg"``, leg 0 first (no lead-in, turn or
            lead-out).
        """
        return tuple(s for s in self._segments if s.kind == "leg")

    def _build_segments(self) -> tuple[PathSegment, ...]:
        along, across = self.along, self.across
        length, spacing, r = self.leg_length_m, self.spacing_m, self.turn_radius_m
        lead = self.lead_length_m
        origin = np.array(self.origin_m)
        segments: list[PathSegment] = []
        arc = 0.0

        def add(kind: str, number: int, extent: float, start, direction, center=None) -> None:
            nonlocal arc
            start, direction = np.array(start, dtype=float), np.array(direction, dtype=float)
            start.setflags(write=False)
            direction.setflags(write=False)
            if center is not None:
                center = np.array(center, dtype=float)
                center.setflags(write=False)
            segments.append(PathSegment(kind, number, arc, extent, start, direction, center))
            arc += extent

        first_direction = along
        add("lead_in", 0, lead, origin - lead * first_direction, first_direction)
        for i in range(self.legs):
            direction = along if i % 2 == 0 else -along
            start = origin + i * spacing * across + (length * along if i % 2 else 0.0)
            add("leg", i, length, start, direction)
            end = start + length * direction
            if i < self.legs - 1:
                add("turn", i, math.pi * r, end, direction, end + r * across)
            else:
                add("lead_out", 0, lead, end, direction)
        return tuple(segments)

    # ------------------------------------------------------------------ timing

    def arc_length(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arc length s(t) [m] travelled since t = 0 and its two derivatives [m/s], [m/s²].

        .. math::

            \\dot s = V\\,(\\sigma(t / T_r) - \\sigma((t - T_r - T_p) / T_r)),

        σ the clamped minimum-jerk profile (:func:`control.reference.minimum_jerk`),
        T_p = L_pattern / V; s is its exact integral, s = 0 for t <= 0 and s = L_total for
        t >= end_s.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s] (a scalar is one time); a non-finite time is a ValueError.

        Returns
        -------
        tuple[ndarray, ndarray, ndarray]
            s (N,) [m], ṡ (N,) [m/s] and s̈ (N,) [m/s²].
        """
        t = _time_grid("LawnmowerPath", t)
        ramp, speed = self.ramp_duration_s, self.speed_mps
        pattern = self.pattern_length_m / speed
        up, up_rate, _ = minimum_jerk(t, ramp)
        down, down_rate, _ = minimum_jerk(t - ramp - pattern, ramp)
        tau_up = np.clip(t / ramp, 0.0, 1.0)
        tau_down = np.clip((t - ramp - pattern) / ramp, 0.0, 1.0)
        s = speed * (
            ramp * (_ramp_integral(tau_up) - _ramp_integral(tau_down))
            + np.maximum(t - ramp, 0.0)
            - np.maximum(t - 2.0 * ramp - pattern, 0.0)
        )
        return s, speed * (up - down), speed * (up_rate - down_rate)

    def segment_index(self, t: np.ndarray) -> np.ndarray:
        """Index into :attr:`segments` of the segment flown at times ``t`` [s] (int64, (N,)).

        A segment holds the arc lengths [start, start + length); t <= 0 is on the lead-in and
        t >= end_s on the lead-out.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s] (a scalar is one time); a non-finite time is a ValueError.

        Returns
        -------
        ndarray, shape (N,)
            int64 indices into :attr:`segments`, in [0, len(segments) − 1].
        """
        return self._segment_of(self.arc_length(t)[0])

    def _segment_of(self, s: np.ndarray) -> np.ndarray:
        starts = self._table["start_arc"]
        index = np.searchsorted(starts, s, side="right") - 1
        return np.clip(index, 0, starts.shape[0] - 1)

    # ------------------------------------------------------------------ sampling

    def sample(self, t: np.ndarray) -> PathSample:
        """p [m], v [m/s], a [m/s²] (N, 3) in W at times ``t`` [s] (``control.reference``'s
        path protocol), in blocks of times to bound the temporary arrays.

        Parameters
        ----------
        t : ndarray, shape (N,)
            Times [s] (a scalar is one time); a non-finite time is a ValueError.

        Returns
        -------
        PathSample
            p (N, 3) [m], v (N, 3) [m/s] and a (N, 3) [m/s²] in W; z is −depth_m, its rate
            and acceleration zero.
        """
        t = _time_grid("LawnmowerPath", t)
        n = t.shape[0]
        p, v, a = np.empty((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        p[:, 2] = self.depth_z_m
        for first in range(0, n, _BLOCK):
            rows = slice(first, min(first + _BLOCK, n))
            p[rows, :2], v[rows, :2], a[rows, :2] = self._horizontal(t[rows])
        return p, v, a

    def _horizontal(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Horizontal p, v, a (N, 2) of one block of times."""
        s, rate, accel = self.arc_length(t)
        index = self._segment_of(s)
        table = self._table
        local = (s - table["start_arc"][index])[:, None]
        start, direction = table["start"][index], table["direction"][index]
        rate, accel = rate[:, None], accel[:, None]
        p = start + local * direction
        v = rate * direction
        a = accel * direction
        turning = table["is_turn"][index]
        if np.any(turning):
            r = self.turn_radius_m
            angle = local[turning] / r
            cos, sin = np.cos(angle), np.sin(angle)
            outward = table["outward"][index[turning]]  # from the centre to the turn's start
            tangent0 = direction[turning]
            radial = cos * outward + sin * tangent0
            tangent = -sin * outward + cos * tangent0
            w, w_dot = rate[turning], accel[turning]
            p[turning] = table["center"][index[turning]] + r * radial
            v[turning] = w * tangent
            a[turning] = w_dot * tangent - (w * w / r) * radial
        return p, v, a


def _ramp_integral(tau: np.ndarray) -> np.ndarray:
    """∫₀^τ σ dτ' of the minimum-jerk profile: τ⁴ (2.5 − 3τ + τ²) [-] (1/2 at τ = 1)."""
    return tau**4 * (2.5 - 3.0 * tau + tau * tau)


def _segment_table(segments: tuple[PathSegment, ...]) -> dict[str, np.ndarray]:
    """The segments' numbers as arrays indexed by segment, for vectorized sampling."""
    n = len(segments)
    center = np.zeros((n, 2))
    outward = np.zeros((n, 2))
    for i, segment in enumerate(segments):
        if segment.center_m is not None:
            center[i] = segment.center_m
            outward[i] = (segment.start_m - segment.center_m) / np.linalg.norm(
                segment.start_m - segment.center_m
            )
    return {
        "start_arc": np.array([s.start_arc_m for s in segments]),
        "start": np.array([s.start_m for s in segments]),
        "direction": np.array([s.direction for s in segments]),
        "is_turn": np.array([s.kind == "turn" for s in segments]),
        "center": center,
        "outward": outward,
        "kind": np.array([s.kind_code for s in segments]),
        "number": np.array([s.number for s in segments]),
    }
