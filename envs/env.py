"""The single-vehicle Gymnasium environment shared by the three ids (``envs.__init__``).

Spaces
------
Observation: ``Box(float64, (18,))`` — what the controllers are given, and the target:

====== ========================================== ================ =====================
index  quantity                                   unit             bounds
====== ========================================== ================ =====================
0-2    measured position p (W, z up)              m                (−inf, inf)
3-5    measured roll φ, pitch θ, yaw ψ (ZYX)      rad              [−π, π], [−π/2, π/2],
                                                                   [−π, π]
6-8    measured linear velocity (body)            m/s              (−inf, inf)
9-11   measured angular velocity (body)           rad/s            (−inf, inf)
12-14  error to p_d in the body frame Rᵀ(p_d − p) m                (−inf, inf)
15-17  desired velocity v_d (W)                   m/s              (−inf, inf)
====== ========================================== ================ =====================

"Measured" is what the scenario's sensing gives the controllers (ideal: the true state, ν
relative to the water if ``velocity_feedback = "water"``; realistic: the sensors and the
estimator). Angles outside their bounds (an estimate) are clipped to the box.

Action: ``Box(float32, [−1, 1]^6)`` (``action="wrench"``): the body wrench
τ_i = a_i · τ_max,i [N, N m] (``envs.agent.wrench_limits``: the largest pure wrench per axis
the blind allocation realizes unscaled), then the scenario's allocation. ``action="thrusts"``:
``Box(float32, [−1, 1]^8)``, thrust u_k = a_k · u_max,k [N] to the thrusters directly. An
action outside the box is clipped to it, counted in ``info["clipped_steps"]``
(``info["action_clipped"]`` for the step); a non-finite action raises ``ValueError``.

Reward, per agent step, from the true state after the step:
r = −``error_weight`` · e − ``effort_weight`` · E, with e [m] the distance beyond the region
(``reward_error="region"``, 0 inside) or to p_d (``"point"``), and E [-] the wrench effort
Σ_i (τ_i/τ_max,i)² / 6 (``reward_effort="wrench"``) or the thrust effort Σ_k (u_k/u_max,k)² / 8
of the realized thrusts (``"power"``: the quadratic power model of ``runs.metrics``).

Termination: the true distance to p_d beyond ``max_error_m``, or MuJoCo's state not finite or
flagged unstable; the step's reward then also takes −``error_weight`` · ``max_error_m`` for
each step left (ending early never pays). Truncation: at the episode's duration.

Info: every step ``tick``, ``time_s`` [s], ``action_clipped``, ``clipped_steps``,
``error_m`` (e), ``effort`` (E); at reset the episode's ``overrides`` (the scenario overrides
that rerun it with ``odin-sim run``) and ``scenario``; at the episode's end ``metrics``, the
dict ``odin-sim run`` writes per controller in metrics.json (``runs.metrics.stream``) over the
ticks run, and ``unstable``.

Timing: ``control_period_s`` [s] (the agent period, default 0.05) and ``timestep_s`` [s]
(physics, the scenario's: 1 ms).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from odin_sim.common.mujoco_timers import timers_off
from odin_sim.control.regions import SphereRegion
from odin_sim.envs.agent import thrust_wrench, wrench_limits
from odin_sim.envs.kernels import (
    NEEDS_INPUTS,
    OBSERVATION_SIZE,
    UNSTABLE,
    UNSTABLE_WARNINGS,
    act,
)
from odin_sim.envs.options import parse_options
from odin_sim.envs.sources import (
    EpisodeSource,
    PaperTrackSource,
    ScenarioSource,
    StationKeepingSource,
)
from odin_sim.envs.vehicle import make_vehicles


def finite(values: np.ndarray) -> np.ndarray:
    """``values`` with NaN as 0 (an unstable step's observation), as a new array.

    Parameters
    ----------
    values : numpy.ndarray
        An observation (any shape; units as the module docstring's table).

    Returns
    -------
    numpy.ndarray
        A copy with every NaN replaced by 0 (±inf kept).
    """
    return np.where(np.isnan(values), 0.0, values)


def observation_space() -> gym.spaces.Box:
    """The observation box (module docstring).

    Returns
    -------
    gymnasium.spaces.Box
        float64, shape (18,): unbounded but for the angles, φ, ψ in [−π, π] and θ in
        [−π/2, π/2] [rad].
    """
    high = np.full(OBSERVATION_SIZE, np.inf)
    high[3:6] = (math.pi, math.pi / 2, math.pi)
    return gym.spaces.Box(-high, high, dtype=np.float64)


def action_space(action: str) -> gym.spaces.Box:
    """[−1, 1]^6 (wrench) or [−1, 1]^8 (thrusts), float32.

    Parameters
    ----------
    action : str
        The ``action`` option: ``"wrench"``, else thrusts.

    Returns
    -------
    gymnasium.spaces.Box
        The normalized action box [-].
    """
    return gym.spaces.Box(-1.0, 1.0, (6 if action == "wrench" else 8,), dtype=np.float32)


class RewardTerms:
    """The reward's pieces, for a batch of vehicles (rows, the vector env) or one (the single
    env, in Python floats: numpy's per-call cost was most of a step's). Both compute |Δp| as
    √(Δx² + Δy² + Δz²) in that order, and a sphere's excess as max(|Δp| − r, 0), so they agree
    bit for bit; other regions use their own ``distance``.

    Parameters
    ----------
    options : dict
        The parsed options: ``reward_error``, ``reward_effort``, ``error_weight`` [1/m],
        ``effort_weight`` [-], ``max_error_m`` [m].
    region : Any
        The scenario's region (a ``control.regions`` region); used with
        ``reward_error="region"``.
    """

    def __init__(self, options: dict, region: Any) -> None:
        self.region = region if options["reward_error"] == "region" else None
        self.sphere_m = region.radius_m if isinstance(self.region, SphereRegion) else None
        self.effort_column = 3 if options["reward_effort"] == "wrench" else 4
        self.error_weight = options["error_weight"]
        self.effort_weight = options["effort_weight"]
        self.max_error_m = options["max_error_m"]

    def __call__(self, measures: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(reward, e [m], E [-]) of each row of ``measures`` (``envs.kernels.MEASURE_SIZE``)."""
        dx, dy, dz = measures[:, 0], measures[:, 1], measures[:, 2]
        distance = np.sqrt(dx * dx + dy * dy + dz * dz)
        if self.region is None:
            error = distance
        elif self.sphere_m is not None:
            error = np.maximum(distance - self.sphere_m, 0.0)
        else:
            error = np.maximum(np.asarray(self.region.distance(measures[:, :3]), float), 0.0)
        effort = measures[:, self.effort_column]
        return -self.error_weight * error - self.effort_weight * effort, error, effort

    def one(self, measures: np.ndarray) -> tuple[float, float, float, bool]:
        """(reward, e [m], E [-], beyond ``max_error_m``) of one vehicle's ``measures``.

        Parameters
        ----------
        measures : numpy.ndarray
            One vehicle's measures (``envs.kernels.MEASURE_SIZE``): the true p − p_d [m] in
            W, then the wrench and thrust efforts [-].

        Returns
        -------
        tuple[float, float, float, bool]
            The reward [-], e [m], E [-], and whether the true distance to p_d exceeds
            ``max_error_m`` (or is not finite).
        """
        dx, dy, dz = float(measures[0]), float(measures[1]), float(measures[2])
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        if self.region is None:
            error = distance
        elif self.sphere_m is not None:
            error = max(distance - self.sphere_m, 0.0)
        else:
            error = max(float(self.region.distance(np.array([dx, dy, dz]))), 0.0)
        effort = float(measures[self.effort_column])
        reward = -self.error_weight * error - self.effort_weight * effort
        return reward, error, effort, not distance <= self.max_error_m

    def beyond(self, measures: np.ndarray) -> np.ndarray:
        """Rows whose true distance to p_d exceeds ``max_error_m`` (or is not finite).

        Parameters
        ----------
        measures : numpy.ndarray
            (n, ``MEASURE_SIZE``) measures, the true p − p_d [m] in columns 0-2.

        Returns
        -------
        numpy.ndarray
            (n,) bool.
        """
        dx, dy, dz = measures[:, 0], measures[:, 1], measures[:, 2]
        return ~(np.sqrt(dx * dx + dy * dy + dz * dz) <= self.max_error_m)


class OdinEnv(gym.Env):
    """ODIN in the project's closed loop with the agent as its controller (module docstring).

    Built by ``gymnasium.make(id, **options)`` from an :class:`envs.sources.EpisodeSource`
    subclass (``envs.__init__``); the options are checked at construction.

    Parameters
    ----------
    source : type[EpisodeSource]
        What draws the episodes (its ``env_id`` and option table).
    **options : Any
        The environment's options (``source.options``); an unknown one or a bad value is
        an ``EnvOptionError`` (a ``ValueError``).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, source: type[EpisodeSource], **options: Any) -> None:
        self.options = parse_options(source.env_id, source.options, options)
        self.source = source(self.options)
        base = self.source.base
        self.control_period_s = 1.0 / base.control_rate_hz
        self.timestep_s = float(base.timestep_s)
        self.vehicle = make_vehicles(base, self.options, 1)[0]
        self.observation_space = observation_space()
        self.action_space = action_space(self.options["action"])
        self.limits = np.concatenate(
            [wrench_limits(self.vehicle.simulator.allocation, self.vehicle.max_thrust),
             self.vehicle.max_thrust]
        )  # fmt: skip
        self.wrench_max = self.limits[:6].copy()
        self.reward_terms = RewardTerms(self.options, base.region)
        self._warnings = self.vehicle.simulator.data.warning.number
        self._clipped = 0
        self._done = True

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start an episode: draw its scenario, reset the vehicle to it.

        Parameters
        ----------
        seed : int or None
            Seeds the environment's generator (Gymnasium's rule); the same seed gives the
            same episode, bit for bit.
        options : dict or None
            Must be empty: options are given to ``gymnasium.make`` (else ``ValueError``).

        Returns
        -------
        tuple[numpy.ndarray, dict]
            The first observation (18,) (module docstring: m, rad, m/s, rad/s) and the info:
            ``scenario``, ``overrides``, ``tick`` 0, ``time_s`` 0.0 [s].
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(
                f"{self.source.env_id}: reset options: expected none (options are given to "
                f"gymnasium.make), got {sorted(options)}"
            )
        scenario, overrides = self.source.episode(self.np_random)
        self.vehicle.reset(scenario, self.limits)
        self._clipped = 0
        self._done = False
        info = {"scenario": scenario.name, "overrides": overrides, "tick": 0, "time_s": 0.0}
        return self._observation(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One agent step: the action held over one control period [s], then the reward.

        Parameters
        ----------
        action : Any
            An array-like of the action box's shape, normalized [-] (clipped to [−1, 1]; a
            non-finite entry or another shape is a ``ValueError``).

        Returns
        -------
        tuple[numpy.ndarray, float, bool, bool, dict]
            Observation (18,), reward [-], terminated, truncated, info (module docstring;
            ``metrics`` and ``unstable`` at the episode's end).

        Raises
        ------
        RuntimeError
            After the episode ended (call ``reset()``), or on an unexpected kernel status.
        """
        if self._done:
            raise RuntimeError(f"{self.source.env_id}: step() after the episode ended; reset()")
        clipped = self._write_action(action)
        vehicle = self.vehicle
        with timers_off():
            status = act(*vehicle.act_arguments())
        vehicle.advanced()
        unstable = status == UNSTABLE or self._flagged()
        if status not in (0, NEEDS_INPUTS, UNSTABLE):
            raise RuntimeError(f"{self.source.env_id}: the agent's kernel returned {status}")
        if status == NEEDS_INPUTS:
            vehicle.next_inputs()
        reward, error, effort, beyond = self.reward_terms.one(vehicle.io.measures)
        terminated = unstable or beyond
        tick, n_ticks = vehicle.tick, vehicle.n_ticks
        truncated = not terminated and tick >= n_ticks
        if terminated:
            left = n_ticks - tick
            reward -= self.options["error_weight"] * self.options["max_error_m"] * left
        info = {
            "tick": tick, "time_s": tick * self.control_period_s,
            "action_clipped": clipped, "clipped_steps": self._clipped,
            "error_m": error, "effort": effort,
        }  # fmt: skip
        if terminated or truncated:
            self._done = True
            info["metrics"] = vehicle.metrics()
            info["unstable"] = unstable
        return self._observation(unstable), reward, terminated, truncated, info

    # -- helpers ---------------------------------------------------------------------------
    def _write_action(self, action: Any) -> bool:
        """The scaled, clipped action into the agent's parameter vector; whether it was
        clipped."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"{self.source.env_id}: action: expected shape {self.action_space.shape}, got "
                f"{np.shape(action)}"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{self.source.env_id}: action: expected finite numbers, got {a}")
        clipped_action = np.clip(a, -1.0, 1.0)
        clipped = bool(np.any(clipped_action != a))
        self._clipped += clipped
        parameters = self.vehicle.parameters
        if self.options["action"] == "wrench":
            parameters[:6] = clipped_action * self.wrench_max
        else:
            thrusts = clipped_action * self.vehicle.max_thrust
            parameters[6:] = thrusts
            parameters[:6] = thrust_wrench(self.vehicle.configuration, thrusts[None, :])[0]
        return clipped

    def _flagged(self) -> bool:
        """Whether MuJoCo flagged a NaN/Inf/huge state or control (it then resets and carries
        on, ``runs.loop.driver._check_stable``)."""
        counts = self._warnings  # MuJoCo's counts, a view of mjWarningStat.number
        return any(counts[k] > 0 for k in UNSTABLE_WARNINGS)

    def _observation(self, unstable: bool = False) -> np.ndarray:
        """The observation clipped to the box (NaN, after an unstable step only, as 0)."""
        observation = self.vehicle.io.observation
        if unstable:
            observation = finite(observation)
        space = self.observation_space
        return np.clip(observation, space.low, space.high)


class StationKeepingEnv(OdinEnv):
    """``odin_sim/StationKeeping-v0``: hold a point in a current drawn per episode.

    API (stable: a learned policy is trained on it). Observation ``Box(float64, (18,))``,
    action ``Box(float32, [−1, 1]^6)`` (normalized body wrench; ``action="thrusts"``: eight),
    reward, termination, truncation and info as in the module docstring; 60 s episodes of
    1200 agent steps at the default 0.05 s period. Each episode (``reset(seed=...)``
    reproduces it bit for bit) draws, from the environment's generator, a start within
    ``initial_offset_m`` of ``position_m``, a current of speed uniform in
    [0, ``max_current_mps``] and direction uniform on the sphere (``current_direction=
    "horizontal"``: in the horizontal plane), with Gauss–Markov gusts of ``gust_std_mps``, and a
    seed; the scenario is ``runs/scenarios/station-keeping.toml`` (water-relative velocity
    feedback, 50 N thrusters, the paper's 0.2 m sphere as the region) with those overrides.

    Options (``gymnasium.make(SK, **options)``; name (default): meaning [unit]):

    control_period_s (0.05) [s], timestep_s (None: 1 ms) [s], duration_s (60) [s],
    action ("wrench" | "thrusts"), reward_error ("region" | "point"), reward_effort ("wrench" |
    "power"), error_weight (1.0) [1/m], effort_weight (0.1) [-], max_error_m (2.0) [m],
    sensing (None | "ideal" | "realistic"), set (() scenario overrides, e.g. faults),
    position_m ((0, 0, −1)) [m], initial_offset_m (0.25) [m], max_current_mps (0.1) [m/s],
    current_direction ("sphere"), gust_std_mps (0.0) [m/s], gust_correlation_time_s (5.0) [s].

    Parameters
    ----------
    **options : Any
        The options below (``gymnasium.make(id, **options)``); an unknown one or a value its
        check refuses is an ``envs.options.EnvOptionError`` (a ``ValueError``).
    """

    def __init__(self, **options: Any) -> None:
        super().__init__(StationKeepingSource, **options)


class PaperTrackEnv(OdinEnv):
    """``odin_sim/PaperTrack-v0`` (``envs.sources.PaperTrackSource``).

    Parameters
    ----------
    **options : Any
        The common options and ``case`` (``"a"`` constant current, ``"b"`` sine plus noise);
        a bad one is an ``EnvOptionError``.
    """

    def __init__(self, **options: Any) -> None:
        super().__init__(PaperTrackSource, **options)


class ScenarioEnv(OdinEnv):
    """``odin_sim/Scenario-v0`` (``envs.sources.ScenarioSource``).

    Parameters
    ----------
    **options : Any
        The common options and ``scenario`` (a shipped name or a TOML file, required); a bad
        one is an ``EnvOptionError``.
    """

    def __init__(self, **options: Any) -> None:
        super().__init__(ScenarioSource, **options)
