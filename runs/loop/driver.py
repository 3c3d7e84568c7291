"""The chunk driver: a stage list made into the compiled loop and the reference loop, and the
run driven chunk by chunk through them.

From a stage list (``runs.loop.pipeline.STAGES``, or one with more stages) :class:`Loop` writes
the source of one function, ``closed_loop_chunk``: the records taken out of their tuples once,
then for each tick of the chunk every stage's call in the list's order, the controller's
status checked after it (:attr:`Loop.source`). It is compiled under the name of this file and
a name of its own hash (:func:`_chunk_function`), so that numba caches it on disk like any
other kernel and a new process loads it. The compiled loop is that function compiled; the
reference loop (``compiled=False``) is the same function run by the
interpreter (``common.interpreted.rebound``) with each stage's Python form in place of its
kernel, one tick per call with fresh records (a stage that read a record left over from the
previous tick would differ), over the simulator's callback path.

Chunks: memory that does not grow with the run's duration
-----------------------------------------------------------
A run goes in chunks of :data:`CHUNK_TICKS` control ticks (30 s at 1 kHz). For each chunk the
inputs are made for its ticks only — the reference path sampled at its times, the current
realized by the current's sampler (``hydro.currents``: its state carried from the previous
chunk), the sensor noise drawn by ``hydro.sensing.stage.NoiseStream`` — and the compiled loop
writes its rows into one ``LoopOutputs`` buffer of ``CHUNK_TICKS`` rows, reused for every
chunk (row indices are chunk-relative; the loop does the same work per step as a whole-run
loop). Each chunk is then handed to the run's sinks as a ``RunSignals`` of its rows
(``runs.signals``: ``first_row`` says where it lies in the run). The inputs and the signals
are bit-identical to those of one whole-run chunk, whatever the chunk size (tested).
"""

from __future__ import annotations

import hashlib
import inspect
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numba import njit, typeof, types

from odin_sim.common.frames import rotation_matrices
from odin_sim.common.interpreted import interpreted, rebound
from odin_sim.common.mujoco_timers import timers_off
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_SIGNATURE,
    ControllerError,
)
from odin_sim.control.python_tick import failure_error, guarded, settled
from odin_sim.hydro.simulator import Simulator
from odin_sim.hydro.stepping import MuJoCoState, mujoco_state
from odin_sim.runs.errors import SimulationUnstableError
from odin_sim.runs.loop.pipeline import STAGES, Stage, check_stages
from odin_sim.runs.loop.records import LoopOutputs, Plant, Schedule, allocate_outputs
from odin_sim.runs.loop.stages import ReferenceTick
from odin_sim.runs.signals import ChunkSink, RunSignals

if TYPE_CHECKING:
    from odin_sim.runs.config.scenario import Scenario
    from odin_sim.runs.loop.run import PreparedRun

PROGRESS_CHUNKS = 50
"""The compiled loop is called in about this many pieces per run (progress, stability checks)."""
CHUNK_TICKS = 30_000
"""Control ticks per chunk (30 s at 1 kHz): the rows of the reused signal buffer (≈ 25 MB with
its inputs at one physics step per tick). Our choice: large enough that the per-chunk work
(inputs, sinks) is a small part of the run, small enough to bound memory."""

CHUNK_NAME = "closed_loop_chunk"
"""The chunk function's name; compiled, ``closed_loop_chunk_<hash>`` (:func:`_chunk_function`)."""

_HEADER = """
from odin_sim.control.interface import (  # noqa: F401  (indices for stages' arguments)
    TICK_A_D, TICK_DT, TICK_ETA, TICK_NU, TICK_P_D, TICK_SIZE, TICK_TIME, TICK_V_D,
)
"""

_PRELUDE = """\
    qpos, qvel, ctrl, act = mj.qpos, mj.qvel, mj.ctrl, mj.act
    configuration, coefficients = plant.configuration, plant.hydro_coefficients
    current_velocity = schedule.current_velocity
    current_acceleration = schedule.current_acceleration
    steps_per_tick = schedule.steps_per_tick
"""


def _where(kernel: Callable) -> tuple[str, str]:
    """The module and name a stage's kernel is imported from (it must be at module level)."""
    function = interpreted(kernel)
    module, name = function.__module__, function.__qualname__
    if getattr(sys.modules.get(module), name, None) is not kernel:
        raise ValueError(f"a stage's kernel must be a module-level function: {module}.{name}")
    return module, name


def chunk_source(stages: Sequence[Stage], part: slice = slice(None)) -> str:
    """The source of the module whose ``closed_loop_chunk`` runs ``stages`` (in order) at every
    tick of rows ``first_row`` … ``first_row + n_rows − 1``.

    Parameters
    ----------
    stages : Sequence[Stage]
        The stage list: its slots, records and outputs are the function's.
    part : slice
        The stages of ``stages`` called at each tick (default all of them): a part of the
        tick, on the records of the whole list (``runs.loop.driver.split_loop``).

    Returns
    -------
    str
        Python source. Its function returns (0, -1), or a stage's non-zero status and the
        row [tick of the chunk] it was returned at.
    """
    lines = [_HEADER]
    for stage in stages:
        module, name = _where(stage.kernel)
        lines.append(f"from {module} import {name} as {stage.name}")
    slots = [stage.slot for stage in stages if stage.slot is not None]
    records = [name for stage in stages for name in stage.records]
    outputs = [name for stage in stages for name in stage.outputs]
    lines += [
        "\n",
        f"def {CHUNK_NAME}(",
        "    kernel, slots, mj, plant, schedule, first_row, n_rows, records, out, diagnostics",
        "):",
        '    """One chunk\'s ticks of the stage list (``runs.loop.pipeline``), each in order."""',
    ]
    for names, packed in ((slots, "slots"), (records, "records"), (outputs, "diagnostics")):
        if names:
            lines.append(f"    ({', '.join(names)},) = {packed}")
    lines.append(_PRELUDE.rstrip("\n"))
    lines += [
        "    for row in range(first_row, first_row + n_rows):",
        "        step = row * steps_per_tick",
    ]
    for stage in stages[part]:
        call = f"{stage.name}({', '.join(stage.arguments)})"
        if stage.status:
            lines += [
                f"        status = {call}",
                "        if status != 0:",
                "            return status, row",
            ]
        else:
            lines.append(f"        {call}")
    lines.append("    return 0, -1")
    return "\n".join(lines) + "\n"


def _chunk_function(source: str, stages: Sequence[Stage]) -> Callable:
    """The chunk function of ``source``, named after its hash (and after the files its
    kernels come from, so that an edit of a stage anywhere gives a new name).

    It is compiled under this file's name: numba keys its on-disk cache by a function's
    source file (the folder of its index, and the file's time and size), and this file sits
    where the package is installed, wherever numba's cache folder is or is moved to. The
    unique name keeps the entries of different stage lists apart in that cache.
    """
    digest = hashlib.sha256(source.encode())
    for file in sorted({inspect.getfile(interpreted(stage.kernel)) for stage in stages}):
        digest.update(Path(file).read_bytes())
    name = f"{CHUNK_NAME}_{digest.hexdigest()[:16]}"
    text = source.replace(f"def {CHUNK_NAME}(", f"def {name}(", 1)
    namespace: dict[str, object] = {"__name__": __name__}
    exec(compile(text, __file__, "exec"), namespace)
    return namespace[name]  # type: ignore[return-value]


def _slot_packer(names: Sequence[str]) -> Callable:
    """``pack_slots_<names>(**slots)``: the slots, given by name, as the loop's tuple (in the
    stage list's order); compiled under this file's name as :func:`_chunk_function` is."""
    arguments = ", ".join(names)
    name = "_".join(("pack_slots", *names))
    text = f"def {name}({arguments}):\n    return ({arguments}{',' if names else ''})\n"
    namespace: dict[str, object] = {"__name__": __name__}
    exec(compile(text, __file__, "exec"), namespace)
    return namespace[name]  # type: ignore[return-value]


class Loop:
    """A stage list made runnable: its records, its compiled chunk, its reference chunk.

    Parameters
    ----------
    stages : Sequence[Stage]
        The tick's stage list (``runs.loop.pipeline.STAGES`` or one with more stages).
    first, stop : int, int or None
        The part of the list called at each tick: ``stages[first:stop]`` (default the whole
        list). A part takes the slots, records and outputs of the whole list, so that two
        parts called one after the other on the same arguments are one tick of the whole
        (how the environments cut a tick where the agent acts: :func:`split_loop`).
    """

    def __init__(self, stages: Sequence[Stage], first: int = 0, stop: int | None = None) -> None:
        check_stages(stages)
        self.stages = tuple(stages)
        self.called = self.stages[first:stop]
        self.slot_stages = tuple(stage for stage in self.stages if stage.slot is not None)
        self.records: dict[str, tuple[tuple[int, ...], bool]] = {
            name: (tuple(shape), name in stage.zeroed)
            for stage in self.stages
            for name, shape in stage.records.items()
        }
        self.outputs: dict[str, tuple[int, ...]] = {
            name: tuple(shape) for stage in self.stages for name, shape in stage.outputs.items()
        }
        self.source = chunk_source(self.stages, slice(first, stop))
        self._compiled: Callable | None = None
        self._packer: Callable | None = None

    @property
    def compiled(self) -> Callable:
        """The chunk function compiled (numba, cached on disk); made at the first use.

        Returns
        -------
        Callable
            ``closed_loop_chunk(kernel, slots, mj, plant, schedule, first_row, n_rows,
            records, out, diagnostics) -> (status, row)`` (:func:`chunk_source`).
        """
        if self._compiled is None:
            self._compiled = njit(cache=True, _nrt=True)(_chunk_function(self.source, self.stages))
        return self._compiled

    @property
    def slot_names(self) -> tuple[str, ...]:
        """The slots' names, in the order of the loop's ``slots`` tuple.

        Returns
        -------
        tuple[str, ...]
            One name per stage with a slot, in the stage list's order.
        """
        return tuple(stage.slot for stage in self.slot_stages)  # type: ignore[misc]

    @property
    def pack_slots(self) -> Callable:
        """A compiled function of the slots by keyword that returns the loop's ``slots`` tuple
        (what compiled code calls so as not to restate the order; numba, cached on disk).

        Returns
        -------
        Callable
            ``pack_slots(**slots) -> tuple``, one keyword per name of :attr:`slot_names`.
        """
        if self._packer is None:
            self._packer = njit(cache=True, _nrt=True)(_slot_packer(self.slot_names))
        return self._packer

    def allocate_records(self) -> tuple[np.ndarray, ...]:
        """Fresh records between the stages (zero where a stage asks, else unset).

        Returns
        -------
        tuple[np.ndarray, ...]
            One float64 array per record, of its declared shape, in the stages' order.
        """
        return tuple(
            np.zeros(shape) if zeroed else np.empty(shape)
            for shape, zeroed in self.records.values()
        )

    def allocate_diagnostics(self, n_ticks: int) -> tuple[np.ndarray, ...]:
        """Zeroed diagnostic outputs for ``n_ticks`` rows, in the stages' order.

        Parameters
        ----------
        n_ticks : int
            Rows [ticks] of each output.

        Returns
        -------
        tuple[np.ndarray, ...]
            One (n_ticks, *shape) float64 array per output.
        """
        return tuple(np.zeros((n_ticks, *shape)) for shape in self.outputs.values())

    def reference(self, context: ReferenceTick) -> Callable:
        """The chunk function as Python, each stage's Python form in place of its kernel.

        Parameters
        ----------
        context : ReferenceTick
            What the stages' Python forms are made from (``runs.loop.stages``).

        Returns
        -------
        Callable
            A Python function with the arguments and result of :attr:`compiled`.
        """
        forms = {
            stage.name: stage.python(context) if stage.python else interpreted(stage.kernel)
            for stage in self.called
        }
        return rebound(self.compiled, **forms)


_LOOPS: dict[tuple, Loop] = {}


def loop_of(stages: Sequence[Stage] = STAGES, first: int = 0, stop: int | None = None) -> Loop:
    """The :class:`Loop` of ``stages`` (one per stage list and part in a process).

    Parameters
    ----------
    stages : Sequence[Stage]
        The tick's stage list.
    first, stop : int, int or None
        The part of it called at each tick (:class:`Loop`); default the whole list.

    Returns
    -------
    Loop
        The same object for the same list and part.
    """
    key = (tuple(stages), first, stop)
    if key not in _LOOPS:
        _LOOPS[key] = Loop(key[0], first, stop)
    return _LOOPS[key]


def split_loop(after: str, stages: Sequence[Stage] = STAGES) -> tuple[Loop, Loop]:
    """A tick of ``stages`` cut after the stage named ``after``: the two parts, each a
    :class:`Loop` on the records and slots of the whole list.

    Calling the first part and then the second on the same arguments (one row,
    ``n_rows = 1``) runs the tick as the whole loop does, bit for bit: the same stages in the
    same order. The environments cut there to let the agent act between two stages.

    Parameters
    ----------
    after : str
        The name of the last stage of the first part.
    stages : Sequence[Stage]
        The tick's stage list.

    Returns
    -------
    tuple[Loop, Loop]
        The stages up to ``after``, then the rest.

    Raises
    ------
    ValueError
        No stage of ``stages`` is named ``after``.
    """
    names = [stage.name for stage in stages]
    if after not in names:
        raise ValueError(f"split_loop: no stage named {after!r} (stages: {', '.join(names)})")
    cut = names.index(after) + 1
    return loop_of(stages, 0, cut), loop_of(stages, cut, None)


closed_loop_chunk = loop_of(STAGES).compiled
"""The compiled chunk loop of :data:`~runs.loop.pipeline.STAGES` (what every run calls)."""


def allocate_scratch(stages: Sequence[Stage] = STAGES) -> tuple[np.ndarray, ...]:
    """Fresh records between the stages of ``stages`` for one run.

    Parameters
    ----------
    stages : Sequence[Stage]
        The tick's stage list.

    Returns
    -------
    tuple[np.ndarray, ...]
        :meth:`Loop.allocate_records` of its loop.
    """
    return loop_of(stages).allocate_records()


def drive(
    scenario: Scenario,
    simulator: Simulator,
    prepared: PreparedRun,
    sinks: Sequence[ChunkSink],
    progress: Callable[[float], None] | None,
    compiled: bool,
    chunk_ticks: int,
) -> None:
    """The run, chunk by chunk: inputs, the loop over the chunk's ticks, the chunk to ``sinks``.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    simulator : Simulator
        Its plant (compiled, or on the callback path for the reference loop).
    prepared : PreparedRun
        The run's set-up (``runs.loop.run.prepare``).
    sinks : Sequence[ChunkSink]
        Each chunk's ``RunSignals`` go to every sink, in order.
    progress : Callable[[float], None] or None
        Called with the fraction done [-], about every 2 % of the run.
    compiled : bool
        The compiled loop (True) or the reference loop (False).
    chunk_ticks : int
        Control ticks per chunk.

    Returns
    -------
    None

    Raises
    ------
    ControllerError
        The controller's kernel rejected its inputs, or a plain-Python tick failed.
    SimulationUnstableError
        MuJoCo found NaN, Inf or huge values.
    """
    n = prepared.grid.n_samples
    chunk_ticks = max(1, min(int(chunk_ticks), n))
    loop = prepared.loop
    out = allocate_outputs(chunk_ticks)
    diagnostics = loop.allocate_diagnostics(chunk_ticks)
    records = loop.allocate_records()
    chunk = _compiled_chunk if compiled else _reference_chunk
    piece = max(1, -(-n // PROGRESS_CHUNKS))  # ticks per call of the loop
    name = prepared.controller.name
    for first in range(0, n, chunk_ticks):
        count = min(chunk_ticks, n - first)
        schedule, slots = prepared.chunk_inputs(first, count)
        with timers_off():  # MuJoCo's profiling timers: ≈ 1 µs per step, never read
            for row in range(0, count, piece):
                rows = min(piece, count - row)
                arguments = (simulator, prepared, schedule, slots, row, rows, records, out)
                status, at = chunk(*arguments, diagnostics)
                if status != 0:
                    raise _kernel_error(prepared, status, first + at)
                _check_stable(simulator, name, first + row + rows, schedule.dt_control)
                if progress is not None:
                    progress(min(1.0, (first + row + rows) / n))
        named = dict(zip(loop.outputs, diagnostics, strict=True))
        signals = chunk_signals(scenario, prepared, schedule, out, first, count, named)
        for sink in sinks:
            sink.update(signals)


def chunk_signals(
    scenario: Scenario,
    prepared: PreparedRun,
    schedule: Schedule,
    out: LoopOutputs,
    first: int,
    count: int,
    diagnostics: Mapping[str, np.ndarray] | None = None,
) -> RunSignals:
    """The chunk's rows as RunSignals (views of ``out``'s and ``diagnostics``' first ``count``
    rows; ``diagnostics``: the stages' diagnostic outputs by name).

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (region, perturbation window, faults, velocity feedback).
    prepared : PreparedRun
        The run's set-up.
    schedule : Schedule
        The chunk's timing and inputs.
    out : LoopOutputs
        The chunk's signal rows.
    first : int
        The run's tick of the chunk's row 0.
    count : int
        Rows [ticks] of the chunk.
    diagnostics : Mapping[str, np.ndarray] or None
        The stages' diagnostic outputs by name.

    Returns
    -------
    RunSignals
        The chunk's signals (SI, as ``runs.signals``).
    """
    region = scenario.region if prepared.controller.tracks_region else None
    region_radius = np.nan if region is None else float(region.bounding_radius_m)
    rows = slice(0, count)
    eta, nu_measured = out.eta[rows], out.nu_measured[rows]
    current = schedule.current_velocity[:: schedule.steps_per_tick][:count]
    return RunSignals(
        time_s=schedule.time_s,
        eta=eta,
        nu=out.nu[rows],
        position_desired=schedule.p_d,
        position_error=eta[:, :3] - schedule.p_d,
        wrench_command=out.wrench_command[rows],
        wrench_realized=out.wrench_realized[rows],
        thrust_command=out.thrust_command[rows],
        thrust=out.thrust[rows],
        current=current,
        sliding=out.sliding[rows],
        region_radius_m=region_radius,
        perturbation_window_s=tuple(scenario.perturbation_window_s),
        eta_measured=out.eta_measured[rows],
        nu_measured=nu_measured,
        region=region,
        wrench_allocated=out.wrench_allocated[rows],
        allocation_attainable=out.allocation_attainable[rows],
        fault_onset_s=scenario.faults.first_fault_s,
        nu_measured_truth=(
            nu_measured  # ideal sensing: the measurement is its own truth
            if prepared.sensing_parameters[1] == 0.0
            else measured_truth(eta, out.nu[rows], current, scenario.velocity_feedback == "water")
        ),
        first_row=first,
        diagnostics={name: array[rows] for name, array in (diagnostics or {}).items()},
    )


def measured_truth(eta: np.ndarray, nu: np.ndarray, current: np.ndarray, water: bool) -> np.ndarray:
    """The true value of what the controller measures: ν, or ν − [Rᵀ V_c; 0] for "water".

    Parameters
    ----------
    eta : np.ndarray
        (n, 6) true pose [m, rad].
    nu : np.ndarray
        (n, 6) true body velocity over ground [m/s, rad/s].
    current : np.ndarray
        (n, 3) the water's velocity V_c [m/s] in W.
    water : bool
        The controller measures ν relative to the water.

    Returns
    -------
    np.ndarray
        (n, 6) [m/s, rad/s].
    """
    truth = nu.copy()
    if water:
        R = rotation_matrices(eta[:, 3], eta[:, 4], eta[:, 5])
        truth[:, :3] -= np.einsum("nji,nj->ni", R, current)
    return truth


def _kernel_error(prepared: PreparedRun, status: int, tick: int) -> BaseException:
    failed = failure_error(prepared.kernel, tick, prepared.grid.dt_s)  # a plain-Python tick's
    if failed is not None:
        return failed
    what = {
        KERNEL_BAD_PARAMETERS: f"parameter vector (length {prepared.slot.parameters.shape[0]})",
        KERNEL_BAD_STATE: f"state vector (length {prepared.slot.state.shape[0]})",
    }.get(status, f"inputs (status {status})")
    code = "tick" if prepared.controller.is_python else "kernel"
    return ControllerError(
        f"controller {prepared.controller.name!r}: its {code} rejected its {what} at tick "
        f"{tick}: the declaration (gains, parameters, state_size) does not match the {code}"
    )


_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def _check_stable(simulator: Simulator, controller: str, ticks_done: int, dt: float) -> None:
    """Raise if MuJoCo flagged a NaN/Inf/huge state or control since the run started.

    MuJoCo resets the state and carries on after such a warning; the signals would then look
    like a (wrong) result.
    """
    data = simulator.data
    flagged = [w for w in _INSTABILITY_WARNINGS if data.warning[w].number > 0]
    if flagged or not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        names = ", ".join(mujoco.mjtWarning(w).name for w in flagged) or "non-finite state"
        raise SimulationUnstableError(
            f"{controller}: the simulation became unstable before t = {ticks_done * dt:.3f} s "
            f"({names}: MuJoCo found NaN, Inf or huge values); check the gains, thrust limit "
            "and time step"
        )


def loop_arguments(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    slots: tuple,
    first: int,
    count: int,
    records: tuple[np.ndarray, ...],
    out: LoopOutputs,
    diagnostics: tuple[np.ndarray, ...] = (),
) -> tuple:
    """The arguments of the chunk loop for rows ``first`` … ``first + count − 1``.

    Parameters
    ----------
    simulator : Simulator
        The run's plant (its MuJoCo model and data, B, coefficients).
    prepared : PreparedRun
        The run's set-up (its kernel).
    schedule : Schedule
        The chunk's timing and inputs.
    slots : tuple
        The stages' slots, in the loop's order.
    first, count : int
        The chunk's rows [ticks] to run.
    records : tuple[np.ndarray, ...]
        The records between the stages.
    out : LoopOutputs
        The chunk's signal rows.
    diagnostics : tuple[np.ndarray, ...]
        The stages' diagnostic outputs.

    Returns
    -------
    tuple
        ``(kernel, slots, mj, plant, schedule, first, count, records, out, diagnostics)``.
    """
    vehicle = simulator.vehicle
    plant = Plant(vehicle.configuration_matrix, simulator.coefficients)
    mj = mujoco_state(simulator.model, simulator.data)
    return (
        prepared.kernel, slots, mj, plant, schedule, first, count, records, out,
        diagnostics,
    )  # fmt: skip


def loop_argument_types(realistic: bool, allocator: str, stages: Sequence[Stage] = STAGES) -> tuple:
    """numba's types of the chunk loop's arguments (:data:`closed_loop_chunk` for the shipped
    ``stages``) in a run of this loop form (``runs.loop.run.loop_form``): the key of its
    compiled code, in memory and in numba's on-disk cache.

    Made from stand-in values of the same kinds as :func:`loop_arguments`' (the types depend
    on the records' kinds, dtypes and dimensions, not on their sizes or values): each slot's
    from its stage's ``stand_in`` (or ``make_slot(None)``).

    Parameters
    ----------
    realistic : bool
        Realistic sensing (else ideal).
    allocator : str
        The allocator's name.
    stages : Sequence[Stage]
        The tick's stage list.

    Returns
    -------
    tuple
        numba types, one per argument of the chunk function.
    """
    vector, matrix = np.empty(2), np.empty((2, 2))
    configuration = np.empty((2, 2), order="F")  # B as VehicleModel holds it
    loop = loop_of(stages)
    slots = tuple(
        stage.stand_in(realistic, allocator) if stage.stand_in else stage.make_slot(None)  # type: ignore[misc]
        for stage in loop.slot_stages
    )
    schedule = Schedule(1, 1.0, vector, matrix, matrix, matrix, matrix, matrix)
    values = (
        slots, MuJoCoState(0, 0, vector, vector, vector, vector, vector),
        Plant(configuration, vector), schedule, 0, 0, loop.allocate_records(),
        allocate_outputs(1), loop.allocate_diagnostics(1),
    )  # fmt: skip
    return (types.FunctionType(KERNEL_SIGNATURE), *(typeof(value) for value in values))


def _compiled_chunk(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    slots: tuple,
    first: int,
    count: int,
    records: tuple[np.ndarray, ...],
    out: LoopOutputs,
    diagnostics: tuple[np.ndarray, ...],
) -> tuple[int, int]:
    arguments = loop_arguments(
        simulator, prepared, schedule, slots, first, count, records, out, diagnostics
    )
    with guarded(prepared.kernel):  # a plain-Python tick: no exception lost in ctypes
        status, row = prepared.loop.compiled(*arguments)
    return settled(prepared.kernel, status, row, first + count - 1)


def _reference_chunk(
    simulator: Simulator,
    prepared: PreparedRun,
    schedule: Schedule,
    slots: tuple,
    first: int,
    count: int,
    records: tuple[np.ndarray, ...],
    out: LoopOutputs,
    diagnostics: tuple[np.ndarray, ...],
) -> tuple[int, int]:
    """The same chunk function as Python over the simulator's callback path, one tick per
    call with fresh records (not ``records``, unused here)."""
    del records
    loop = prepared.loop
    chunk_first_step = simulator.steps_taken - first * schedule.steps_per_tick
    python = loop.reference(
        ReferenceTick(simulator, prepared.controller, chunk_first_step, prepared.kernel)
    )
    arguments = loop_arguments(simulator, prepared, schedule, slots, first, count, (), out)
    kernel, _, mj, plant = arguments[:4]
    for row in range(first, first + count):
        fresh = loop.allocate_records()
        status, at = python(kernel, slots, mj, plant, schedule, row, 1, fresh, out, diagnostics)
        if status != 0:
            return status, at
    return 0, -1
