"""What each environment runs: its base scenario and the overrides that make one episode.

An episode is a scenario loaded with overrides (``runs.config.scenario.load_scenario``): the
environment's fixed ones (agent period, rates, duration, sensing, the user's ``set``) and the
episode's own, drawn from the environment's generator (the current, the start, the seed). The
overrides are returned in ``info["overrides"]`` at reset, so that
``odin-sim run SCENARIO --set ...`` reruns the same episode with any controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from odin_sim.common import validation as check
from odin_sim.envs.options import COMMON, EnvOptionError, Option
from odin_sim.hydro.sensing.config import SensingConfig
from odin_sim.runs.config.scenario import Scenario, ScenarioError, load_scenario

_SEED_RANGE = 2**31 - 1


def _toml(values: Sequence[float]) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def sensor_rate_caps(rate_hz: float) -> list[str]:
    """Overrides that slow the sensors faster than the agent (``hydro.sensing.config``'s
    defaults: IMU 200 Hz, AHRS 50 Hz) to one sample per agent tick: the sensors sample on
    control ticks, and the agent's tick is the control tick.

    Parameters
    ----------
    rate_hz : float
        The agent's rate [Hz].

    Returns
    -------
    list[str]
        ``sensing.<sensor>.rate_hz=<rate_hz>`` for each default rate above ``rate_hz``.
    """
    defaults = {"imu": SensingConfig().imu.rate_hz, "ahrs": SensingConfig().ahrs.rate_hz}
    return [f"sensing.{name}.rate_hz={rate_hz!r}" for name, hz in defaults.items() if hz > rate_hz]


class EpisodeSource:
    """Base: a fixed scenario; each episode draws its ``seed`` from the generator.

    Parameters
    ----------
    options : dict
        The parsed options (``envs.options.parse_options``): the base scenario is loaded
        with them now, so that a bad one fails at construction (``EnvOptionError``).
    """

    env_id = ""
    options: dict[str, Option] = COMMON
    default_duration_s: float | None = None  # None: the scenario's

    def __init__(self, options: dict) -> None:
        self.opt = options
        self.scenario_name = self.base_name()
        rate = 1.0 / options["control_period_s"]
        fixed = [f"control_rate_hz={rate!r}", f"record_rate_hz={min(rate, 50.0)!r}"]
        duration = options["duration_s"] or self.default_duration_s
        if duration is not None:
            fixed.append(f"duration_s={float(duration)!r}")
        if options["timestep_s"] is not None:
            fixed.append(f"timestep_s={options['timestep_s']!r}")
        if options["sensing"] is not None:
            fixed.append(f'sensing.mode="{options["sensing"]}"')
        if options["sensing"] == "realistic":
            fixed += sensor_rate_caps(rate)
        self.fixed = [*self.base_overrides(), *fixed, *options["set"]]
        self.base = self.load(self.fixed)  # checks the options against the scenario now
        period = 1.0 / self.base.control_rate_hz
        if not math.isclose(period, options["control_period_s"], rel_tol=1e-9):
            raise EnvOptionError(f"{self.env_id}: option control_period_s: expected {period}")

    def base_name(self) -> str:
        """The base scenario: a shipped name or a TOML file (each subclass says which).

        Returns
        -------
        str
            What ``load_scenario`` resolves.
        """
        raise NotImplementedError

    def base_overrides(self) -> list[str]:
        """Overrides the environment itself applies to its base scenario (before the user's).

        Returns
        -------
        list[str]
            ``dotted.key=value`` overrides; none here.
        """
        return []

    def load(self, overrides: Sequence[str]) -> Scenario:
        """The scenario with ``overrides``; a bad one is an :class:`EnvOptionError`.

        Parameters
        ----------
        overrides : Sequence[str]
            ``dotted.key=value`` overrides, applied in order.

        Returns
        -------
        Scenario
            The base scenario with them (the vehicle's trim is not checked).
        """
        try:
            return load_scenario(self.scenario_name, list(overrides), check_vehicle=False)
        except ScenarioError as exc:
            raise EnvOptionError(f"{self.env_id}: option scenario/set: {exc}") from None

    def episode_overrides(self, rng: np.random.Generator) -> list[str]:
        """The episode's own overrides, drawn from ``rng``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The environment's generator (``np_random``).

        Returns
        -------
        list[str]
            ``seed=<n>``, n uniform in [0, 2³¹ − 1).
        """
        return [f"seed={int(rng.integers(_SEED_RANGE))}"]

    def episode(self, rng: np.random.Generator) -> tuple[Scenario, list[str]]:
        """One episode's scenario and all its overrides (fixed, then the episode's).

        Parameters
        ----------
        rng : numpy.random.Generator
            The environment's generator.

        Returns
        -------
        tuple[Scenario, list[str]]
            The scenario and the overrides that rebuild it with ``odin-sim run``.
        """
        overrides = [*self.fixed, *self.episode_overrides(rng)]
        return self.load(overrides), overrides


STATION_KEEPING: dict[str, Option] = {
    **COMMON,
    "position_m": Option(
        (0.0, 0.0, -1.0),
        lambda n, v: tuple(check.vector(n, v, 3).tolist()),
        "the point to hold [m] in W (z up)",
    ),
    "initial_offset_m": Option(
        0.25, lambda n, v: check.real(n, v, ge=0.0), "start up to this far from it [m], uniform"
    ),
    "max_current_mps": Option(
        0.1, lambda n, v: check.real(n, v, ge=0.0, le=5.0), "current speed bound [m/s]"
    ),
    "current_direction": Option(
        "sphere",
        lambda n, v: check.choice(n, v, ("sphere", "horizontal")),
        "direction uniform on the sphere or in the horizontal plane",
    ),
    "gust_std_mps": Option(
        0.0, lambda n, v: check.real(n, v, ge=0.0, le=5.0), "Gauss–Markov gust std [m/s]"
    ),
    "gust_correlation_time_s": Option(
        5.0, lambda n, v: check.real(n, v, gt=0.0), "gust correlation time [s]"
    ),
}
"""Options of ``odin_sim/StationKeeping-v0``."""


class StationKeepingSource(EpisodeSource):
    """Hold ``position_m`` from a start within ``initial_offset_m``, in a current drawn per
    episode: speed uniform in [0, ``max_current_mps``], direction uniform on the sphere (or
    the horizontal circle), plus optional Gauss–Markov gusts (``hydro.currents``'
    ``sine_noise`` with no sine: mean = the drawn velocity, noise_std = ``gust_std_mps``)."""

    env_id = "odin_sim/StationKeeping-v0"
    options = STATION_KEEPING
    default_duration_s = 60.0

    def base_name(self) -> str:
        """``station-keeping`` (``runs/scenarios/station-keeping.toml``).

        Returns
        -------
        str
            The shipped scenario's name.
        """
        return "station-keeping"

    def base_overrides(self) -> list[str]:
        """The held point, and no current (each episode brings its own).

        Returns
        -------
        list[str]
            ``path.position_m=[…]`` [m] and ``current={kind="none"}``.
        """
        # The file's windowed current is replaced by each episode's (and by none in the base).
        return [f"path.position_m={_toml(self.opt['position_m'])}", 'current={kind="none"}']

    def episode_overrides(self, rng: np.random.Generator) -> list[str]:
        """The episode's seed, current and start, drawn from ``rng`` (the class docstring).

        Parameters
        ----------
        rng : numpy.random.Generator
            The environment's generator.

        Returns
        -------
        list[str]
            ``seed=<n>``, a ``sine_noise`` current of the drawn mean [m/s] and gusts, and
            ``initial.position_m`` [m] within ``initial_offset_m`` of the point (uniform in
            the ball).
        """
        seed = int(rng.integers(_SEED_RANGE))
        speed = rng.uniform(0.0, self.opt["max_current_mps"])
        if self.opt["current_direction"] == "sphere":
            direction = rng.standard_normal(3)
        else:
            direction = np.append(rng.standard_normal(2), 0.0)
        direction /= max(float(np.linalg.norm(direction)), 1e-300)
        offset = rng.standard_normal(3)
        offset *= (
            self.opt["initial_offset_m"]
            * rng.uniform() ** (1 / 3)
            / max(float(np.linalg.norm(offset)), 1e-300)
        )
        start = np.asarray(self.opt["position_m"]) + offset
        current = (
            f'current={{kind="sine_noise", amplitude_mps=0.0, frequency_hz=0.0, '
            f"mean_mps={_toml(speed * direction)}, noise_std_mps={self.opt['gust_std_mps']!r}, "
            f"noise_correlation_time_s={self.opt['gust_correlation_time_s']!r}}}"
        )
        return [f"seed={seed}", current, f"initial.position_m={_toml(start)}"]


PAPER_TRACK: dict[str, Option] = {
    **COMMON,
    "case": Option("a", lambda n, v: check.choice(n, v, ("a", "b")), "the paper's case"),
}
"""Options of ``odin_sim/PaperTrack-v0``: case (a) constant current, (b) sine plus noise."""


class PaperTrackSource(EpisodeSource):
    """The paper's path and current window (``paper-constant`` for case (a),
    ``paper-sine-noise`` for (b)); each episode draws the seed (case (b)'s noise)."""

    env_id = "odin_sim/PaperTrack-v0"
    options = PAPER_TRACK

    def base_name(self) -> str:
        """``paper-constant`` (case a) or ``paper-sine-noise`` (case b).

        Returns
        -------
        str
            The shipped scenario's name.
        """
        return {"a": "paper-constant", "b": "paper-sine-noise"}[self.opt["case"]]


def _scenario_name(name: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise check.InvalidValueError(name, "a shipped scenario name or a TOML file path", value)
    return value


SCENARIO: dict[str, Option] = {
    **COMMON,
    "scenario": Option(None, _scenario_name, "a shipped scenario name or a TOML file (required)"),
}
"""Options of ``odin_sim/Scenario-v0``."""


class ScenarioSource(EpisodeSource):
    """Any scenario (``scenario=``, with ``set=`` overrides); each episode draws the seed."""

    env_id = "odin_sim/Scenario-v0"
    options = SCENARIO

    def base_name(self) -> str:
        """The ``scenario`` option.

        Returns
        -------
        str
            A shipped name or a TOML file.

        Raises
        ------
        EnvOptionError
            When the option was not given.
        """
        if self.opt["scenario"] is None:
            raise EnvOptionError(
                f"{self.env_id}: option scenario: expected a shipped scenario name or a TOML "
                "file, got none"
            )
        return self.opt["scenario"]
