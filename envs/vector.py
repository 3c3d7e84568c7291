"""N vehicles stepped in one compiled call: the environments' ``vector_entry_point``.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **options)``
builds an :class:`OdinVectorEnv`: N vehicles, each with its own MuJoCo model and data and its
own episode, whose records are rows of one set of stacked arrays (``envs.kernels.Fleet``).
Each ``step`` writes the N actions and makes one call of ``envs.kernels.fleet_act``, which
runs every vehicle's agent step (the same :func:`envs.kernels.act` as the single environment)
in a numba ``prange`` over numba's threads; MuJoCo's C ``mj_step`` runs there without the
GIL (one vehicle, or one numba thread: the same loop on the calling thread). Sub-environment
i with ``reset(seed=s)`` runs the episode of the single environment with ``reset(seed=s + i)``,
bit for bit (tested).

Autoreset: Gymnasium 1.x's default, ``AutoresetMode.NEXT_STEP`` (``metadata
["autoreset_mode"]``): the step after a sub-environment's episode ended ignores its action,
starts its next episode and returns that episode's first observation, with reward 0 and
terminated = truncated = False. Infos are Gymnasium's vector dicts (each key an array over
the sub-environments, with its ``_key`` mask); ``metrics``, set at the sub-environments
whose episode ended at this step, is the episode's metrics dict batched the same way (a
dict of arrays, nested like the metrics).

Limits: the vehicles share the sensing and allocation slots, so the vector environment runs
ideal sensing with the blind allocator (``pseudo_inverse``) or ``action="thrusts"``; a
scenario with realistic sensing or the fault-tolerant allocator is refused at construction
(:class:`envs.options.EnvOptionError`; use ``vectorization_mode="sync"``, which runs N single
environments).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numba
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from odin_sim.common.mujoco_timers import timers_off
from odin_sim.envs.agent import AGENT_KERNEL, DirectThrustSlot, thrust_wrench, wrench_limits
from odin_sim.envs.env import (
    PaperTrackSource,
    RewardTerms,
    ScenarioSource,
    StationKeepingSource,
    action_space,
    finite,
    observation_space,
)
from odin_sim.envs.kernels import NEEDS_INPUTS, UNSTABLE, fleet_act, fleet_act_serial
from odin_sim.envs.options import EnvOptionError, parse_options
from odin_sim.envs.sources import EpisodeSource
from odin_sim.envs.vehicle import COUNTERS, make_vehicles

_FIRST, _N_TICKS = COUNTERS.index("first"), COUNTERS.index("n_ticks")


class OdinVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` vehicles of one environment id, stepped together (module docstring).

    Parameters
    ----------
    source : type[EpisodeSource]
        What draws each vehicle's episodes.
    num_envs : int
        Vehicles, >= 1.
    **options : Any
        The environment's options, as the single environment's; ideal sensing and the
        ``pseudo_inverse`` allocator (or ``action="thrusts"``) are required.

    Raises
    ------
    EnvOptionError
        For a bad ``num_envs``, option, or a scenario this vector form cannot step.
    """

    metadata: ClassVar[dict] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, source: type[EpisodeSource], num_envs: int = 1, **options: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise EnvOptionError(f"{source.env_id}: num_envs: expected an integer >= 1")
        self.options = parse_options(source.env_id, source.options, options)
        self.source = source(self.options)
        base = self.source.base
        if base.sensing.realistic or (
            self.options["action"] == "wrench" and base.faults.allocator != "pseudo_inverse"
        ):
            raise EnvOptionError(
                f"{source.env_id}: vector_entry_point: expected ideal sensing and the "
                "pseudo_inverse allocator (or action='thrusts'); use vectorization_mode='sync' "
                "for realistic sensing or box_qp"
            )
        self.num_envs = num_envs
        self.control_period_s = 1.0 / base.control_rate_hz
        self.timestep_s = float(base.timestep_s)
        self.vehicles = make_vehicles(base, self.options, num_envs)
        self.fleet = self.vehicles[0].fleet
        self._counters = self.vehicles[0].counters  # (num_envs, 2): first, n_ticks
        first = self.vehicles[0]
        self.limits = np.concatenate(
            [wrench_limits(first.simulator.allocation, first.max_thrust), first.max_thrust]
        )
        self.wrench_max = self.limits[:6].copy()
        self.single_observation_space = observation_space()
        self.single_action_space = action_space(self.options["action"])
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.reward_terms = RewardTerms(self.options, base.region)
        self._generators: list[np.random.Generator] = [
            np.random.default_rng() for _ in range(num_envs)
        ]
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._clipped = np.zeros(num_envs, dtype=np.int64)
        self._started = False

    # -- Gymnasium API ---------------------------------------------------------------------
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start an episode in every vehicle.

        Parameters
        ----------
        seed : int, list of (int or None), or None
            An int seeds vehicle i with seed + i; a list, one per vehicle (None: keep that
            vehicle's generator, but seed it from entropy at the first reset).
        options : dict or None
            Must be empty (options are given to ``gymnasium.make_vec``).

        Returns
        -------
        tuple[numpy.ndarray, dict]
            The observations (num_envs, 18) and the infos (Gymnasium's vector form: each
            key an array, with its ``_key`` mask).
        """
        if options:
            raise ValueError(
                f"{self.source.env_id}: reset options: expected none (options are given to "
                f"gymnasium.make_vec), got {sorted(options)}"
            )
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset: expected {self.num_envs} seeds, got {len(seeds)}")
        infos: dict = {}
        for i, vehicle_seed in enumerate(seeds):
            if vehicle_seed is not None or not self._started:
                self._generators[i] = gym.utils.seeding.np_random(vehicle_seed)[0]
            infos = self._add_info(infos, self._reset_vehicle(i), i)
        self._started = True
        self._autoreset[:] = False
        return self._observations(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One agent step of every vehicle (a vehicle that ended last step resets instead).

        Parameters
        ----------
        actions : Any
            (num_envs, 6 or 8) normalized actions [-], clipped to [−1, 1].

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray, dict]
            Observations (num_envs, 18), rewards [-] (0 for a vehicle that reset),
            terminated, truncated, and the infos (vector form).

        Raises
        ------
        ValueError
            For another shape, or a non-finite action of a stepping vehicle.
        RuntimeError
            On an unexpected kernel status.
        """
        fleet = self.fleet
        stepping = ~self._autoreset
        clipped = self._write_actions(actions, stepping)
        fleet.active[:] = stepping
        parallel = self.num_envs > 1 and numba.get_num_threads() > 1
        with timers_off():
            (fleet_act if parallel else fleet_act_serial)(*self._fleet_arguments())
        fleet.rows[stepping] += 1  # Vehicle.advanced of each stepped vehicle
        statuses = fleet.status
        known = (statuses == 0) | (statuses == NEEDS_INPUTS) | (statuses == UNSTABLE)
        bad = stepping & ~known
        if bad.any():
            raise RuntimeError(
                f"{self.source.env_id}: the agent's kernel returned {statuses[bad][0]}"
            )
        unstable = stepping & (statuses == UNSTABLE)  # the kernel checks MuJoCo's warnings too
        for i in np.flatnonzero(stepping & (statuses == NEEDS_INPUTS)):
            self.vehicles[i].next_inputs()
        measures = fleet.measures
        reward, error, effort = self.reward_terms(measures)
        terminated = stepping & (unstable | self.reward_terms.beyond(measures))
        ticks = self._counters[:, _FIRST] + fleet.rows  # Vehicle.tick of each
        lengths = self._counters[:, _N_TICKS]
        truncated = stepping & ~terminated & (ticks >= lengths)
        rewards = np.where(stepping, reward, 0.0)
        weight, bound = self.options["error_weight"], self.options["max_error_m"]
        rewards -= np.where(terminated, weight * bound * (lengths - ticks), 0.0)
        infos: dict = {}
        step_info = {
            "tick": ticks, "time_s": ticks * self.control_period_s, "action_clipped": clipped,
            "clipped_steps": self._clipped, "error_m": error, "effort": effort,
        }  # fmt: skip
        for key, values in step_info.items():
            infos[key] = np.where(stepping, values, values.dtype.type(0))
            infos[f"_{key}"] = stepping.copy()
        for i in np.flatnonzero(terminated | truncated):
            ended = {"metrics": self.vehicles[i].metrics(), "unstable": bool(unstable[i])}
            infos = self._add_info(infos, ended, i)
        for i in np.flatnonzero(self._autoreset):
            infos = self._add_info(infos, self._reset_vehicle(i), i)
        self._autoreset = terminated | truncated
        return self._observations(), rewards, terminated, truncated, infos

    # -- helpers ---------------------------------------------------------------------------
    def _reset_vehicle(self, i: int) -> dict:
        scenario, overrides = self.source.episode(self._generators[i])
        self.vehicles[i].reset(scenario, self.limits)
        self._clipped[i] = 0
        return {"scenario": scenario.name, "overrides": overrides, "tick": 0, "time_s": 0.0}

    def _fleet_arguments(self) -> tuple:
        first = self.vehicles[0]
        prepared = first.prepared
        noise = tuple(first.sensing.noise)
        allocation = first.allocation
        if isinstance(allocation, DirectThrustSlot):
            allocation = allocation._replace(controller_parameters=self.fleet.parameters[0])
        records, out = first.stacked
        return (
            AGENT_KERNEL, self.fleet, records, out, prepared.sensing_parameters,
            prepared.sensing_state, noise, prepared.thrusters, allocation,
            first.plant, prepared.steps_per_tick, prepared.grid.dt_s, self.limits,
            self.fleet.status,
        )  # fmt: skip

    def _write_actions(self, actions: Any, stepping: np.ndarray) -> np.ndarray:
        a = np.asarray(actions, dtype=float)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"{self.source.env_id}: actions: expected shape {self.action_space.shape}, got "
                f"{np.shape(actions)}"
            )
        if not np.isfinite(a).all() and not np.isfinite(a[stepping]).all():
            raise ValueError(f"{self.source.env_id}: actions: expected finite numbers")
        clipped_actions = np.clip(a, -1.0, 1.0)
        clipped = (clipped_actions != a).any(axis=1) & stepping
        self._clipped += clipped
        parameters = self.fleet.parameters
        if self.options["action"] == "wrench":
            wrench = parameters[:, :6]
            np.multiply(clipped_actions, self.wrench_max, out=wrench, where=stepping[:, None])
        else:
            rows = np.flatnonzero(stepping)
            thrusts = clipped_actions[rows] * self.vehicles[0].max_thrust
            parameters[rows, 6:] = thrusts
            parameters[rows, :6] = thrust_wrench(self.vehicles[0].configuration, thrusts)
        return clipped

    def _observations(self) -> np.ndarray:
        space = self.single_observation_space
        return np.clip(finite(self.fleet.observation), space.low, space.high)


class StationKeepingVectorEnv(OdinVectorEnv):
    """``odin_sim/StationKeeping-v0``, N vehicles (options as the single environment's).

    Parameters
    ----------
    num_envs : int
        Vehicles, >= 1.
    **options : Any
        ``StationKeepingEnv``'s options.
    """

    def __init__(self, num_envs: int = 1, **options: Any) -> None:
        super().__init__(StationKeepingSource, num_envs, **options)


class PaperTrackVectorEnv(OdinVectorEnv):
    """``odin_sim/PaperTrack-v0``, N vehicles.

    Parameters
    ----------
    num_envs : int
        Vehicles, >= 1.
    **options : Any
        ``PaperTrackEnv``'s options.
    """

    def __init__(self, num_envs: int = 1, **options: Any) -> None:
        super().__init__(PaperTrackSource, num_envs, **options)


class ScenarioVectorEnv(OdinVectorEnv):
    """``odin_sim/Scenario-v0``, N vehicles.

    Parameters
    ----------
    num_envs : int
        Vehicles, >= 1.
    **options : Any
        ``ScenarioEnv``'s options.
    """

    def __init__(self, num_envs: int = 1, **options: Any) -> None:
        super().__init__(ScenarioSource, num_envs, **options)
