"""The scenario's ``[sensing]`` table: sensor and estimator parameters, validated.

``mode = "ideal"`` (the default) hands the controllers the exact state, as before sensing
existed; ``mode = "realistic"`` puts the sensor models and the error-state EKF of
``sensing/`` between the vehicle and the controllers. Every other key overrides one default
(``docs/sensing.md`` gives the source or the assumption behind each)::

    [sensing]            mode = "ideal" | "realistic"
    [sensing.imu]        rate_hz [Hz] (200); gyro_noise_rad_s_rthz [rad/s/√Hz] (1.75e-4);
                         gyro_bias_walk_rad_s_rts [rad/s/√s] (1e-6);
                         gyro_bias_initial_rad_s [rad/s] (2e-3);
                         accel_noise_mps2_rthz [m/s²/√Hz] (1e-3);
                         accel_bias_walk_mps2_rts [m/s²/√s] (3e-5);
                         accel_bias_initial_mps2 [m/s²] (0.02)
    [sensing.ahrs]       rate_hz (50); roll_pitch_std_deg [deg] (0.2); heading_std_deg (1.0)
    [sensing.dvl]        rate_hz (5); bottom_track, water_track (true); bottom_scale [-]
                         (0.003), bottom_floor_mps [m/s] (0.002), water_scale (0.01),
                         water_floor_mps (0.005); dropout_probability [-] (0.05)
    [sensing.depth]      rate_hz (10); std_m [m] (0.02)
    [sensing.usbl]       rate_hz (1); std_floor_m [m] (0.05); std_per_range [-] (0.01);
                         latency_s [s] (0.5, < 1 / rate_hz); transceiver_m [m] ([0, 0, 10])
    [sensing.estimator]  current_walk_mps_rts [m/s/√s] (0.005); initial_position_std_m (0.1);
                         initial_velocity_std_mps (0.01); initial_attitude_std_deg (1.0);
                         initial_current_std_mps (0.05)

Every rate must divide the control rate (sensors sample on control ticks). Errors are raised
through the scenario's ``error(field, reason)`` factory, so they name the file and the dotted
field like every other scenario error.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields

SENSING_MODES = ("ideal", "realistic")

ErrorFactory = Callable[[str, str], Exception]


@dataclass(frozen=True)
class ImuParams:
    """Gyro and accelerometer: white noise density, bias random walk, initial bias (1σ).

    Attributes
    ----------
    rate_hz : float
        Sample rate [Hz]; divides the control rate.
    gyro_noise_rad_s_rthz : float
        Gyro white-noise density [rad/s/√Hz].
    gyro_bias_walk_rad_s_rts : float
        Gyro bias random walk [rad/s/√s].
    gyro_bias_initial_rad_s : float
        Gyro initial bias, 1σ per axis [rad/s].
    accel_noise_mps2_rthz : float
        Accelerometer white-noise density [m/s²/√Hz].
    accel_bias_walk_mps2_rts : float
        Accelerometer bias random walk [m/s²/√s].
    accel_bias_initial_mps2 : float
        Accelerometer initial bias, 1σ per axis [m/s²].
    """

    rate_hz: float = 200.0
    gyro_noise_rad_s_rthz: float = 1.75e-4
    gyro_bias_walk_rad_s_rts: float = 1e-6
    gyro_bias_initial_rad_s: float = 2e-3
    accel_noise_mps2_rthz: float = 1e-3
    accel_bias_walk_mps2_rts: float = 3e-5
    accel_bias_initial_mps2: float = 0.02


@dataclass(frozen=True)
class AhrsParams:
    """Attitude: white noise on roll/pitch and on heading (1σ).

    Attributes
    ----------
    rate_hz : float
        Sample rate [Hz].
    roll_pitch_std_deg : float
        Roll and pitch noise, 1σ [deg].
    heading_std_deg : float
        Heading (yaw) noise, 1σ [deg].
    """

    rate_hz: float = 50.0
    roll_pitch_std_deg: float = 0.2
    heading_std_deg: float = 1.0


@dataclass(frozen=True)
class DvlParams:
    """DVL: σ = scale·|v| + floor per axis, for bottom track and water track; ping dropouts.

    Attributes
    ----------
    rate_hz : float
        Ping rate [Hz].
    bottom_track, water_track : bool
        Whether the DVL measures the velocity over ground, resp. relative to the water.
    bottom_scale : float
        Bottom-track noise per unit speed [-].
    bottom_floor_mps : float
        Bottom-track noise floor [m/s].
    water_scale : float
        Water-track noise per unit speed [-].
    water_floor_mps : float
        Water-track noise floor [m/s].
    dropout_probability : float
        Probability that a ping returns nothing, in [0, 1) [-].
    """

    rate_hz: float = 5.0
    bottom_track: bool = True
    water_track: bool = True
    bottom_scale: float = 0.003
    bottom_floor_mps: float = 0.002
    water_scale: float = 0.01
    water_floor_mps: float = 0.005
    dropout_probability: float = 0.05


@dataclass(frozen=True)
class DepthParams:
    """Pressure depth: white noise (1σ).

    Attributes
    ----------
    rate_hz : float
        Sample rate [Hz].
    std_m : float
        Depth noise, 1σ [m].
    """

    rate_hz: float = 10.0
    std_m: float = 0.02


@dataclass(frozen=True)
class UsblParams:
    """Acoustic position fix: σ = floor + per_range·slant range per axis, delivered late.

    Attributes
    ----------
    rate_hz : float
        Fix rate [Hz].
    std_floor_m : float
        Noise floor, 1σ per axis [m].
    std_per_range : float
        Noise per metre of slant range [-].
    latency_s : float
        Delay from the measurement to its delivery [s], < 1 / rate_hz.
    transceiver_m : tuple[float, float, float]
        The transceiver's position in W [m] (the slant range is from it).
    """

    rate_hz: float = 1.0
    std_floor_m: float = 0.05
    std_per_range: float = 0.01
    latency_s: float = 0.5
    transceiver_m: tuple[float, float, float] = (0.0, 0.0, 10.0)


@dataclass(frozen=True)
class EstimatorParams:
    """Filter tuning that is not a sensor's: current random walk, initial uncertainty (1σ).

    Attributes
    ----------
    current_walk_mps_rts : float
        Random walk of the estimated water current [m/s/√s].
    initial_position_std_m : float
        Initial position uncertainty, 1σ per axis [m].
    initial_velocity_std_mps : float
        Initial velocity uncertainty, 1σ per axis [m/s].
    initial_attitude_std_deg : float
        Initial attitude uncertainty, 1σ per axis [deg].
    initial_current_std_mps : float
        Initial current uncertainty, 1σ per axis [m/s].
    """

    current_walk_mps_rts: float = 0.005
    initial_position_std_m: float = 0.1
    initial_velocity_std_mps: float = 0.01
    initial_attitude_std_deg: float = 1.0
    initial_current_std_mps: float = 0.05


@dataclass(frozen=True)
class SensingConfig:
    """The whole ``[sensing]`` table.

    Attributes
    ----------
    mode : str
        ``"ideal"`` (the exact state to the controllers) or ``"realistic"``.
    imu, ahrs, dvl, depth, usbl : ImuParams, AhrsParams, DvlParams, DepthParams, UsblParams
        The sensors' parameters.
    estimator : EstimatorParams
        The EKF's own tuning.
    """

    mode: str = "ideal"
    imu: ImuParams = field(default_factory=ImuParams)
    ahrs: AhrsParams = field(default_factory=AhrsParams)
    dvl: DvlParams = field(default_factory=DvlParams)
    depth: DepthParams = field(default_factory=DepthParams)
    usbl: UsblParams = field(default_factory=UsblParams)
    estimator: EstimatorParams = field(default_factory=EstimatorParams)

    @property
    def realistic(self) -> bool:
        """True when the sensor models and the estimator are in the loop."""
        return self.mode == "realistic"


_SECTIONS = {
    "imu": ImuParams,
    "ahrs": AhrsParams,
    "dvl": DvlParams,
    "depth": DepthParams,
    "usbl": UsblParams,
    "estimator": EstimatorParams,
}
_PROBABILITIES = {"dropout_probability"}


def _describe(value: object) -> str:
    return f"{type(value).__name__} {value!r}"


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _read_value(path: str, name: str, default: object, value: object, error: ErrorFactory):
    """One field, checked against its default's type: bool, 3-vector, or a number >= 0."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise error(path, f"expected true or false, got {_describe(value)}")
        return value
    if isinstance(default, tuple):
        if not (isinstance(value, list) and len(value) == 3 and all(map(_number, value))):
            raise error(path, f"expected 3 numbers [x, y, z] [m], got {_describe(value)}")
        if not all(math.isfinite(v) for v in value):
            raise error(path, f"expected finite numbers, got {value!r}")
        return tuple(float(v) for v in value)
    if not _number(value) or not math.isfinite(value):  # type: ignore[arg-type]
        raise error(path, f"expected a finite number, got {_describe(value)}")
    value = float(value)  # type: ignore[arg-type]
    if name == "rate_hz" and not value > 0:
        raise error(path, f"expected a rate > 0 Hz, got {value!r}")
    if value < 0:
        raise error(path, f"expected a number >= 0, got {value!r}")
    if name in _PROBABILITIES and not value < 1:
        raise error(path, f"expected a probability in [0, 1), got {value!r}")
    return value


def _check_rate(path: str, rate_hz: float, control_rate_hz: float, error: ErrorFactory) -> None:
    ratio = control_rate_hz / rate_hz  # inf for a subnormal rate
    if not math.isfinite(ratio) or ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise error(
            path,
            f"expected a rate that divides control_rate_hz = {control_rate_hz:g} Hz (sensors "
            f"sample on control ticks), got {rate_hz!r}",
        )


def read_sensing(
    table: Mapping[str, object] | None, error: ErrorFactory, control_rate_hz: float
) -> SensingConfig:
    """Validate the raw ``[sensing]`` TOML table (None: absent) into a :class:`SensingConfig`.

    Parameters
    ----------
    table : Mapping[str, object] or None
        The ``[sensing]`` table as TOML read it; None when the scenario has none.
    error : ErrorFactory
        ``error(field, reason)`` builds the scenario's error for a dotted field path
        (``sensing.dvl.rate_hz``).
    control_rate_hz : float
        The scenario's control rate [Hz]: every sensor rate must divide it.

    Returns
    -------
    SensingConfig
        The defaults with the table's values (rates [Hz], noises in their fields' units).

    Raises
    ------
    Exception
        ``error``'s, on an unknown key, a value of the wrong kind or out of range, a rate
        that does not divide the control rate, or a USBL latency >= 1 / rate_hz.
    """
    if table is None:
        return SensingConfig()
    if not isinstance(table, Mapping):
        raise error("sensing", f"expected a table, got {_describe(table)}")
    mode = table.get("mode", "ideal")
    if mode not in SENSING_MODES:
        raise error("sensing.mode", f'expected one of "ideal" | "realistic", got {_describe(mode)}')
    sections: dict[str, object] = {}
    for key, value in table.items():
        if key == "mode":
            continue
        if key not in _SECTIONS:
            allowed = ", ".join(["mode", *_SECTIONS])
            raise error(f"sensing.{key}", f"unknown key (expected one of: {allowed})")
        if not isinstance(value, Mapping):
            raise error(f"sensing.{key}", f"expected a table, got {_describe(value)}")
        cls = _SECTIONS[key]
        defaults = cls()
        names = [f.name for f in fields(cls)]
        kwargs = {}
        for name, item in value.items():
            path = f"sensing.{key}.{name}"
            if name not in names:
                raise error(path, f"unknown key (expected one of: {', '.join(names)})")
            kwargs[name] = _read_value(path, name, getattr(defaults, name), item, error)
        sections[key] = cls(**kwargs)
    config = SensingConfig(mode=mode, **sections)  # type: ignore[arg-type]
    for key in ("imu", "ahrs", "dvl", "depth", "usbl"):
        rate = getattr(config, key).rate_hz
        _check_rate(f"sensing.{key}.rate_hz", rate, control_rate_hz, error)
    if not config.usbl.latency_s * config.usbl.rate_hz < 1.0:
        raise error(
            "sensing.usbl.latency_s",
            f"expected a latency < 1 / rate_hz = {1.0 / config.usbl.rate_hz:g} s (one fix in "
            f"flight at a time), got {config.usbl.latency_s!r}",
        )
    return config
