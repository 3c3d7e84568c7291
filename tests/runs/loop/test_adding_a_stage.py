"""A stage added through ``docs/adding-a-stage.md`` alone: it exists only in this file.

The stage counts the ticks into its slot and writes, at every tick, the count and the time the
tick record holds into two diagnostic outputs. Added to the stage list
(``runs.loop.pipeline.STAGES``) and run, compiled and as the reference loop, in one chunk and in
several, whole and streaming:

- its outputs are read back from ``RunSignals.diagnostics``: 1, 2, … n and the run's times;
- every other signal is bit-identical to the shipped stage list's (the stage adds, changes
  nothing);
- the compiled loop and the reference loop (``compiled=False``) agree on its outputs.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest
from numba import typeof

from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import (
    STAGES,
    Stage,
    allocate_outputs,
    loop_argument_types,
    loop_arguments,
    loop_form,
    loop_of,
    make_simulator,
    prepare,
    run,
    run_streaming,
)
from odin_sim.runs.loop.pipeline import check_stages

SHORT = [
    "duration_s=0.6", "current.window.start_s=0.1", "current.window.end_s=0.5",
    "current.window.ramp_s=0.1",
]  # fmt: skip


# --- the recipe, step 1: the stage's slot and kernel -----------------------------------------


class TickCounterSlot(NamedTuple):
    """The counter's state: the ticks counted so far in the run."""

    count: np.ndarray  # (1,)


@lean_kernel
def count_ticks(
    row: int, tick: np.ndarray, counter: TickCounterSlot, ticks_counted: np.ndarray,
    tick_time_s: np.ndarray,
) -> None:  # fmt: skip
    """One more tick: the count and the tick record's time [s] into row ``row``."""
    counter.count[0] += 1.0
    ticks_counted[row] = counter.count[0]
    tick_time_s[row] = tick[0]  # control.interface.TICK_TIME


# --- the recipe, step 2: its entry in the stage list -----------------------------------------

COUNTER = Stage(
    "count_ticks", count_ticks,
    ("row", "tick", "tick_counter", "ticks_counted", "tick_time_s"),
    slot="tick_counter", make_slot=lambda setup: TickCounterSlot(np.zeros(1)),
    outputs={"ticks_counted": (), "tick_time_s": ()},
)  # fmt: skip
WITH_COUNTER = (*STAGES[:-1], COUNTER, STAGES[-1])  # after the records, before the physics


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("station-keeping", SHORT)


@pytest.fixture(scope="module")
def shipped(scenario):
    return run(scenario, "smc").signals


SIGNALS = (
    "eta", "nu", "eta_measured", "nu_measured", "wrench_command", "thrust", "thrust_command",
    "sliding", "wrench_allocated", "allocation_attainable",
)  # fmt: skip


def _same_signals(a, b) -> None:
    for name in SIGNALS:
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


@pytest.mark.parametrize("chunk_ticks", [None, 7])
def test_the_added_stage_runs_and_its_outputs_are_read_back(scenario, shipped, chunk_ticks):
    signals = run(scenario, "smc", chunk_ticks=chunk_ticks, stages=WITH_COUNTER).signals
    n = signals.n_samples
    assert set(signals.diagnostics) == {"ticks_counted", "tick_time_s"}
    np.testing.assert_array_equal(signals.diagnostics["ticks_counted"], np.arange(1, n + 1))
    np.testing.assert_array_equal(signals.diagnostics["tick_time_s"], signals.time_s)
    _same_signals(signals, shipped)
    assert shipped.diagnostics == {}


def test_the_reference_loop_runs_the_added_stage_too(scenario) -> None:
    compiled = run(scenario, "smc", chunk_ticks=50, stages=WITH_COUNTER).signals
    reference = run(scenario, "smc", compiled=False, chunk_ticks=50, stages=WITH_COUNTER).signals
    for name in ("ticks_counted", "tick_time_s"):
        np.testing.assert_array_equal(reference.diagnostics[name], compiled.diagnostics[name])
    np.testing.assert_allclose(reference.eta, compiled.eta, rtol=0, atol=1e-9)


def test_streaming_sinks_get_the_added_stages_outputs(scenario) -> None:
    seen: list[np.ndarray] = []

    class Sink:
        def update(self, chunk) -> None:
            seen.append(chunk.diagnostics["ticks_counted"].copy())

    streamed = run_streaming(scenario, "smc", [Sink()], chunk_ticks=100, stages=WITH_COUNTER)
    np.testing.assert_array_equal(np.concatenate(seen), np.arange(1, streamed.grid.n_samples + 1))


def test_the_predicted_loop_types_hold_for_the_added_stage(scenario) -> None:
    """What ``runs.loop.kernel_needs`` would check in numba's cache is the real loop's key."""
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, "smc", simulator, WITH_COUNTER)
    schedule, slots = prepared.chunk_inputs(0, 10)
    loop = prepared.loop
    arguments = loop_arguments(
        simulator, prepared, schedule, slots, 0, 10, loop.allocate_records(),
        allocate_outputs(10), loop.allocate_diagnostics(10),
    )  # fmt: skip
    predicted = loop_argument_types(*loop_form(scenario), WITH_COUNTER)
    assert tuple(typeof(value) for value in arguments) == predicted


def test_the_generated_loop_calls_the_stages_in_the_lists_order() -> None:
    source = loop_of(WITH_COUNTER).source
    positions = []
    for stage in WITH_COUNTER:
        call = f"{stage.name}("
        positions.append(source.index(f"status = {call}" if stage.status else f"        {call}"))
    assert positions == sorted(positions)


@pytest.mark.parametrize(
    ("stage", "message"),
    [
        (Stage("record", count_ticks, ()), "already stage 'record'"),
        (Stage("counter", count_ticks, (), outputs={"tick": ()}), "already stage 'measure'"),
        (Stage("counter", count_ticks, (), records={"row": (1,)}), "already the loop"),
        (Stage("counter", count_ticks, (), slot="counter_slot"), "has no make_slot"),
        (Stage("count ticks", count_ticks, ()), "not a Python identifier"),
    ],
)
def test_a_stage_list_with_a_clash_is_refused(stage: Stage, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_stages((*STAGES, stage))
