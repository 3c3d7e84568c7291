"""Scenarios: one TOML file per experiment, read into a typed, validated, frozen :class:`Scenario`.

A scenario names everything a run needs besides the controller: duration and rates, how the
controllers measure velocity (docs/formulation.md §7), the vehicle's hydro and thruster
parameters, the desired path, the initial pose, the objective region, the ocean current and its
window, how the metrics are taken, and per-controller gain overrides. The shipped files live in
``runs/scenarios/<name>.toml``; any other TOML file with the same schema works too.

Schema (every key, its unit and default; "required" has no default)::

    description          str                   ""       one line, shown by ``odin-sim list``
    duration_s           float [s] > 0         required  at most MAX_PHYSICS_STEPS = 1e9
                                                        physics steps (duration_s / timestep_s)
    seed                 int >= 0              0        also seeds a sine_noise current
                                                        unless it sets its own seed
    timestep_s           float [s] > 0         0.001    physics step
    control_rate_hz      float [Hz] > 0        1000     1 / (rate · timestep_s) must be whole
    record_rate_hz       float [Hz] > 0        50       Rerun recording, <= control_rate_hz
    velocity_feedback    "ground" | "water"    required docs/formulation.md §7
    model_error          float [-] in [-0.9, 9] 0       nominal model = (1 + e) · true M, D
    [hydro]              net_buoyancy_N [N] (0), water_density_kg_m3 [kg/m^3] (1025, <= 1e5),
                         quadratic_drag "isotropic" | "per_axis" ("isotropic": a sphere's
                         drag along the water-relative velocity; "per_axis" for other hulls)
    [thrusters]          max_thrust_N [N] > 0, time_constant_s [s] > 0 (both default: MJCF)
    [path]   kind = "paper": approach ("step" | "smooth"), approach_duration_s [s],
                      line_duration_s [s] (all required), start_tracking_m, finish_m [m]
                      (default: the paper's points)
             kind = "point": position_m [m] (required)
             kind = "helix": center_m [m], radius_m [m], rise_per_turn_m [m], period_s [s]
                      (required), ramp_duration_s [s] (period_s), phase0_deg [deg] (0),
                      counterclockwise (true)
             kind = "lawnmower": origin_m [m] (x, y of the first leg's start), depth_m [m]
                      (z = -depth_m), leg_length_m [m], spacing_m [m], legs, speed_mps [m/s],
                      ramp_duration_s [s] (all required), heading_deg [deg] (0),
                      side ("left" | "right", "left"); ``control.lawnmower``
    [initial]            position_m [m] (paper: the path's initial point [0, 1, 0]; point:
                         the set point; helix, lawnmower: p_d(0)), euler_deg [deg] roll,
                         pitch, yaw (0)
    [region] shape = "sphere": radius_m [m]; "box": half_sizes_m [m] (inf leaves an axis
             free); "ellipsoid": semi_axes_m [m]; kp (1; [1/m^2] for sphere and box, [m^2]
             for ellipsoid; a box takes one number or three)
    [current] kind = "none" | "constant" (velocity_mps [m/s]) | "sine_noise" (amplitude_mps
             [m/s], frequency_hz [Hz] required; mean_mps [m/s] (0), phase_deg [deg] (0),
             noise_std_mps [m/s] (0), noise_correlation_time_s [s] (5),
             noise_filter_time_s [s] (0.5), seed (the scenario's))
             | "per_axis" (tables [current.x], [current.y], [current.z], each a current)
             | "tidal" (major_mps [m/s] required; minor_mps [m/s] (0, <= major_mps),
             orientation_deg [deg] (0), phase_deg [deg] (0), period_s [s] (M2: 44712),
             counterclockwise (true); ``hydro.currents.TidalCurrent``);
             optional [current.window]: start_s, end_s [s] (required, inside the run),
             ramp_s [s] (1.0, <= end_s - start_s): makes it a WindowedCurrent. The window of the
             metrics is (start_s, end_s), or (nan, nan) without a window.
    [metrics]            norm_sample_rate_hz [Hz] (10), convergence_tolerance_m [m] (0.02),
                         region_tolerance_m [m] (0.01)
    [controllers.common] gain overrides applied to every controller that has the gain
                         (e.g. lam, the sliding-surface gain λ [1/s])
    [controllers.<name>] gain overrides for one controller (e.g. region_stsmc.lam_p, λ_p)
    [thrusters] allocator, [[faults]]: thruster faults and the allocator (``runs.config.faults``)
    [sensing]            mode = "ideal" (default: the exact state) | "realistic" (sensors and
                         an estimator); per-sensor tables, see ``sensing.config``

Sizes and magnitudes are bounded by ``common.limits`` (one table, with units): physics steps,
physics steps per control tick, recorded samples, lawnmower legs, |positions|, lengths, radii
and region sizes (<= 1e7 m), path and current speeds (<= 1000 m/s, a helix's 2π r / period_s
too); every path duration (ramps, approach, line, a helix's period) is >= timestep_s.
Every error is one :class:`ScenarioError` naming the file, the field (dotted path) and what
was expected.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Literal

import numpy as np

from odin_sim.common import validation as check
from odin_sim.common.limits import (
    MAX_DISTANCE_M,
    MAX_DURATION_S,
    MAX_LAWNMOWER_LEGS,
    MAX_PHYSICS_STEPS,
    MAX_SPEED_MPS,
    over_limit,
)
from odin_sim.control import registry
from odin_sim.control.kinematics import PITCH_LIMIT_RAD
from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.control.reference import (
    PAPER_FINISH_M,
    PAPER_INITIAL_M,
    PAPER_START_TRACKING_M,
    HelixPath,
    PaperPath,
    PointPath,
)
from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
from odin_sim.hydro.currents import (
    M2_PERIOD_S,
    ConstantCurrent,
    Current,
    NoCurrent,
    PerAxisCurrent,
    SineNoiseCurrent,
    TidalCurrent,
    WindowedCurrent,
)
from odin_sim.hydro.model import ThrusterParams, build_model
from odin_sim.hydro.params import QUADRATIC_DRAG_FORMS, HydroParams
from odin_sim.hydro.sensing.config import SensingConfig, read_sensing
from odin_sim.runs.config.faults import FaultSetup, read_fault_fields
from odin_sim.runs.config.shipped import SCENARIOS
from odin_sim.runs.config.toml import REQUIRED, ErrorFactory, InputFileError, Table, read_file
from odin_sim.runs.metrics.run_metrics import MetricSettings

__all__ = [
    "SCENARIO_DIR",
    "Scenario",
    "ScenarioError",
    "dotted_key",
    "is_override_key",
    "load_scenario",
    "parse_override",
    "resolve_scenario",
    "scenario_names",
]

NO_FAULTS = FaultSetup()
"""The blind allocator and no faults: a scenario without ``[[faults]]``."""

SCENARIO_DIR: Path = SCENARIOS.folder
"""Folder of the shipped scenario files (package data ``runs/scenarios/*.toml``)."""

VELOCITY_FEEDBACK = ("ground", "water")
PATH_KINDS = ("paper", "point", "helix", "lawnmower")
REGION_SHAPES = ("sphere", "box", "ellipsoid")
CURRENT_KINDS = ("none", "constant", "sine_noise", "per_axis", "tidal")
_KEY_PART = re.compile(r"^[A-Za-z0-9_\-]+$")
_INDEX = re.compile(r"^[0-9]+$")
_BRACKET_INDEX = re.compile(r"\[([0-9]+)\]")

D = MAX_DISTANCE_M  # |position|, length, radius, region size [m] (common.limits)
V = MAX_SPEED_MPS  # path speed, current speed [m/s] (common.limits)

DesiredPath = PaperPath | PointPath | HelixPath | LawnmowerPath
RegionShape = SphereRegion | BoxRegion | EllipsoidRegion


class ScenarioError(InputFileError, ValueError):
    """A scenario file or override is wrong. ``str()`` is one line: file, field, expectation
    (``runs.config.toml.InputFileError``: ``source``, ``field``, ``reason``)."""


@dataclass(frozen=True)
class Scenario:
    """One experiment, validated (SI units unless the name says otherwise).

    Attributes
    ----------
    name : scenario name (the file's stem)
    source : the TOML file it was read from (absolute)
    description : one line
    duration_s : simulated time [s]
    seed : random seed of the run; seeds a sine_noise current that sets no seed of its own
    timestep_s : physics time step [s]
    control_rate_hz : controller rate [Hz]; an integer number of physics steps per control step
    record_rate_hz : rate of the Rerun recording [Hz]
    velocity_feedback : "ground" (controllers measure ν over ground) or "water" (relative to
        the water, ν − [Rᵀ V_c; 0]), docs/formulation.md §7
    model_error : e [-]; the region controller's nominal model is (1 + e) × the true masses
        and damping
    hydro : hydro parameters of the simulated vehicle
    thrusters : thrust limit [N] and lag [s] of the eight thrusters
    path : desired position path (PaperPath, PointPath, HelixPath or LawnmowerPath)
    path_kind : "paper", "point", "helix" or "lawnmower"
    initial_eta : (6,) initial pose [x, y, z (m); φ, θ, ψ (rad)], read-only
    region : objective region of the region controller (SphereRegion, BoxRegion, Ellipsoid…)
    region_shape : "sphere", "box" or "ellipsoid"
    current : ocean current (hydro.currents)
    current_kind : kind of the outermost current table ("none", "constant", …)
    perturbation_window_s : (start, end) of the current's window [s]; (nan, nan) without one
    metrics : how the metrics are taken
    controller_gains : controller name -> gain overrides, each validated with
        ``control.registry.make_gains``; every controller name is present ({} when none)
    overrides : the ``--set`` strings applied, in order
    config : the TOML table after the overrides, as read (for the run's metadata)
    faults : the allocator and the thruster faults (``runs.config.faults``)
    sensing : what the controllers are given: exact state or sensors + estimator
        (``[sensing]``, ``sensing.config``)
    """

    name: str
    source: Path
    description: str
    duration_s: float
    seed: int
    timestep_s: float
    control_rate_hz: float
    record_rate_hz: float
    velocity_feedback: Literal["ground", "water"]
    model_error: float
    hydro: HydroParams
    thrusters: ThrusterParams
    path: DesiredPath
    path_kind: Literal["paper", "point", "helix", "lawnmower"]
    initial_eta: np.ndarray
    region: RegionShape
    region_shape: Literal["sphere", "box", "ellipsoid"]
    current: Current
    current_kind: str
    perturbation_window_s: tuple[float, float]
    metrics: MetricSettings
    controller_gains: Mapping[str, Mapping[str, object]]
    overrides: tuple[str, ...] = ()
    config: Mapping[str, object] | None = None
    faults: FaultSetup = NO_FAULTS
    sensing: SensingConfig = field(default_factory=SensingConfig)

    @property
    def control_period_s(self) -> float:
        """Control step 1 / control_rate_hz [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def physics_steps_per_control(self) -> int:
        """Physics steps per control step (an integer by validation)."""
        return round(1.0 / (self.control_rate_hz * self.timestep_s))

    @property
    def n_control_steps(self) -> int:
        """Control steps in the run, round(duration_s · control_rate_hz)."""
        return round(self.duration_s * self.control_rate_hz)

    @property
    def region_size_m(self) -> float:
        """Radius of a sphere region, else the region's bounding radius [m]."""
        if isinstance(self.region, SphereRegion):
            return float(self.region.radius_m)
        return float(self.region.bounding_radius_m)


# --------------------------------------------------------------------------- files and names


def scenario_names() -> tuple[str, ...]:
    """Names of the shipped scenarios, sorted.

    Returns
    -------
    tuple[str, ...]
        The stems of the ``.toml`` files of the package's ``scenarios`` folder (e.g.
        ``"paper"``), in alphabetical order.
    """
    return SCENARIOS.names()


def resolve_scenario(name_or_path: str | Path) -> Path:
    """The file of a shipped scenario name, or an existing TOML file path (absolute)
    (``runs.config.shipped``'s rules).

    Parameters
    ----------
    name_or_path : str or Path
        A path (``~`` expanded; an existing file wins over a shipped name of the same
        spelling), or the name of a shipped scenario (``scenario_names``).

    Returns
    -------
    Path
        The scenario file, absolute.

    Raises
    ------
    ScenarioError : neither a shipped name nor an existing file
    """
    return SCENARIOS.resolve(name_or_path, ScenarioError)


# --------------------------------------------------------------------------- overrides


def parse_override(text: str, source: str | Path = "--set") -> tuple[tuple[str, ...], object]:
    """Split a ``dotted.key=value`` override into its key parts and its TOML value.

    The value is parsed as a TOML value (``10``, ``0.5``, ``nan``, ``true``, ``[1, 0, 0]``,
    ``"text"``); anything else that is not TOML is taken as a bare string (``ground``).

    Parameters
    ----------
    text : str
        The override, ``dotted.key=value`` (spaces around the key and the value are dropped).
    source : str or Path
        What an error names as the file (``--set`` for the command line).

    Returns
    -------
    tuple[tuple[str, ...], object]
        The key's parts (``("current", "velocity_mps")``) and the value (int, float, bool,
        str, list or dict, as TOML reads it; a bare word as a str).

    Raises
    ------
    ScenarioError : no ``=``, an empty or malformed key, an empty value, or a value that
        starts like a TOML array, table or string but is not one
    """
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key:
        raise ScenarioError(source, None, f"--set {text!r}: expected dotted.key=value")
    parts = tuple(key.split("."))
    if not is_override_key(key):
        raise ScenarioError(
            source,
            None,
            f"--set {text!r}: expected a key of letters, digits, _ and - parts joined by dots",
        )
    if not value:
        raise ScenarioError(source, key, f"--set {text!r}: expected a value after '='")
    try:
        return parts, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError as exc:
        if value[0] in "[{\"'":
            raise ScenarioError(
                source, key, f"--set {text!r}: invalid TOML value ({exc})"
            ) from None
        return parts, value


def is_override_key(key: str) -> bool:
    """Whether ``key`` is a ``--set`` key: parts of letters, digits, _ and - joined by dots.

    Parameters
    ----------
    key : str
        A dotted key, e.g. ``faults.0.at_s``.

    Returns
    -------
    bool
        True when every part between the dots is a non-empty run of those characters.
    """
    return all(_KEY_PART.match(part) for part in key.split("."))


def dotted_key(field: str) -> str:
    """The ``--set`` key of a field as the loader's errors name it: ``faults[0].at_s`` ->
    ``faults.0.at_s`` (an entry of an array of tables is the part after the array's name).

    Parameters
    ----------
    field : str
        A field as an error names it, with ``[i]`` indices.

    Returns
    -------
    str
        The same field with each ``[i]`` written ``.i``.
    """
    return _BRACKET_INDEX.sub(r".\1", field)


def _is_table_array(value: object) -> bool:
    """An array of tables (``[[faults]]``), or an empty array that can become one."""
    return isinstance(value, list) and all(isinstance(v, dict) for v in value)


def _apply_overrides(
    raw: dict, overrides: Iterable[str], source: Path
) -> tuple[set[str], list[str]]:
    """Apply ``--set`` strings to the raw table in order; return the fields set.

    A part of digits after an array of tables is an entry's index, counted from 0 like the
    loader's messages (``faults.0.at_s`` is ``faults[0].at_s``); the index one past the last
    entry appends one (an absent array is created), so ``faults.0.thruster=3`` … adds a fault
    to a scenario without one. The fields are returned as the errors name them (brackets).
    """
    touched: set[str] = set()
    applied: list[str] = []
    for text in overrides:
        parts, value = parse_override(text, source)
        container: dict | list = raw
        name = ""
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            if isinstance(container, list):
                size = len(container)
                if not _INDEX.match(part) or int(part) > size:
                    raise ScenarioError(
                        source,
                        f"{name}[{part}]" if _INDEX.match(part) else name,
                        f"--set {text!r}: expected an entry index 0–{size} after {name} (an "
                        f"array of {size} table{'s' if size != 1 else ''}, counted from 0; "
                        f"{size} appends one), got {part!r}",
                    )
                index = int(part)
                name = f"{name}[{index}]"
                if index == size:
                    container.append({} if not last else value)
                    touched.add(name)  # an entry this override created
                elif last:
                    container[index] = value
                if last:
                    break
                inner = container[index]
            else:
                name = f"{name}.{part}" if name else part
                if last:
                    container[part] = value
                    break
                if part not in container:
                    container[part] = [] if _INDEX.match(parts[depth + 1]) else {}
                inner = container[part]
            if not isinstance(inner, dict) and not _is_table_array(inner):
                raise ScenarioError(
                    source,
                    name,
                    f"--set {text!r}: {name} is {check.describe(inner)}, not a table"
                    + (" or an array of tables" if _INDEX.match(parts[depth + 1]) else ""),
                )
            container = inner
        touched.add(name)
        applied.append(text)
    return touched, applied


# --------------------------------------------------------------------------- typed reading


def _error_factory(source: Path, touched: set[str]) -> ErrorFactory:
    """Errors of ``source``; a field set (or inside a table set) by ``--set`` says so."""

    def error(field: str | None, reason: str) -> ScenarioError:
        if field is not None:
            # every enclosing field: "faults[0].at_s" is inside "faults[0]" and "faults"
            ends = [m.start() for m in re.finditer(r"[.\[]", field)] + [len(field)]
            if any(field[:end] in touched for end in ends):
                reason += " (from --set)"
        return ScenarioError(source, field, reason)

    return error


# --------------------------------------------------------------------------- sections


def _read_path(table: Table, timestep_s: float) -> tuple[str, dict]:
    """Path kind and the constructor arguments (the initial point is added later).

    A ramp or a leg of the timing shorter than one physics step would be a jump, whose
    derivatives (÷ T, ÷ T²) overflow for a tiny T: every path duration is >= timestep_s.
    """
    step = {
        "ge": timestep_s,
        "le": MAX_DURATION_S,
        "note": f"a duration >= timestep_s = {timestep_s:g} s (and <= {MAX_DURATION_S:g} s)",
    }
    kind = table.choice("kind", PATH_KINDS)
    args: dict[str, object] = {}
    if kind == "paper":
        args["approach"] = table.choice("approach", ("step", "smooth"))
        args["approach_duration_s"] = table.number("approach_duration_s", **step)
        args["line_duration_s"] = table.number("line_duration_s", **step)
        args["start_tracking_m"] = table.vector3(
            "start_tracking_m", PAPER_START_TRACKING_M, ge=-D, le=D
        )
        args["finish_m"] = table.vector3("finish_m", PAPER_FINISH_M, ge=-D, le=D)
    elif kind == "point":
        args["position_m"] = table.vector3("position_m", ge=-D, le=D)
    elif kind == "lawnmower":
        origin = table.get("origin_m", REQUIRED)
        args["origin_m"] = table.checked("origin_m", check.vector, origin, length=2, ge=-D, le=D)
        args["depth_m"] = table.number("depth_m", ge=0, le=D)
        args["heading_rad"] = math.radians(table.number("heading_deg", 0.0))
        for key in ("leg_length_m", "spacing_m"):
            args[key] = table.number(key, gt=0, le=D)
        args["legs"] = table.integer("legs", ge=1, le=MAX_LAWNMOWER_LEGS)
        args["speed_mps"] = table.number("speed_mps", gt=0, le=V)
        args["ramp_duration_s"] = table.number("ramp_duration_s", **step)
        args["side"] = table.choice("side", ("left", "right"), "left")
        # each turn (π spacing / 2 long) takes at least one physics step at speed_mps: its
        # centripetal acceleration speed² / (spacing / 2) stays finite
        least = 2.0 * args["speed_mps"] * timestep_s / math.pi  # type: ignore[operator]
        if args["spacing_m"] < least:  # type: ignore[operator]
            raise table.error(
                "spacing_m",
                f"expected a spacing >= 2 speed_mps timestep_s / π = {least:g} m (a turn of "
                f"at least one physics step), got {args['spacing_m']!r}",
            )
    else:
        args["center_m"] = table.vector3("center_m", ge=-D, le=D)
        args["radius_m"] = table.number("radius_m", gt=0, le=D)
        args["rise_per_turn_m"] = table.number("rise_per_turn_m", ge=-D, le=D)
        args["period_s"] = table.number("period_s", **step)
        # the speed along the helix, 2π r / T (and the climb, rise / T), within MAX_SPEED_MPS
        speed = math.hypot(2.0 * math.pi * args["radius_m"], args["rise_per_turn_m"])  # type: ignore[arg-type]
        too_fast = over_limit(
            speed / args["period_s"],  # type: ignore[operator]
            "MAX_SPEED_MPS",
            "m/s",
            f"|(2π · radius_m, rise_per_turn_m)| / period_s = {speed:g} m / {args['period_s']:g} s",
        )
        if too_fast:
            raise table.error("period_s", too_fast)
        args["ramp_duration_s"] = table.number("ramp_duration_s", args["period_s"], **step)
        args["phase0_rad"] = math.radians(table.number("phase0_deg", 0.0))
        args["counterclockwise"] = table.boolean("counterclockwise", True)
    table.finish(f'for path kind "{kind}"')
    return kind, args


def _read_region(table: Table) -> tuple[str, RegionShape]:
    shape = table.choice("shape", REGION_SHAPES)
    if shape == "sphere":
        radius = table.number("radius_m", gt=0, le=D)
        kp = table.number("kp", 1.0, gt=0)
        region: RegionShape = SphereRegion(radius_m=radius, kp=kp)
    elif shape == "box":
        half = table.vector3("half_sizes_m", gt=0, allow_inf=True)
        if any(D < h < math.inf for h in half):
            raise table.error(
                "half_sizes_m",
                f"expected half-sizes <= {D:g} m or inf (a free axis), got {list(half)!r}",
            )
        if not any(math.isfinite(h) for h in half):
            raise table.error("half_sizes_m", "expected at least one finite half-size")
        kp_value = table.get("kp", 1.0)
        if check.is_real(kp_value):
            kp: object = table.checked("kp", check.real, kp_value, gt=0)
        else:
            kp = np.array(table.vector3("kp", gt=0))
        region = BoxRegion(half_sizes_m=np.array(half), kp=kp)  # type: ignore[arg-type]
    else:
        axes = table.vector3("semi_axes_m", gt=0, le=D)
        kp = table.number("kp", 1.0, gt=0)
        region = EllipsoidRegion(semi_axes_m=np.array(axes), kp=kp)  # type: ignore[arg-type]
    table.finish(f'for region shape "{shape}"')
    return shape, region


def _read_current(
    table: Table,
    seed: int,
    duration_s: float,
    windows: list[tuple[float, float]],
    timestep_s: float,
) -> tuple[str, Current]:
    """One current table (recursively for per_axis); appends its window to ``windows``.

    What varies in time is resolved by the physics step: a frequency <= its Nyquist
    frequency 1 / (2 timestep_s), a period >= 2 timestep_s, time constants >= timestep_s
    (beyond them 2π f t and dt / τ overflow into NaN).
    """
    nyquist = {"le": 0.5 / timestep_s, "note": f"a frequency <= 1 / (2 timestep_s) = "
               f"{0.5 / timestep_s:g} Hz, the physics step's Nyquist frequency"}  # fmt: skip
    time_constant = {"ge": timestep_s, "note": f"a time >= timestep_s = {timestep_s:g} s"}
    kind = table.choice("kind", CURRENT_KINDS)
    current: Current
    if kind == "none":
        current = NoCurrent()
    elif kind == "constant":
        current = ConstantCurrent(velocity_mps=table.vector3("velocity_mps", ge=-V, le=V))
    elif kind == "sine_noise":
        args: dict[str, object] = {
            "amplitude_mps": table.vector3("amplitude_mps", scalar_ok=True, ge=-V, le=V),
            "frequency_hz": table.number("frequency_hz", ge=0, **nyquist),
            "seed": table.integer("seed", seed),
        }
        if table.has("mean_mps"):
            args["mean_mps"] = table.vector3("mean_mps", scalar_ok=True, ge=-V, le=V)
        if table.has("phase_deg"):
            args["phase_rad"] = math.radians(table.number("phase_deg"))
        if table.has("noise_std_mps"):
            args["noise_std_mps"] = table.vector3("noise_std_mps", scalar_ok=True, ge=0, le=V)
        for key in ("noise_correlation_time_s", "noise_filter_time_s"):
            if table.has(key):
                args[key] = table.number(key, **time_constant)
        current = SineNoiseCurrent(**args)  # type: ignore[arg-type]
    elif kind == "tidal":
        major = table.number("major_mps", ge=0, le=V)
        current = TidalCurrent(
            major_mps=major,
            minor_mps=table.number(
                "minor_mps", 0.0, ge=0, le=major, note=f"a speed <= major_mps = {major:g} m/s"
            ),
            orientation_rad=math.radians(table.number("orientation_deg", 0.0)),
            phase_rad=math.radians(table.number("phase_deg", 0.0)),
            period_s=table.number(
                "period_s",
                M2_PERIOD_S,
                ge=2 * timestep_s,
                note=f"a period >= 2 timestep_s = {2 * timestep_s:g} s (the Nyquist period)",
            ),
            counterclockwise=table.boolean("counterclockwise", True),
        )
    else:
        axes = {}
        for axis in ("x", "y", "z"):
            sub = table.table(axis)
            if sub is not None:
                axes[axis] = _read_current(sub, seed, duration_s, windows, timestep_s)[1]
        current = PerAxisCurrent(**axes)

    window = table.table("window")
    if window is not None:
        current = _read_window(window, current, duration_s, windows)
    table.finish(f'for current kind "{kind}"')
    return kind, current


def _read_window(
    window: Table, current: Current, duration_s: float, windows: list[tuple[float, float]]
) -> WindowedCurrent:
    """``[current.window]``: ``current`` on from start_s to end_s [s] with ramps of ramp_s;
    appends (start_s, end_s) to ``windows``."""
    inside = f"a time inside the run, duration_s = {duration_s:g} s"
    start = window.number("start_s", ge=0, lt=duration_s, note=inside)
    end = window.number("end_s", gt=start, note=f"a time after start_s = {start:g} s")
    window.checked("end_s", check.real, end, le=duration_s, note=inside)
    # The ramp up must end by end_s, where the ramp down starts: a longer ramp makes the
    # current jump (the envelope is cut off below full strength), an impulse in V̇_c that
    # the sampled derivative misses (hydro.currents.WindowedCurrent). Default: 1 s.
    ramp_s = window.number(
        "ramp_s",
        1.0,
        ge=0,
        le=end - start,
        note=f"a ramp that fits inside the window, end_s - start_s = {end - start:g} s",
    )
    window.finish()
    windows.append((start, end))
    return WindowedCurrent(inner=current, start_s=start, end_s=end, ramp_s=ramp_s)


def _read_metrics(table: Table | None, control_rate_hz: float) -> MetricSettings:
    if table is None:
        return MetricSettings()
    args = {}
    for f in fields(MetricSettings):
        if table.has(f.name):
            args[f.name] = table.number(f.name, gt=0)
    table.finish()
    rate = args.get("norm_sample_rate_hz", MetricSettings.norm_sample_rate_hz)
    if rate > control_rate_hz:
        raise table.error(
            "norm_sample_rate_hz",
            f"expected a rate <= control_rate_hz = {control_rate_hz:g} Hz, got {rate!r}",
        )
    return MetricSettings(**args)


def _read_controllers(table: Table | None) -> dict[str, dict[str, object]]:
    """Per-controller gain overrides, [controllers.common] folded in, checked by make_gains."""
    names = registry.registered_names()  # installed, and plug-ins loaded from files
    gains: dict[str, dict[str, object]] = {name: {} for name in names}
    if table is None:
        return gains
    common = table.table("common")
    common_values = dict(common.data) if common is not None else {}
    specific: dict[str, Table] = {}
    for name in names:
        sub = table.table(name)
        if sub is not None:
            specific[name] = sub
    table.finish("(expected [controllers.common] or a controller name)")

    defaults = {name: {f.name for f in fields(registry.make_gains(name, {}))} for name in names}
    for key in common_values:
        if not any(key in d for d in defaults.values()):
            known = ", ".join(sorted(set().union(*defaults.values())))
            raise common.error(key, f"unknown gain, no controller has it (known: {known})")  # type: ignore[union-attr]
    for name in names:
        merged = {k: v for k, v in common_values.items() if k in defaults[name]}
        own = specific.get(name)
        if own is not None:
            for key in own.data:
                if key not in defaults[name]:
                    known = ", ".join(sorted(defaults[name]))
                    raise own.error(key, f"unknown gain (expected one of: {known})")
            merged.update(own.data)
        try:
            registry.make_gains(name, merged)
        except check.InvalidValueError as exc:
            # the gain object names the field it rejected (exc.field): say where it came from
            if own is not None and exc.field in own.data:
                raise own.error(exc.field, exc.reason) from None
            if common is not None and exc.field in common_values:
                raise common.error(exc.field, f"{exc.reason} (for {name})") from None
            raise table.error(name, str(exc)) from None
        gains[name] = merged
    return gains


def _check_vehicle(error: ErrorFactory, scenario: Scenario) -> None:
    """Build the vehicle once, so that an infeasible trim fails here and not in a run."""
    try:
        build_model(scenario.hydro, scenario.thrusters, scenario.timestep_s)
    except check.InvalidValueError as exc:
        field = {
            "net_buoyancy": "hydro.net_buoyancy_N",
            "water_density": "hydro.water_density_kg_m3",
            "max_thrust": "thrusters.max_thrust_N",
            "time_constant": "thrusters.time_constant_s",
            "timestep": "timestep_s",
        }.get(exc.field)
        raise error(field, exc.reason if field else str(exc)) from None
    except ValueError as exc:  # not a field's value (e.g. the MJCF's own dry mass)
        raise error(None, str(exc)) from None


@dataclass(frozen=True)
class _Timing:
    """The top-level numbers every section is checked against."""

    duration_s: float
    seed: int
    timestep_s: float
    control_rate_hz: float
    record_rate_hz: float


def _read_timing(top: Table) -> _Timing:
    """duration_s, seed, timestep_s and the rates, each on its own (:func:`_check_timing`
    checks them together)."""
    return _Timing(
        duration_s=top.number("duration_s", gt=0),
        seed=top.integer("seed", 0),
        timestep_s=top.number("timestep_s", 0.001, gt=0),
        control_rate_hz=top.number("control_rate_hz", 1000.0, gt=0),
        record_rate_hz=top.number("record_rate_hz", 50.0, gt=0),
    )


def _check_timing(top: Table, timing: _Timing, touched: set[str]) -> None:
    """The bounds between the timing fields: whole physics steps per control tick, at least
    two ticks, ``common.limits``' step, duration and sample counts."""
    duration_s, timestep_s = timing.duration_s, timing.timestep_s
    control_rate_hz, record_rate_hz = timing.control_rate_hz, timing.record_rate_hz
    physics_steps = duration_s / timestep_s
    if not physics_steps <= MAX_PHYSICS_STEPS:
        only_step_set = "timestep_s" in touched and "duration_s" not in touched
        raise top.error(
            "timestep_s" if only_step_set else "duration_s",
            f"expected at most {MAX_PHYSICS_STEPS:.0e} physics steps (duration_s / timestep_s; "
            f"<= {MAX_PHYSICS_STEPS * timestep_s:g} s at timestep_s = {timestep_s:g} s), got "
            f"{duration_s!r} s = {physics_steps:.3g} steps",
        )
    too_long = over_limit(duration_s, "MAX_DURATION_S", "s", "duration_s")  # a huge timestep_s
    if too_long:
        raise top.error("duration_s", too_long)
    period = control_rate_hz * timestep_s  # 0.0 if the product underflows (5e-324 Hz)
    steps = 1.0 / period if period > 0 else math.inf
    if (
        not math.isfinite(steps)
        or round(steps) < 1
        or abs(steps - round(steps)) > 1e-9 * max(steps, 1.0)
    ):
        raise top.error(
            "control_rate_hz",
            f"expected a rate whose period is a whole number of physics steps of timestep_s = "
            f"{timestep_s:g} s (1 / ({control_rate_hz:g} Hz · {timestep_s:g} s) = {steps:.6g})",
        )
    if duration_s * control_rate_hz < 2.0 - 1e-9:
        raise top.error(
            "duration_s",
            f"expected at least two control steps (>= {2.0 / control_rate_hz:g} s), "
            f"got {duration_s!r}",
        )
    too_many = over_limit(
        steps,
        "MAX_STEPS_PER_TICK",
        "physics steps per control tick",
        f"1 / ({control_rate_hz:g} Hz · {timestep_s:g} s)",
    )
    if too_many:
        raise top.error("control_rate_hz", too_many)
    if record_rate_hz > control_rate_hz:
        raise top.error(
            "record_rate_hz",
            f"expected a rate <= control_rate_hz = {control_rate_hz:g} Hz, got {record_rate_hz!r}",
        )
    too_many = over_limit(
        duration_s * record_rate_hz,
        "MAX_RECORD_SAMPLES",
        "recorded samples",
        f"duration_s · record_rate_hz = {duration_s:g} s · {record_rate_hz:g} Hz",
    )
    if too_many:
        raise top.error("record_rate_hz", too_many)


def _read_hydro(table: Table | None) -> HydroParams:
    hydro = HydroParams()
    if table is None:
        return hydro
    hydro = HydroParams(
        water_density=table.number("water_density_kg_m3", hydro.water_density, gt=0, le=1e5),
        net_buoyancy=table.number("net_buoyancy_N", hydro.net_buoyancy),
        quadratic_drag=table.choice("quadratic_drag", QUADRATIC_DRAG_FORMS, hydro.quadratic_drag),
    )
    table.finish()
    return hydro


def _read_thrusters(table: Table | None) -> ThrusterParams:
    if table is None:
        return ThrusterParams()
    thrusters = ThrusterParams(
        max_thrust=table.number("max_thrust_N", None, gt=0),
        time_constant=table.number("time_constant_s", None, gt=0),
    )
    table.finish()
    return thrusters


def _read_initial(table: Table | None) -> tuple[tuple[float, ...] | None, tuple[float, ...]]:
    """The initial position [m] (None: the path's) and Euler angles [deg]."""
    euler_deg: tuple[float, ...] = (0.0, 0.0, 0.0)
    if table is None:
        return None, euler_deg
    position = table.vector3("position_m", ge=-D, le=D) if table.has("position_m") else None
    euler_deg = table.vector3("euler_deg", euler_deg)
    pitch_limit_deg = math.degrees(PITCH_LIMIT_RAD)
    if not abs(euler_deg[1]) < pitch_limit_deg:
        raise table.error(
            "euler_deg",
            f"expected a pitch (second angle) inside ±{pitch_limit_deg:g} deg, got "
            f"{euler_deg[1]!r} (the Euler-angle kinematics are singular at ±90°)",
        )
    table.finish()
    return position, euler_deg


def _make_path(
    kind: str, args: dict, position: tuple[float, ...] | None, euler_deg: tuple[float, ...]
) -> tuple[DesiredPath, np.ndarray]:
    """The desired path and the initial pose η(0) [m, rad] (read-only): the given position,
    else the paper's initial point or the path's p_d(0)."""
    path: DesiredPath
    if kind == "paper":
        initial = position if position is not None else PAPER_INITIAL_M
        path = PaperPath(initial_m=np.array(initial), **_arrays(args))
    elif kind == "point":
        path = PointPath(**_arrays(args))
    elif kind == "lawnmower":
        path = LawnmowerPath(**args)
    else:
        path = HelixPath(**_arrays(args))
    if position is None:
        position = PAPER_INITIAL_M if kind == "paper" else tuple(path.sample(0.0)[0][0])
    initial_eta = np.array([*position, *np.radians(euler_deg)], dtype=float)
    initial_eta.setflags(write=False)
    return path, initial_eta


def _read_source(source: Path) -> dict:
    """The raw TOML table of a scenario file (``runs.config.toml.read_file``)."""

    def error(field: str | None, reason: str) -> ScenarioError:
        return ScenarioError(source, field, reason)

    return read_file(source, error)[0]


# --------------------------------------------------------------------------- entry point


def load_scenario(
    name_or_path: str | Path, overrides: Sequence[str] = (), *, check_vehicle: bool = True
) -> Scenario:
    """Read, override and validate a scenario.

    Parameters
    ----------
    name_or_path : a shipped scenario name (``runs/scenarios/<name>.toml``) or a TOML file
    overrides : ``"dotted.key=value"`` strings, applied in order to the raw TOML table before
        validation (the value is a TOML value; bare words are strings)
    check_vehicle : also build the vehicle model, to reject an infeasible trim now

    Returns
    -------
    The validated scenario.

    Raises
    ------
    ScenarioError : one message naming the file, the field and what was expected
    """
    source = resolve_scenario(name_or_path)
    raw = _read_source(source)
    touched, applied = _apply_overrides(raw, overrides, source)
    error = _error_factory(source, touched)
    fault_setup, rest = read_fault_fields(raw, error)
    top = Table(error, rest)

    description = top.string("description", "")
    timing = _read_timing(top)
    velocity_feedback = top.choice("velocity_feedback", VELOCITY_FEEDBACK)
    model_error = top.number("model_error", 0.0, ge=-0.9, le=9.0)  # nominal 0.1-10 × true
    _check_timing(top, timing, touched)
    hydro = _read_hydro(top.table("hydro"))
    thrusters = _read_thrusters(top.table("thrusters"))
    path_kind, path_args = _read_path(top.table("path", required=True), timing.timestep_s)  # type: ignore[arg-type]
    path, initial_eta = _make_path(path_kind, path_args, *_read_initial(top.table("initial")))
    region_shape, region = _read_region(top.table("region", required=True))  # type: ignore[arg-type]
    windows: list[tuple[float, float]] = []
    current_kind, current = _read_current(
        top.table("current", required=True),  # type: ignore[arg-type]
        timing.seed,
        timing.duration_s,
        windows,
        timing.timestep_s,
    )
    window = (
        (min(w[0] for w in windows), max(w[1] for w in windows))
        if windows
        else (math.nan, math.nan)
    )
    metrics = _read_metrics(top.table("metrics"), timing.control_rate_hz)
    controller_gains = _read_controllers(top.table("controllers"))
    sensing_table = top.table("sensing")
    sensing_data = None if sensing_table is None else sensing_table.data
    sensing = read_sensing(sensing_data, error, timing.control_rate_hz)
    top.finish()

    scenario = Scenario(
        name=source.stem,
        source=source,
        description=description,
        duration_s=timing.duration_s,
        seed=timing.seed,
        timestep_s=timing.timestep_s,
        control_rate_hz=timing.control_rate_hz,
        record_rate_hz=timing.record_rate_hz,
        velocity_feedback=velocity_feedback,  # type: ignore[arg-type]
        model_error=model_error,
        hydro=hydro,
        thrusters=thrusters,
        path=path,
        path_kind=path_kind,  # type: ignore[arg-type]
        initial_eta=initial_eta,
        region=region,
        region_shape=region_shape,  # type: ignore[arg-type]
        current=current,
        current_kind=current_kind,
        perturbation_window_s=window,
        metrics=metrics,
        controller_gains=controller_gains,
        overrides=tuple(applied),
        config=raw,
        faults=fault_setup,
        sensing=sensing,
    )
    if check_vehicle:
        _check_vehicle(error, scenario)
    return scenario


def _arrays(args: dict) -> dict:
    """Constructor arguments with the 3-vectors as arrays."""
    return {k: np.array(v) if isinstance(v, tuple) else v for k, v in args.items()}
