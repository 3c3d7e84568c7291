"""A tick cut in two (runs.loop.driver.split_loop, as the Gymnasium envs run it) is the whole tick.

The two parts called one after the other at every row, on the same records and slots, write
signals bit-identical to the compiled chunk loop's, with ideal and with realistic sensing; a
cut at a stage the list does not have is refused, naming the stages.
"""

from __future__ import annotations

import numpy as np
import pytest

from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.driver import closed_loop_chunk, loop_arguments, split_loop
from odin_sim.runs.loop.records import LoopOutputs, allocate_outputs
from odin_sim.runs.loop.run import make_simulator, prepare

SHORT = [
    "duration_s=0.3", "current.window.start_s=0.05", "current.window.end_s=0.25",
    "current.window.ramp_s=0.05",
]  # fmt: skip


def _signals(overrides: list[str], after: str | None) -> LoopOutputs:
    """The signal rows of a short run of ``smc``: the chunk loop whole (``after`` None), or
    the two parts of :func:`split_loop` after the stage ``after``, row by row."""
    scenario = load_scenario("station-keeping", [*SHORT, *overrides])
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, "smc", simulator)
    n = prepared.grid.n_samples
    schedule, slots = prepared.chunk_inputs(0, n)
    records, out = prepared.loop.allocate_records(), allocate_outputs(n)
    arguments = loop_arguments(simulator, prepared, schedule, slots, 0, n, records, out)
    if after is None:
        assert closed_loop_chunk(*arguments) == (0, -1)
        return out
    kernel, slots, mj, plant, schedule = arguments[:5]
    parts = [part.compiled for part in split_loop(after)]
    for row in range(n):
        for part in parts:
            status, _ = part(kernel, slots, mj, plant, schedule, row, 1, records, out, ())
            assert status == 0
    return out


@pytest.mark.parametrize("overrides", [[], ["sensing.mode=realistic"]], ids=["ideal", "sensed"])
def test_the_two_parts_of_a_split_tick_are_the_whole_tick_bit_for_bit(overrides) -> None:
    whole = _signals(overrides, None)
    split = _signals(overrides, "reference")
    assert np.any(whole.thrust != 0.0)  # the run did something to compare
    for name, array in whole._asdict().items():
        assert np.array_equal(array, getattr(split, name)), name


def test_a_cut_at_an_unknown_stage_names_the_stages() -> None:
    with pytest.raises(ValueError, match=r"no stage named 'nowhere' \(stages: true_state, "):
        split_loop("nowhere")
