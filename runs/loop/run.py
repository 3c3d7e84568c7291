"""One closed-loop run: its set-up (:func:`prepare`), and the two entry points.

:func:`run_streaming` (what ``odin-sim run``/``compare``, ``sweep`` and ``tune`` use) computes
the metrics as the run goes (``runs.metrics.stream``) and feeds any other sinks (the
recording's spool, ``runs.outputs.record_spool``); its memory is bounded whatever the
duration. :func:`run` collects every row and returns the whole run's signals (the Python
API), which costs memory in proportion to the duration (81 float64 columns, ≈ 0.65 kB per
tick). Both take the stage list to run (``stages``, default ``runs.loop.pipeline.STAGES``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from odin_sim.control.interface import Controller
from odin_sim.control.python_tick import loop_kernel
from odin_sim.control.registry import load_controller
from odin_sim.hydro.model import VehicleModel
from odin_sim.hydro.simulator import Simulator
from odin_sim.runs.loop.driver import CHUNK_TICKS, Loop, drive, loop_of
from odin_sim.runs.loop.pipeline import STAGES, Stage
from odin_sim.runs.loop.records import ControllerSlot, Schedule, SensingSlot, ThrusterSlot
from odin_sim.runs.loop.stages import RunSetup
from odin_sim.runs.metrics.stream import merged_results, metric_accumulators
from odin_sim.runs.signals import ChunkSink, RunSignals, SignalCollector, TimeGrid

if TYPE_CHECKING:
    from odin_sim.hydro.currents import CurrentSampler
    from odin_sim.hydro.fault_allocation import AllocationSlot
    from odin_sim.runs.config.scenario import Scenario


@dataclass(frozen=True)
class RunResult:
    """A finished run: its signals, the gains used, the vehicle model, and its cost [s].

    Attributes
    ----------
    signals : RunSignals
        The whole run's full-rate signals (SI).
    gains : object
        The controller's gains.
    vehicle : VehicleModel
        The vehicle model.
    wall_time_s : float
        The run's wall-clock time [s], set-up included.
    """

    signals: RunSignals
    gains: object
    vehicle: VehicleModel
    wall_time_s: float


@dataclass(frozen=True)
class StreamedRun:
    """A finished :func:`run_streaming`: its metrics (``runs.metrics.stream``), the gains, the
    vehicle model, the controller's name, the time grid, and its cost [s].

    Attributes
    ----------
    metrics : dict
        The run's metrics (``runs.metrics.stream.merged_results``; SI).
    gains : object
        The controller's gains.
    vehicle : VehicleModel
        The vehicle model.
    controller : str
        The controller's name.
    grid : TimeGrid
        The run's control ticks (Δt_c [s]).
    wall_time_s : float
        The run's wall-clock time [s].
    """

    metrics: dict
    gains: object
    vehicle: VehicleModel
    controller: str
    grid: TimeGrid
    wall_time_s: float


@dataclass(frozen=True)
class PreparedRun:
    """What one run's loop reads: built once by :func:`prepare`; the inputs of each chunk come
    from :meth:`chunk_inputs`, in order (the current's sampler and the noise stream carry
    state).

    Attributes
    ----------
    controller : Controller
        The plug-in.
    gains : object
        Its gains.
    loop : Loop
        The stage list made runnable (``runs.loop.driver.Loop``).
    slots : dict[str, object]
        Each stage's slot by its name, as made for the run.
    grid : TimeGrid
        The run's control ticks (Δt_c [s]).
    steps_per_tick : int
        Physics steps per control tick.
    path : object
        The scenario's desired path (``control.reference``: ``sample(t)`` [m, m/s, m/s²]).
    current : CurrentSampler
        The water current's sampler (carries state from chunk to chunk).
    kernel : object
        What the loop calls: the controller's kernel, or a ``PythonKernel``.
    """

    controller: Controller
    gains: object
    loop: Loop
    slots: dict[str, object]  # each stage's slot by its name, as made for the run
    grid: TimeGrid
    steps_per_tick: int
    path: object  # the scenario's desired path (``control.reference``: ``sample(t)``)
    current: CurrentSampler
    kernel: object = None  # what the loop calls: the controller's kernel, or a PythonKernel

    @property
    def slot(self) -> ControllerSlot:
        """The controller's slot."""
        return self.slots["controller"]  # type: ignore[return-value]

    @property
    def thrusters(self) -> ThrusterSlot:
        """The thruster stage's slot."""
        return self.slots["thrusters"]  # type: ignore[return-value]

    @property
    def allocation(self) -> AllocationSlot:
        """The allocation stage's slot."""
        return self.slots["allocation"]  # type: ignore[return-value]

    @property
    def sensing_parameters(self) -> np.ndarray:
        """The measurement's parameter vector (``sensing.layout``)."""
        return self.slots["sensing"].parameters  # type: ignore[attr-defined]

    @property
    def sensing_state(self) -> np.ndarray:
        """The measurement's state vector at the start of the run."""
        return self.slots["sensing"].state  # type: ignore[attr-defined]

    def schedule(self, first_tick: int, n_ticks: int) -> Schedule:
        """The schedule of ticks ``first_tick`` … ``+ n_ticks − 1`` (in order).

        Parameters
        ----------
        first_tick : int
            The chunk's first tick of the run.
        n_ticks : int
            Ticks of the chunk.

        Returns
        -------
        Schedule
            Its times [s], reference samples and the current per physics step.
        """
        time_s = self.grid.times(first_tick, n_ticks)
        p_d, v_d, a_d = self.path.sample(time_s)  # type: ignore[attr-defined]
        velocity, acceleration = self.current.next(n_ticks * self.steps_per_tick)
        return Schedule(
            steps_per_tick=self.steps_per_tick,
            dt_control=self.grid.dt_s,
            time_s=time_s,
            p_d=np.ascontiguousarray(p_d),
            v_d=np.ascontiguousarray(v_d),
            a_d=np.ascontiguousarray(a_d),
            current_velocity=np.ascontiguousarray(velocity),
            current_acceleration=np.ascontiguousarray(acceleration),
        )

    def chunk_inputs(self, first_tick: int, n_ticks: int) -> tuple[Schedule, tuple]:
        """The schedule and the stages' slots (in the stage list's order) of ticks
        ``first_tick`` … ``+ n_ticks − 1`` (each call must follow the previous one's ticks).

        Parameters
        ----------
        first_tick, n_ticks : int
            The chunk's ticks, as :meth:`schedule`.

        Returns
        -------
        tuple[Schedule, tuple]
            The schedule and the slots, in the loop's order (``Loop.slot_names``).
        """
        schedule = self.schedule(first_tick, n_ticks)
        slots = []
        for stage in self.loop.slot_stages:
            slot = self.slots[stage.slot]  # type: ignore[index]
            chunk = stage.chunk_slot
            slots.append(slot if chunk is None else chunk(slot, first_tick, n_ticks))
        return schedule, tuple(slots)

    def inputs(self, first_tick: int, n_ticks: int) -> tuple[Schedule, SensingSlot]:
        """The schedule and the sensing slot of ticks ``first_tick`` … ``+ n_ticks − 1``
        (:meth:`chunk_inputs`, its sensing slot).

        Parameters
        ----------
        first_tick, n_ticks : int
            The chunk's ticks, as :meth:`schedule`.

        Returns
        -------
        tuple[Schedule, SensingSlot]
            The schedule and the chunk's sensing slot.
        """
        schedule, slots = self.chunk_inputs(first_tick, n_ticks)
        names = [stage.slot for stage in self.loop.slot_stages]
        return schedule, slots[names.index("sensing")]


def time_grid(scenario: Scenario) -> TimeGrid:
    """The run's control ticks (known before it runs: what sinks are built with).

    Parameters
    ----------
    scenario : Scenario
        Its duration [s], control rate [Hz] and time step [s].

    Returns
    -------
    TimeGrid
        n = round(duration / Δt_c) ticks of Δt_c [s].
    """
    return _timing(scenario, float(scenario.timestep_s))[1]


def _timing(scenario: Scenario, dt_physics: float) -> tuple[int, TimeGrid]:
    """Physics steps per tick, and the ticks: n = round(duration / Δt_c), Δt_c = steps × dt."""
    steps_per_tick = round(1.0 / (scenario.control_rate_hz * dt_physics))
    dt_control = steps_per_tick * dt_physics
    return steps_per_tick, TimeGrid(round(scenario.duration_s / dt_control), dt_control)


def prepare(
    scenario: Scenario,
    controller: Controller | str,
    simulator: Simulator,
    stages: Sequence[Stage] = STAGES,
) -> PreparedRun:
    """The loop's inputs for ``controller`` (a Controller or its name) on ``scenario``, for the
    stage list ``stages``: each stage's slot made from the run's set-up.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    controller : Controller or str
        The plug-in, or its name for ``control.registry.load_controller``.
    simulator : Simulator
        The run's plant.
    stages : Sequence[Stage]
        The tick's stage list.

    Returns
    -------
    PreparedRun
        What the loop reads.
    """
    plugin = load_controller(controller) if isinstance(controller, str) else controller
    gains = plugin.make_gains(scenario.controller_gains.get(plugin.name, {}))
    steps_per_tick, grid = _timing(scenario, simulator.timestep)
    setup = RunSetup(scenario, simulator, plugin, gains, grid, steps_per_tick)
    loop = loop_of(stages)
    slots = {stage.slot: stage.make_slot(setup) for stage in loop.slot_stages}  # type: ignore[misc]
    return PreparedRun(
        controller=plugin,
        gains=gains,
        loop=loop,
        slots=slots,  # type: ignore[arg-type]
        grid=grid,
        steps_per_tick=steps_per_tick,
        path=scenario.path,
        current=simulator.current_sampler(),
        kernel=loop_kernel(plugin),
    )


def loop_form(scenario: Scenario) -> tuple[bool, str]:
    """What chooses the compiled loop a run of ``scenario`` calls: (realistic sensing, the
    allocator's name); the slot types of :func:`prepare` follow from it.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.

    Returns
    -------
    tuple[bool, str]
        Realistic sensing, and the allocator's name.
    """
    return scenario.sensing.realistic, scenario.faults.allocator


def make_simulator(scenario: Scenario, compiled: bool = True) -> Simulator:
    """A simulator for ``scenario`` at its initial pose (the current is applied by the loop).

    Parameters
    ----------
    scenario : Scenario
        Its hydrodynamics, thrusters, time step [s], initial pose [m, rad] and current.
    compiled : bool
        The compiled plant (True) or the callback path of the reference loop (False).

    Returns
    -------
    Simulator
        At the scenario's initial pose, at rest; MuJoCo's sensors not computed (a run reads
        none of them: ``Simulator``'s ``mujoco_sensors``).
    """
    return Simulator(
        params=scenario.hydro,
        thrusters=scenario.thrusters,
        timestep=scenario.timestep_s,
        initial_eta=np.asarray(scenario.initial_eta, dtype=float),
        compiled=compiled,
        current=scenario.current,
        mujoco_sensors=False,  # no run reads them: ≈ 7 % of a step saved, the motion the same
    )


def run(
    scenario: Scenario,
    controller: Controller | str,
    progress: Callable[[float], None] | None = None,
    compiled: bool = True,
    chunk_ticks: int | None = None,
    stages: Sequence[Stage] = STAGES,
) -> RunResult:
    """Run ``controller`` on ``scenario`` and return its full-rate signals.

    Every row is kept, so memory grows with the duration: by default the run is one chunk
    whose buffer becomes the signals (no copy); :func:`run_streaming` computes the metrics in
    bounded memory instead.

    Parameters
    ----------
    scenario : a loaded scenario (``runs.config.scenario.load_scenario``)
    controller : a ``control.interface.Controller``, or a name for
        ``control.registry.load_controller`` (installed name or ``path/file.py:NAME``)
    progress : called with the fraction done, about every 2 % of the run
    compiled : the compiled loop (True) or the plain-Python reference loop (False)
    chunk_ticks : control ticks per chunk (the signals do not depend on it); None: the
        whole run in one chunk
    stages : the tick's stage list (``runs.loop.pipeline``; ``docs/adding-a-stage.md``)

    Returns
    -------
    RunResult
        The signals (SI), the gains, the vehicle model and the wall-clock time [s].

    Raises
    ------
    ControllerError : the controller cannot be loaded, or its kernel rejected its parameter
        or state vector
    SimulationUnstableError : MuJoCo found NaN, Inf or huge values
    """
    start = time.perf_counter()
    simulator = make_simulator(scenario, compiled=compiled)
    prepared = prepare(scenario, controller, simulator, stages)
    collector = SignalCollector(prepared.grid)
    n = prepared.grid.n_samples
    drive(scenario, simulator, prepared, [collector], progress, compiled, chunk_ticks or n)
    return RunResult(
        collector.signals(), prepared.gains, simulator.vehicle, time.perf_counter() - start
    )


def run_streaming(
    scenario: Scenario,
    controller: Controller | str,
    sinks: Sequence[ChunkSink] = (),
    progress: Callable[[float], None] | None = None,
    compiled: bool = True,
    chunk_ticks: int = CHUNK_TICKS,
    stages: Sequence[Stage] = STAGES,
) -> StreamedRun:
    """Run ``controller`` on ``scenario`` in bounded memory: the metrics as the run goes.

    The metrics are those of ``runs.metrics.run_metrics.compute_metrics`` on the whole run's
    signals, computed chunk by chunk by ``runs.metrics.stream.metric_accumulators`` (equal to
    them to 1e-12 relative, bit for bit where a figure is a max, a count or a crossing time).
    Every chunk also goes to ``sinks`` (e.g. ``runs.outputs.record_spool.RecordSpool`` for the
    recording), after the metric accumulators. Parameters and errors as :func:`run`.

    Parameters
    ----------
    scenario, controller, progress, compiled, stages : as :func:`run`
    sinks : Sequence[ChunkSink]
        Further sinks of each chunk's signals.
    chunk_ticks : int
        Control ticks per chunk (the memory bound; the metrics do not depend on it).

    Returns
    -------
    StreamedRun
        The metrics (SI), the gains, the vehicle model, the controller's name, the grid and
        the wall-clock time [s].
    """
    start = time.perf_counter()
    simulator = make_simulator(scenario, compiled=compiled)
    prepared = prepare(scenario, controller, simulator, stages)
    accumulators = metric_accumulators(scenario, prepared.grid)
    drive(scenario, simulator, prepared, [*accumulators, *sinks], progress, compiled, chunk_ticks)
    return StreamedRun(
        merged_results(accumulators), prepared.gains, simulator.vehicle,
        prepared.controller.name, prepared.grid, time.perf_counter() - start,
    )  # fmt: skip
