"""The one stage list: the order of a control tick's stages and what each is called with.

:data:`STAGES` is written once. The driver (``runs.loop.driver``) makes from it both the
compiled chunk loop (the source of one numba function, each stage a call in this order) and
the reference loop (``run(..., compiled=False)``: the same function run by the interpreter,
each stage's Python form in place of its kernel). Adding a stage is one entry here and its
kernel (``docs/adding-a-stage.md``).

A :class:`Stage` names

- ``kernel``: a compiled function at module level (``@lean_kernel`` if it does not allocate),
  or a function that chooses one by its slot's type (``stages.measure``);
- ``arguments``: what it is called with, names of the loop (:data:`LOOP_NAMES`), of a slot, of
  a record some stage declares, or of a diagnostic output; an index of one is allowed
  (``tick[TICK_TIME]``, the constants of ``control.interface``);
- ``records``: the records between stages it introduces (name: shape), made once per run by
  the compiled loop (overwritten at every tick) and fresh at every tick by the reference;
- ``slot``: the name of its slot (run-constant parameters and state), made once per run by
  ``make_slot(RunSetup)``; ``chunk_slot`` turns it into each chunk's slot if that changes;
- ``outputs``: its diagnostic outputs (name: shape of one row), one row per tick, which reach
  every sink as ``RunSignals.diagnostics[name]``;
- ``stand_in``: a value of its slot's type for a loop form (realistic sensing, allocator),
  from which ``driver.loop_argument_types`` predicts the compiled loop's types (what
  ``runs.loop.kernel_needs`` checks in numba's cache); default the slot of ``make_slot(None)``;
- ``python``: its Python form for the reference loop, made from a ``ReferenceTick``; default
  the kernel's Python function;
- ``status``: it returns a status, and a non-zero one ends the chunk (the controller's).
"""

from __future__ import annotations

import keyword
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from odin_sim.control.interface import OUT_SIZE, TICK_SIZE
from odin_sim.hydro.fault_allocation import REPORT_SIZE, allocation_stage
from odin_sim.hydro.stepping import physics_steps
from odin_sim.runs.loop.stages import (
    allocation_slot_of,
    control_stage,
    controller_reference,
    controller_slot,
    measure,
    physics_reference,
    record,
    record_allocation,
    reference,
    sensing_source,
    stand_in_slots,
    thruster_slot,
    thruster_stage,
    true_state,
)

LOOP_NAMES = {
    "row": "the tick's row of the chunk (of the schedule and the outputs)",
    "step": "the chunk's physics step at the tick (row of the current's arrays)",
    "kernel": "the controller's compiled kernel (a C function pointer)",
    "mj": "MuJoCo's addresses and arrays (hydro.stepping.MuJoCoState)",
    "qpos": "MuJoCo's qpos (7,)",
    "qvel": "MuJoCo's qvel (6,)",
    "ctrl": "MuJoCo's ctrl (8,): the actuators' commands [N]",
    "act": "MuJoCo's act (8,): the realized thrusts [N]",
    "plant": "the vehicle's constant arrays (records.Plant)",
    "configuration": "B (6, 8)",
    "coefficients": "the hydro coefficients (hydro.forces.pack_coefficients)",
    "schedule": "the chunk's timing and inputs (records.Schedule)",
    "steps_per_tick": "physics steps per control tick",
    "current_velocity": "the chunk's V_c (n_steps, 3) [m/s] in W",
    "current_acceleration": "the chunk's dV_c/dt (n_steps, 3) [m/s²] in W",
    "out": "the chunk's signal rows (records.LoopOutputs)",
}
"""The names the loop gives every stage (beyond the slots, records and outputs of the stages)."""


def _stand_in(slot: str) -> Callable[[bool, str], object]:
    """The stand-in of one of the four slots of ``stages.stand_in_slots``."""
    return lambda realistic, allocator: stand_in_slots(realistic, allocator)[slot]


@dataclass(frozen=True, eq=False)
class Stage:
    """One stage of the tick (module docstring). Compared by identity.

    Attributes
    ----------
    name : str
        The stage's name in the loop's source (an identifier).
    kernel : Callable
        A module-level compiled function, or one that chooses one by its slot's type.
    arguments : tuple[str, ...]
        What it is called with (names, optionally indexed).
    records : Mapping[str, tuple[int, ...]]
        The records it introduces, name: shape.
    slot : str or None
        Its slot's name.
    make_slot : Callable or None
        ``make_slot(RunSetup)``: its slot, once per run.
    chunk_slot : Callable or None
        ``chunk_slot(slot, first_tick, n_ticks)``: the chunk's slot, if it changes.
    outputs : Mapping[str, tuple[int, ...]]
        Its diagnostic outputs, name: shape of one row.
    stand_in : Callable or None
        ``stand_in(realistic, allocator)``: a value of its slot's type.
    python : Callable or None
        ``python(ReferenceTick)``: its Python form for the reference loop.
    status : bool
        It returns a status; non-zero ends the chunk.
    zeroed : tuple[str, ...]
        Records made zero rather than left unset.
    """

    name: str
    kernel: Callable
    arguments: tuple[str, ...]
    records: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    slot: str | None = None
    make_slot: Callable | None = None
    chunk_slot: Callable | None = None
    outputs: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    stand_in: Callable | None = None
    python: Callable | None = None
    status: bool = False
    zeroed: tuple[str, ...] = ()
    """Records of ``records`` made zero rather than left unset (read before written)."""


STAGES: tuple[Stage, ...] = (
    Stage(
        "true_state", true_state, ("qpos", "qvel", "rotation", "truth"),
        records={"rotation": (3, 3), "truth": (12,)},
    ),
    Stage(
        "measure", measure,
        ("truth", "rotation", "current_velocity", "step", "sensing", "estimate", "tick"),
        records={"estimate": (12,), "tick": (TICK_SIZE,)},
        slot="sensing", stand_in=_stand_in("sensing"), make_slot=sensing_source,
        chunk_slot=lambda source, first, count: source.chunk(first, count),
    ),
    Stage("reference", reference, ("schedule", "row", "tick")),
    Stage(
        "control_stage", control_stage, ("kernel", "controller", "tick", "control_out"),
        records={"control_out": (OUT_SIZE,)}, zeroed=("control_out",),
        slot="controller", stand_in=_stand_in("controller"), make_slot=controller_slot,
        python=controller_reference, status=True,
    ),
    Stage(
        "allocation_stage", allocation_stage,
        ("tick[TICK_TIME]", "control_out", "allocation", "thrust_command", "report"),
        records={"thrust_command": (8,), "report": (REPORT_SIZE,)},
        slot="allocation", stand_in=_stand_in("allocation"), make_slot=allocation_slot_of,
    ),
    Stage(
        "thruster_stage", thruster_stage,
        ("tick[TICK_TIME]", "thrust_command", "thrusters", "ctrl"),
        slot="thrusters", stand_in=_stand_in("thrusters"), make_slot=thruster_slot,
    ),
    Stage(
        "record", record,
        ("row", "truth", "tick", "control_out", "thrust_command", "act", "configuration", "out"),
    ),
    Stage("record_allocation", record_allocation, ("row", "report", "out")),
    Stage(
        "physics_steps", physics_steps,
        ("mj", "coefficients", "current_velocity", "current_acceleration", "step",
         "steps_per_tick", "force"),
        records={"force": (6,)}, python=physics_reference,
    ),
)  # fmt: skip
"""The tick, in order: true state, measurement, reference, controller, allocation, thrusters,
the signal rows; then the physics steps until the next tick."""


def check_stages(stages: Sequence[Stage]) -> None:
    """Raise ``ValueError`` if two stages, slots, records or outputs share a name, a name is
    not an identifier or hides a loop name, or a slot has no ``make_slot``.

    Parameters
    ----------
    stages : Sequence[Stage]
        A stage list.

    Returns
    -------
    None

    Raises
    ------
    ValueError
        Naming the stage and what is wrong.
    """
    seen: dict[str, str] = dict.fromkeys(LOOP_NAMES, "the loop")
    for stage in stages:
        names = [stage.name, *stage.records, *stage.outputs]
        names += [stage.slot] if stage.slot is not None else []
        for name in names:
            if not name.isidentifier() or keyword.iskeyword(name):
                raise ValueError(f"stage {stage.name!r}: {name!r} is not a Python identifier")
            if name in seen:
                raise ValueError(
                    f"stage {stage.name!r}: the name {name!r} is already {seen[name]}'s"
                )
            seen[name] = f"stage {stage.name!r}"
        if stage.slot is not None and stage.make_slot is None:
            raise ValueError(f"stage {stage.name!r}: slot {stage.slot!r} has no make_slot")
        if set(stage.zeroed) - set(stage.records):
            raise ValueError(f"stage {stage.name!r}: zeroed names a record it does not declare")
