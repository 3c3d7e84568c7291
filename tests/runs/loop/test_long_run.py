"""A 2-hour run: the streaming metrics equal the whole-run metrics over 7.2 million samples.

One simulation (paper-sine-noise, region controller, 7200 s at 1 kHz: about 40–60 s of CPU)
whose chunks go both to the streaming metrics and to a collector of the signals
compute_metrics reads. Over this many samples and chunks (986 chunks of 7.3 s) the sums
carried across boundaries, the decimated two-norm indices far from the section start, and
the crossing times late in the run are the ones that could drift; they must equal the
definition as on the paper runs (bit for bit, or 1e-12 relative for sums).

Memory: the collector keeps only the five arrays compute_metrics reads for these figures
(time, position error, realized wrench, thrusts and commands: 26 columns, 1.5 GB), the
estimate and allocation fields are left out of both sides (they are compared on the paper
and fault runs), and the other arrays are zero-width. Marked ``long`` (CI runs it; deselect
with ``-m "not long"`` when iterating).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import drive, make_simulator, prepare
from odin_sim.runs.metrics.run_metrics import compute_metrics
from odin_sim.runs.metrics.stream import RunMetrics
from odin_sim.runs.signals import RunSignals, SignalCollector
from tests.support.metric_differences import metric_differences

TWO_HOURS = [
    "duration_s=7200",
    "current.window.start_s=600",
    "current.window.end_s=6600",
    "current.window.ramp_s=30",
]


class _WhatMetricsRead:
    """Pass each chunk on with only the arrays the compared figures read."""

    def __init__(self, *sinks) -> None:
        self._sinks = sinks

    def update(self, chunk: RunSignals) -> None:
        empty = np.empty((chunk.n_samples, 0))
        slim = dataclasses.replace(
            chunk, eta=empty, nu=empty, position_desired=empty, wrench_command=empty,
            current=empty, sliding=empty, eta_measured=None, nu_measured=None,
            wrench_allocated=None, allocation_attainable=None, nu_measured_truth=None,
        )  # fmt: skip
        for sink in self._sinks:
            sink.update(slim)


@pytest.mark.long
def test_two_hour_run_streams_the_whole_run_metrics() -> None:
    scenario = load_scenario("paper-sine-noise", TWO_HOURS)
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, "region_stsmc", simulator)
    assert prepared.grid.n_samples == 7_200_000
    collector, stream = SignalCollector(prepared.grid), RunMetrics(prepared.grid, scenario.metrics)
    drive(scenario, simulator, prepared, [_WhatMetricsRead(collector, stream)], None, True, 7300)
    streamed = stream.result()
    whole = compute_metrics(collector.signals(), scenario.metrics)
    del collector
    assert whole["n_samples"] == 6_000_001 and whole["whole_run"]["norm_sample_count"] == 72_000
    assert not metric_differences(whole, streamed)
