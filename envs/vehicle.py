"""One vehicle's episode, on the Python side: its simulator, the loop's inputs chunk by chunk,
the records the compiled agent step works on, and the episode's signals and metrics.

The single environment drives one :class:`Vehicle` through :func:`envs.kernels.act`; the
vector environment keeps the same per-vehicle bookkeeping and steps the records of all of them
in one compiled call (``envs.vector``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from odin_sim.envs.agent import AGENT, AGENT_PARAMETERS, DirectThrustSlot
from odin_sim.envs.kernels import MEASURE_SIZE, OBSERVATION_SIZE, AgentIO
from odin_sim.hydro.sensing.stage import NoiseStream
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import (
    ControllerSlot,
    LoopOutputs,
    MuJoCoState,
    Plant,
    PreparedRun,
    RealisticSensing,
    Schedule,
    SensingSlot,
    allocate_outputs,
    allocate_scratch,
    chunk_signals,
    make_simulator,
    prepare,
    sensing_config,
)
from odin_sim.runs.metrics.stream import merged_results, metric_accumulators
from odin_sim.runs.signals import RunSignals, SignalCollector, TimeGrid

CHUNK_TICKS = 1200
"""Ticks of loop inputs made at a time (60 s at the default 20 Hz agent rate); the episode's
signals are kept whole (≈ 0.65 kB per tick) for its metrics."""

AGENT_REGION = dataclasses.replace(AGENT, tracks_region=True)
"""The agent, its metrics measuring the error beyond the region (``reward_error="region"``)."""


def _copied(chunk: RunSignals) -> RunSignals:
    """A chunk's signals with their own arrays (the loop's buffers are reused)."""
    values = {}
    for field in dataclasses.fields(chunk):
        value = getattr(chunk, field.name)
        values[field.name] = value.copy() if isinstance(value, np.ndarray) else value
    return RunSignals(**values)


class Vehicle:
    """One vehicle: a simulator built once, and the current episode's state."""

    def __init__(self, scenario: Scenario, action: str, tracks_region: bool) -> None:
        self.simulator = make_simulator(scenario)
        self.action = action
        self.controller = AGENT_REGION if tracks_region else AGENT
        vehicle = self.simulator.vehicle
        self.max_thrust = np.asarray(vehicle.max_thrust, dtype=float)
        self.configuration = np.ascontiguousarray(vehicle.configuration_matrix, dtype=float)
        data = self.simulator.data
        self.mj = MuJoCoState(
            int(self.simulator.model._address), int(data._address), data.qpos, data.qvel,
            data.qfrc_applied, data.ctrl, data.act,
        )  # fmt: skip
        self.plant = Plant(vehicle.configuration_matrix, self.simulator.coefficients)
        self.io: AgentIO | None = None
        self.scenario: Scenario | None = None

    # -- episode ---------------------------------------------------------------------------
    def reset(self, scenario: Scenario, limits: np.ndarray) -> None:
        """Start an episode of ``scenario`` at its initial pose; observe tick 0."""
        simulator = self.simulator
        simulator.current = scenario.current
        simulator.reset(np.asarray(scenario.initial_eta, dtype=float))
        self.scenario = scenario
        self.prepared: PreparedRun = prepare(scenario, self.controller, simulator)
        self.parameters = np.zeros(AGENT_PARAMETERS)
        self.slot = ControllerSlot(self.parameters, self.prepared.slot.state)
        self.allocation = (
            DirectThrustSlot(self.configuration, self.max_thrust, self.parameters)
            if self.action == "thrusts"
            else self.prepared.allocation
        )
        self.n_ticks = self.prepared.grid.n_samples
        self.io = AgentIO(limits, np.zeros(OBSERVATION_SIZE), np.zeros(MEASURE_SIZE))
        self.scratch = allocate_scratch()
        self.out = allocate_outputs(min(CHUNK_TICKS, self.n_ticks))
        self.chunks: list[RunSignals] = []
        self.first = 0  # the run's tick of the chunk's row 0
        self.row = 0  # the chunk's row of the tick the agent acts on next
        self.schedule, self.sensing = self.prepared.inputs(0, min(CHUNK_TICKS, self.n_ticks))
        self.observe()

    @property
    def tick(self) -> int:
        """The run's tick the agent acts on next (= agent steps taken)."""
        return self.first + self.row

    def observe(self) -> None:
        """Tick ``row``'s record and observation (:func:`envs.kernels.observe`)."""
        from odin_sim.envs.kernels import observe

        observe(self.sensing, self.mj, self.schedule, self.row, self.scratch, self.io)

    def act_arguments(self) -> tuple:
        """The arguments of :func:`envs.kernels.act` for the next tick."""
        return (
            self.prepared.controller.kernel, self.slot, self.sensing, self.prepared.thrusters,
            self.allocation, self.mj, self.plant, self.schedule, self.row, self.scratch,
            self.out, self.io,
        )  # fmt: skip

    def next_inputs(self) -> None:
        """After the chunk's last row: keep its signals, fetch the next chunk (or, after the
        episode's last tick, the one tick past it that the final observation needs), observe."""
        count = self.schedule.time_s.shape[0]
        self.keep_rows(count)
        self.first += count
        self.row = 0
        if self.first < self.n_ticks:
            self.schedule, self.sensing = self.prepared.inputs(
                self.first, min(CHUNK_TICKS, self.n_ticks - self.first)
            )
        else:
            self.schedule, self.sensing = self.final_inputs()
        self.observe()

    def keep_rows(self, count: int) -> None:
        """Keep a copy of the chunk's first ``count`` rows as signals."""
        s = self.schedule
        rows = slice(0, count)
        schedule = s._replace(
            time_s=s.time_s[rows], p_d=s.p_d[rows], v_d=s.v_d[rows], a_d=s.a_d[rows]
        )
        chunk = chunk_signals(self.scenario, self.prepared, schedule, self.out, self.first, count)  # type: ignore[arg-type]
        self.chunks.append(_copied(chunk))

    def final_inputs(self) -> tuple[Schedule, SensingSlot]:
        """The inputs of tick n (one past the run's grid): what the final observation is made
        from. Realistic sensing draws its noise from a stream of n + 1 ticks (the run's stream
        has no row for tick n); the run's own rows 0 … n − 1 are unchanged."""
        prepared = self.prepared
        schedule, sensing = dataclasses.replace(prepared, noise=None).inputs(self.n_ticks, 1)
        if prepared.noise is None:
            return schedule, sensing
        scenario = self.scenario
        stream = NoiseStream(
            sensing_config(scenario), scenario.seed, self.n_ticks + 1, scenario.control_rate_hz
        )  # type: ignore[union-attr]
        for first in range(0, self.n_ticks, CHUNK_TICKS):
            stream.chunk(first, min(CHUNK_TICKS, self.n_ticks - first))
        noise = stream.chunk(self.n_ticks, 1)
        return schedule, RealisticSensing(
            prepared.sensing_parameters, prepared.sensing_state, noise
        )

    def metrics(self) -> dict:
        """The episode's metrics (``runs.metrics.stream``, as ``odin-sim run``'s metrics.json)
        over the ticks acted on so far; the rows of a chunk cut short are kept first."""
        done = self.tick
        if self.row > 0 and self.first < self.n_ticks:
            self.keep_rows(self.row)
            self.first += self.row
            self.row = 0
        if done < 2:
            return {}
        scenario = self.scenario
        grid = TimeGrid(done, self.prepared.grid.dt_s)
        if done != self.n_ticks:
            scenario = dataclasses.replace(scenario, duration_s=done * grid.dt_s)
        collector = SignalCollector(grid)
        for chunk in self.chunks:
            collector.update(chunk)
        accumulators = metric_accumulators(scenario, grid)  # type: ignore[arg-type]
        signals = collector.signals()
        for accumulator in accumulators:
            accumulator.update(signals)
        return merged_results(accumulators)

    @property
    def outputs(self) -> LoopOutputs:
        return self.out
