"""One vehicle's episode, on the Python side: its simulator, the loop's inputs chunk by chunk,
the records the compiled agent step works on, and the episode's signals and metrics.

The single environment drives one :class:`Vehicle` through :func:`envs.kernels.act`; the
vector environment keeps the same per-vehicle bookkeeping and steps the records of all of them
in one compiled call (``envs.vector``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from odin_sim.envs.agent import AGENT, AGENT_KERNEL, AGENT_PARAMETERS, DirectThrustSlot
from odin_sim.envs.kernels import (
    LOOP,
    MEASURE_SIZE,
    MJ_ARRAYS,
    OBSERVATION_SIZE,
    AgentIO,
    Fleet,
    observe,
    rows_of,
)
from odin_sim.hydro.sensing.stage import NoiseStream
from odin_sim.hydro.stepping import mujoco_state
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.driver import chunk_signals
from odin_sim.runs.loop.records import (
    ControllerSlot,
    LoopOutputs,
    Plant,
    RealisticSensing,
    Schedule,
    allocate_outputs,
)
from odin_sim.runs.loop.run import PreparedRun, make_simulator, prepare, time_grid
from odin_sim.runs.metrics.stream import merged_results, metric_accumulators
from odin_sim.runs.signals import RunSignals, SignalCollector, TimeGrid

CHUNK_TICKS = 1200
"""Ticks of loop inputs made at a time (60 s at the default 20 Hz agent rate); the episode's
signals are kept whole (≈ 0.65 kB per tick) for its metrics."""

AGENT_REGION = dataclasses.replace(AGENT, tracks_region=True)
"""The agent, its metrics measuring the error beyond the region (``reward_error="region"``)."""


class FleetCounter:
    """An int of each vehicle kept in a fleet-wide int64 array (the vehicle holds a view of
    its row), so that the vector environment reads and advances every vehicle's at once.

    Parameters
    ----------
    view : str
        The vehicle's attribute holding the view of its row.
    position : int
        The counter's place in that view.
    """

    def __init__(self, view: str, position: int) -> None:
        self.view = view
        self.position = position

    def __get__(self, vehicle: Vehicle | None, owner: type) -> int:
        if vehicle is None:
            return self  # type: ignore[return-value]
        return int(getattr(vehicle, self.view)[self.position])

    def __set__(self, vehicle: Vehicle, value: int) -> None:
        getattr(vehicle, self.view)[self.position] = value


COUNTERS = ("first", "n_ticks")
"""The columns of the fleet's (n, 2) int64 ``counters`` (:class:`Vehicle`): each vehicle's
run tick of its chunk's row 0, and its episode's ticks."""


def _copied(chunk: RunSignals) -> RunSignals:
    """A chunk's signals with their own arrays (the loop's buffers are reused)."""
    values = {}
    for field in dataclasses.fields(chunk):
        value = getattr(chunk, field.name)
        values[field.name] = value.copy() if isinstance(value, np.ndarray) else value
    return RunSignals(**values)


def allocate_fleet(n: int, chunk_ticks: int, steps_per_tick: int, sizes: tuple[int, ...]) -> Fleet:
    """Zeroed arrays of ``n`` vehicles (``envs.kernels.Fleet``) for chunks of ``chunk_ticks``
    ticks of ``steps_per_tick`` physics steps.

    Parameters
    ----------
    n : int
        Vehicles.
    chunk_ticks : int
        Ticks per chunk of inputs.
    steps_per_tick : int
        Physics steps per control tick.
    sizes : tuple[int, ...]
        The lengths of ``envs.kernels.MJ_ARRAYS``.

    Returns
    -------
    Fleet
        Zeroed arrays (the MuJoCo addresses are written by each :class:`Vehicle`).
    """
    c, steps = chunk_ticks, chunk_ticks * steps_per_tick
    z = np.zeros
    return Fleet(
        mujoco=z((n, 3 + len(MJ_ARRAYS)), dtype=np.int64),
        sizes=np.array(sizes, dtype=np.int64),
        parameters=z((n, AGENT_PARAMETERS)), controller_state=z((n, 0)),
        time_s=z((n, c)), p_d=z((n, c, 3)), v_d=z((n, c, 3)), a_d=z((n, c, 3)),
        current_velocity=z((n, steps, 3)), current_acceleration=z((n, steps, 3)),
        rows=z(n, dtype=np.int64), lengths=z(n, dtype=np.int64),
        observation=z((n, OBSERVATION_SIZE)), measures=z((n, MEASURE_SIZE)),
        status=z(n, dtype=np.int64), active=z(n, dtype=np.bool_),
    )  # fmt: skip


def allocate_stacked(n: int, chunk_ticks: int) -> tuple[tuple[np.ndarray, ...], LoopOutputs]:
    """The loop's records (``runs.loop.driver.Loop.allocate_records``) and a chunk's signal
    rows (``LoopOutputs``) for ``n`` vehicles, each array stacked along a first axis of n.

    Parameters
    ----------
    n : int
        Vehicles.
    chunk_ticks : int
        Rows [ticks] of the signal buffers.

    Returns
    -------
    tuple[tuple[np.ndarray, ...], LoopOutputs]
        Zeroed (n, *shape) records in the loop's order, and zeroed (n, chunk_ticks, k)
        outputs.
    """
    records = tuple(np.zeros((n, *shape)) for shape, _ in LOOP.records.values())
    rows = allocate_outputs(chunk_ticks)
    out = LoopOutputs(*(np.zeros((n, *array.shape)) for array in rows))
    return records, out


class Vehicle:
    """Vehicle ``index`` of ``fleet``: a simulator built once, the current episode's state,
    and its records, which are views of row ``index`` of the fleet's stacked arrays (so that
    the single-vehicle kernels and the fleet kernel work on the same memory).

    Parameters
    ----------
    index : int
        The vehicle's row in the fleet's arrays.
    fleet : Fleet
        The fleet's arrays (:func:`allocate_fleet`).
    stacked : tuple
        The fleet's loop records and signal rows (:func:`allocate_stacked`).
    scenario : Scenario
        A scenario like the episodes' (its rates and duration).
    action : str
        The environment's action mode, ``"wrench"`` or ``"thrusts"``.
    tracks_region : bool
        The metrics measure the error beyond the region (``reward_error="region"``).
    counters : np.ndarray
        The fleet's (n, 2) int64 :data:`COUNTERS`; the vehicle's are its row ``index``.

    Attributes
    ----------
    row : int
        The chunk's row of the tick the agent acts on next (``fleet.rows[index]``, which the
        compiled step reads).
    first : int
        The run's tick of the chunk's row 0.
    n_ticks : int
        The episode's ticks.
    """

    row = FleetCounter("_row", 0)
    first = FleetCounter("_counters", COUNTERS.index("first"))
    n_ticks = FleetCounter("_counters", COUNTERS.index("n_ticks"))

    def __init__(
        self,
        index: int,
        fleet: Fleet,
        stacked: tuple[tuple[np.ndarray, ...], LoopOutputs],
        scenario: Scenario,
        action: str,
        tracks_region: bool,
        counters: np.ndarray,
    ) -> None:
        self.index = index
        self.fleet = fleet
        self.counters = counters
        self._row = fleet.rows[index : index + 1]
        self._counters = counters[index]
        self.stacked = stacked
        self.simulator = make_simulator(scenario)
        self.action = action
        self.controller = AGENT_REGION if tracks_region else AGENT
        vehicle = self.simulator.vehicle
        self.max_thrust = np.asarray(vehicle.max_thrust, dtype=float)
        self.configuration = np.ascontiguousarray(vehicle.configuration_matrix, dtype=float)
        data = self.simulator.data
        self.mj = mujoco_state(self.simulator.model, data)
        fleet.mujoco[index, :2] = self.mj[:2]
        for k, name in enumerate(MJ_ARRAYS):
            array = getattr(data, name)
            assert array.flags.c_contiguous and array.dtype == np.float64
            assert array.shape[0] == fleet.sizes[k], name
            fleet.mujoco[index, 2 + k] = array.ctypes.data
        warnings = data.warning.number
        assert warnings.dtype == np.int32 and warnings.strides == (8,) and warnings.size == 7
        fleet.mujoco[index, 2 + len(MJ_ARRAYS)] = warnings.ctypes.data
        self.plant = Plant(vehicle.configuration_matrix, self.simulator.coefficients)
        self.parameters = fleet.parameters[index]
        self.records: tuple[np.ndarray, ...] = rows_of(stacked[0], index)
        self.out: LoopOutputs = rows_of(stacked[1], index)
        self.io: AgentIO | None = None
        self.scenario: Scenario | None = None

    # -- episode ---------------------------------------------------------------------------
    def reset(self, scenario: Scenario, limits: np.ndarray) -> None:
        """Start an episode of ``scenario`` at its initial pose; observe tick 0.

        Parameters
        ----------
        scenario : Scenario
            The episode's scenario (the environment's source draws it).
        limits : np.ndarray
            (14,) τ_max [N, N m] and u_max [N] (``envs.kernels.AgentIO``).

        Returns
        -------
        None
        """
        simulator = self.simulator
        simulator.current = scenario.current
        simulator.reset(np.asarray(scenario.initial_eta, dtype=float))
        self.scenario = scenario
        self.prepared: PreparedRun = prepare(scenario, self.controller, simulator)
        if (
            self.prepared.steps_per_tick * self.fleet.time_s.shape[1]
            != (self.fleet.current_velocity.shape[1])
        ):
            raise ValueError("Vehicle.reset: the episode's physics steps per tick changed")
        self.parameters[:] = 0.0
        self.slot = ControllerSlot(self.parameters, self.fleet.controller_state[self.index])
        self.allocation = (
            DirectThrustSlot(self.configuration, self.max_thrust, self.parameters)
            if self.action == "thrusts"
            else self.prepared.allocation
        )
        self.n_ticks = self.prepared.grid.n_samples
        fleet, i = self.fleet, self.index
        self.io = AgentIO(limits, fleet.observation[i], fleet.measures[i])
        for array in self.records:
            array[...] = 0.0
        self.chunks: list[RunSignals] = []
        self.first = 0
        self.row = 0
        self.place(*self.prepared.chunk_inputs(0, min(self.chunk_ticks, self.n_ticks)))
        self.observe()

    @property
    def chunk_ticks(self) -> int:
        """Ticks per chunk of inputs (the fleet's rows)."""
        return self.fleet.time_s.shape[1]

    def place(self, schedule: Schedule, slots: tuple) -> None:
        """Copy a chunk's inputs into the fleet's rows; ``schedule`` becomes views of them, and
        the chunk's slots the loop's with the agent's controller and allocation slots.

        Parameters
        ----------
        schedule : Schedule
            The chunk's timing and inputs (``PreparedRun.chunk_inputs``).
        slots : tuple
            The chunk's slots, in the loop's order (``runs.loop.driver.Loop.slot_names``).

        Returns
        -------
        None
        """
        fleet, i = self.fleet, self.index
        n = schedule.time_s.shape[0]
        steps = n * schedule.steps_per_tick
        fleet.time_s[i, :n] = schedule.time_s
        for name in ("p_d", "v_d", "a_d"):
            getattr(fleet, name)[i, :n] = getattr(schedule, name)
        for name in ("current_velocity", "current_acceleration"):
            getattr(fleet, name)[i, :steps] = getattr(schedule, name)
        fleet.lengths[i] = n
        self.schedule = Schedule(
            schedule.steps_per_tick, schedule.dt_control, fleet.time_s[i, :n],
            fleet.p_d[i, :n], fleet.v_d[i, :n], fleet.a_d[i, :n],
            fleet.current_velocity[i, :steps], fleet.current_acceleration[i, :steps],
        )  # fmt: skip
        named = dict(zip(LOOP.slot_names, slots, strict=True))
        named |= {"controller": self.slot, "allocation": self.allocation}
        self.sensing = named["sensing"]
        self.slots = tuple(named[name] for name in LOOP.slot_names)

    def record(self, name: str) -> np.ndarray:
        """This vehicle's record ``name`` of the loop (``runs.loop.driver.Loop.records``).

        Parameters
        ----------
        name : str
            A record's name (``tick``: the tick record, ``truth``, ``control_out``, ...).

        Returns
        -------
        np.ndarray
            A view, overwritten at every tick (copy it to keep it).
        """
        return self.records[list(LOOP.records).index(name)]

    @property
    def tick(self) -> int:
        """The run's tick the agent acts on next (= agent steps taken)."""
        return self.first + self.row

    def observe(self) -> None:
        """Tick ``row``'s record and observation (:func:`envs.kernels.observe`).

        Returns
        -------
        None
        """
        observe(
            AGENT_KERNEL, self.slots, self.mj, self.plant, self.schedule, self.row,
            self.records, self.out, self.io,
        )  # fmt: skip

    def act_arguments(self) -> tuple:
        """The arguments of :func:`envs.kernels.act` for the next tick.

        Returns
        -------
        tuple
            ``(kernel, slots, mj, plant, schedule, row, records, out, io)``.
        """
        return (
            AGENT_KERNEL, self.slots, self.mj, self.plant, self.schedule, self.row,
            self.records, self.out, self.io,
        )  # fmt: skip

    def advanced(self) -> None:
        """After the compiled step acted on row ``row``: the next row (the vector environment
        advances all its vehicles' ``fleet.rows`` at once instead)."""
        self.row += 1

    def next_inputs(self) -> None:
        """After the chunk's last row: keep its signals, fetch the next chunk (or, after the
        episode's last tick, the one tick past it that the final observation needs), observe."""
        count = self.schedule.time_s.shape[0]
        self.keep_rows(count)
        self.first += count
        self.row = 0
        if self.first < self.n_ticks:
            n = min(self.chunk_ticks, self.n_ticks - self.first)
            self.place(*self.prepared.chunk_inputs(self.first, n))
        else:
            self.place(*self.final_inputs())
        self.observe()

    def keep_rows(self, count: int) -> None:
        """Keep a copy of the chunk's first ``count`` rows as signals.

        Parameters
        ----------
        count : int
            Rows [ticks] of the chunk to keep.

        Returns
        -------
        None
        """
        s = self.schedule
        rows = slice(0, count)
        schedule = s._replace(
            time_s=s.time_s[rows], p_d=s.p_d[rows], v_d=s.v_d[rows], a_d=s.a_d[rows]
        )
        chunk = chunk_signals(self.scenario, self.prepared, schedule, self.out, self.first, count)  # type: ignore[arg-type]
        self.chunks.append(_copied(chunk))

    def final_inputs(self) -> tuple[Schedule, tuple]:
        """The inputs of tick n (one past the run's grid): what the final observation is made
        from. Realistic sensing draws its noise from a stream of n + 1 ticks (the run's stream
        has no row for tick n); the run's own rows 0 … n − 1 are unchanged.

        Returns
        -------
        tuple[Schedule, tuple]
            The schedule of tick n and the slots, as ``PreparedRun.chunk_inputs`` gives them.
        """
        prepared = self.prepared
        source = prepared.slots["sensing"]
        ideal = dataclasses.replace(source, noise=None)  # type: ignore[type-var]
        slots_of_run = {**prepared.slots, "sensing": ideal}
        tick_n = dataclasses.replace(prepared, slots=slots_of_run)
        schedule, slots = tick_n.chunk_inputs(self.n_ticks, 1)
        if not source.realistic:  # type: ignore[attr-defined]
            return schedule, slots
        scenario = self.scenario
        stream = NoiseStream(
            scenario.sensing, scenario.seed, self.n_ticks + 1, scenario.control_rate_hz
        )  # type: ignore[union-attr]
        for first in range(0, self.n_ticks, self.chunk_ticks):
            stream.chunk(first, min(self.chunk_ticks, self.n_ticks - first))
        noise = stream.chunk(self.n_ticks, 1)
        sensing = RealisticSensing(source.parameters, source.state, noise)  # type: ignore[attr-defined]
        named = dict(zip(LOOP.slot_names, slots, strict=True)) | {"sensing": sensing}
        return schedule, tuple(named[name] for name in LOOP.slot_names)

    def metrics(self) -> dict:
        """The episode's metrics (``runs.metrics.stream``, as ``odin-sim run``'s metrics.json)
        over the ticks acted on so far; the rows of a chunk cut short are kept first.

        Returns
        -------
        dict
            The metrics (SI, as ``metrics.json``); empty before two ticks.
        """
        done = self.tick
        if self.row > 0 and self.first < self.n_ticks:  # cut short: keep the rows run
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


def make_vehicles(scenario: Scenario, options: dict, n: int) -> list[Vehicle]:
    """``n`` vehicles for episodes like ``scenario`` (its duration and rates), on one fleet of
    records (``options``: the environment's ``action`` and ``reward_error``).

    Parameters
    ----------
    scenario : Scenario
        A scenario like the episodes' (rates, duration).
    options : dict
        The environment's options (``action``, ``reward_error``).
    n : int
        Vehicles.

    Returns
    -------
    list[Vehicle]
        Vehicle i on row i of one fleet's arrays.
    """
    steps_per_tick = scenario.physics_steps_per_control
    chunk = min(CHUNK_TICKS, time_grid(scenario).n_samples)
    probe = make_simulator(scenario)
    sizes = tuple(getattr(probe.data, name).shape[0] for name in MJ_ARRAYS)
    fleet = allocate_fleet(n, chunk, steps_per_tick, sizes)
    stacked = allocate_stacked(n, chunk)
    region = options["reward_error"] == "region"
    counters = np.zeros((n, len(COUNTERS)), dtype=np.int64)
    return [
        Vehicle(i, fleet, stacked, scenario, options["action"], region, counters) for i in range(n)
    ]
