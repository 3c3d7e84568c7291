"""One closed-loop run: the vehicle in MuJoCo, the hydrodynamics, a controller, the allocation.

The public names of the loop, gathered from the modules that hold them (each with one job):

- ``runs.loop.records``: the records the loop reads and writes (slots, schedule, outputs);
- ``runs.loop.stages``: the stages of a tick, small compiled functions, and their slots' set-up;
- ``runs.loop.pipeline``: **the one stage list** (``STAGES``), the order of the stages and what
  each is called with;
- ``runs.loop.driver``: the stage list made into the compiled chunk loop and its Python
  reference, and the run driven chunk by chunk (``drive``, ``chunk_signals``);
- ``runs.loop.run``: a run's set-up (``prepare``) and the entry points ``run`` and
  ``run_streaming``.

``run(..., compiled=False)`` runs the same stage list as plain Python over
``hydro.simulator.Simulator``'s callback path; with ``NUMBA_DISABLE_JIT=1`` every kernel below
them is interpreted too, which is the independent reference the tests compare the compiled
loop against. Adding a stage: ``docs/adding-a-stage.md``.
"""

from __future__ import annotations

from odin_sim.common.mujoco_timers import timers_off
from odin_sim.hydro.stepping import physics_steps
from odin_sim.runs.loop.driver import (
    CHUNK_TICKS,
    PROGRESS_CHUNKS,
    Loop,
    allocate_scratch,
    chunk_signals,
    closed_loop_chunk,
    drive,
    loop_argument_types,
    loop_arguments,
    loop_of,
    measured_truth,
)
from odin_sim.runs.loop.pipeline import STAGES, Stage
from odin_sim.runs.loop.records import (
    VELOCITY_GROUND,
    VELOCITY_WATER,
    ControllerSlot,
    IdealSensing,
    LoopOutputs,
    MuJoCoState,
    Plant,
    RealisticSensing,
    Schedule,
    SensingSlot,
    ThrusterSlot,
    allocate_outputs,
)
from odin_sim.runs.loop.run import (
    PreparedRun,
    RunResult,
    StreamedRun,
    loop_form,
    make_simulator,
    prepare,
    run,
    run_streaming,
    time_grid,
)
from odin_sim.runs.loop.stages import (
    RunSetup,
    control_stage,
    measure,
    measure_exact,
    measure_sensed,
    record,
    record_allocation,
    reference,
    thruster_stage,
    true_state,
)

__all__ = [
    "CHUNK_TICKS",
    "PROGRESS_CHUNKS",
    "STAGES",
    "VELOCITY_GROUND",
    "VELOCITY_WATER",
    "ControllerSlot",
    "IdealSensing",
    "Loop",
    "LoopOutputs",
    "MuJoCoState",
    "Plant",
    "PreparedRun",
    "RealisticSensing",
    "RunResult",
    "RunSetup",
    "Schedule",
    "SensingSlot",
    "Stage",
    "StreamedRun",
    "ThrusterSlot",
    "allocate_outputs",
    "allocate_scratch",
    "chunk_signals",
    "closed_loop_chunk",
    "control_stage",
    "drive",
    "loop_argument_types",
    "loop_arguments",
    "loop_form",
    "loop_of",
    "make_simulator",
    "measure",
    "measure_exact",
    "measure_sensed",
    "measured_truth",
    "physics_steps",
    "prepare",
    "record",
    "record_allocation",
    "reference",
    "run",
    "run_streaming",
    "thruster_stage",
    "time_grid",
    "timers_off",
    "true_state",
]
