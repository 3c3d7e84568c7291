"""The chunked run: signals independent of the chunk size, streaming metrics on closed loops,
the recording's spool, and recordings written in chunks.

The paper scenarios (all four controllers, both velocity readings, realistic sensing) are
checked streaming against whole in tests/results/test_paper_results.py, a 2-hour run in
tests/runs/loop/test_long_run.py; here the fault scenarios and the pieces of the chunked path.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import (
    CHUNK_TICKS,
    drive,
    make_simulator,
    prepare,
    run,
    run_streaming,
    time_grid,
)
from odin_sim.runs.metrics.run_metrics import compute_metrics
from odin_sim.runs.metrics.stream import RunMetrics
from odin_sim.runs.outputs.record_spool import OVERVIEW_ROWS, SPOOL_FIELDS, RecordSpool, record_rows
from odin_sim.runs.signals import SignalCollector, downsample_indices
from tests.support.metric_differences import metric_differences

SENSED_SINE = ("paper-sine-noise-sensed", ["duration_s=10", "current.window.start_s=2",
               "current.window.end_s=8", "current.window.ramp_s=1"])  # fmt: skip


def _drive(scenario, controller: str, sinks, chunk_ticks: int):
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, controller, simulator)
    built = [sink(prepared.grid) for sink in sinks]
    drive(scenario, simulator, prepared, built, None, True, chunk_ticks)
    return built


def test_signals_do_not_depend_on_the_chunk_size() -> None:
    """Sensed, noisy current, region controller: 3-tick (shorter than the IMU's 5-tick
    period), odd and whole-run chunks agree bit for bit in every signal (the inputs of each
    chunk continue the previous chunk's)."""
    scenario = load_scenario(*SENSED_SINE)
    whole = run(scenario, "region_stsmc", chunk_ticks=10**9).signals
    for chunk_ticks in (997, 3):
        pieces = run(scenario, "region_stsmc", chunk_ticks=chunk_ticks).signals
        for f in fields(whole):
            a, b = getattr(whole, f.name), getattr(pieces, f.name)
            if isinstance(a, np.ndarray):
                assert a.tobytes() == b.tobytes(), (chunk_ticks, f.name)
            elif f.name != "region":
                assert a == b or (a != a and b != b), (chunk_ticks, f.name)


FAULT_CASES = [
    ("paper-constant-fault", [], "stsmc"),
    ("paper-constant-fault", ["thrusters.allocator=box_qp"], "region_stsmc"),
    ("station-keeping-stuck", [], "smc"),
    ("station-keeping-stuck", ["thrusters.allocator=box_qp"], "region_stsmc"),
]


@pytest.mark.parametrize(("name", "overrides", "controller"), FAULT_CASES)
def test_fault_scenarios_stream_like_the_whole_run(name: str, overrides, controller) -> None:
    scenario = load_scenario(name, overrides)
    collector, metrics = _drive(
        scenario, controller, [SignalCollector, lambda g: RunMetrics(g, scenario.metrics)], 7300
    )
    whole = compute_metrics(collector.signals(), scenario.metrics)
    assert whole["fault_deviation_max_m"] is not None  # the fault happened inside the run
    assert not metric_differences(whole, metrics.result())


def test_run_streaming_reports_the_whole_run_metrics() -> None:
    """The entry point the CLI uses, at its own chunk size (3 chunks here)."""
    scenario = load_scenario("station-keeping", ["duration_s=120"])
    assert time_grid(scenario).n_samples > 2 * CHUNK_TICKS
    streamed = run_streaming(scenario, "stsmc")
    whole = compute_metrics(run(scenario, "stsmc").signals, scenario.metrics)
    assert streamed.controller == "stsmc" and streamed.grid == time_grid(scenario)
    assert not metric_differences(whole, streamed.metrics)


def test_the_survey_metrics_stream_like_the_whole_run_section() -> None:
    """The survey accumulator plugged into run_streaming: the whole-run section bit for bit."""
    from odin_sim.runs.metrics.survey import survey_section

    scenario = load_scenario("survey", ["duration_s=70"])  # lead-in and the first leg
    streamed = run_streaming(scenario, "stsmc", chunk_ticks=7300).metrics
    signals = run(scenario, "stsmc").signals
    whole = {**compute_metrics(signals, scenario.metrics), **survey_section(scenario, signals)}
    assert streamed["survey"]["per_leg"]["samples"][0] > 0
    assert streamed["survey"] == whole["survey"]
    assert not metric_differences(whole, streamed)


def test_the_spool_holds_the_recorded_rows_and_a_bounded_overview(tmp_path: Path) -> None:
    scenario = load_scenario(*SENSED_SINE)
    rate = 47.0  # not a divisor of 1 kHz: stride round(1000 / 47) = 21
    spool_path = tmp_path / "run.f64"
    collector, spool = _drive(
        scenario, "smc", [SignalCollector, lambda g: RecordSpool(spool_path, g, rate)], 3001
    )
    recorded = spool.close()
    signals = collector.signals()
    rows = downsample_indices(signals, rate)
    assert recorded.n_rows == rows.size and rows[1] == 21
    assert spool_path.stat().st_size == rows.size * 8 * sum(w for _, w in SPOOL_FIELDS)
    expected = record_rows(signals, rows)
    chunks = list(recorded.chunks(100))
    assert len(chunks) == -(-rows.size // 100)
    for name, _ in SPOOL_FIELDS:
        got = np.concatenate([getattr(c, name) for c in chunks])
        assert got.tobytes() == getattr(expected, name).tobytes(), name
    assert recorded.overview().time_s.tobytes() == expected.time_s.tobytes()  # ≤ OVERVIEW_ROWS
    recorded.remove()
    assert not spool_path.exists()


def test_a_long_runs_overview_is_thinned_to_its_bound(tmp_path: Path) -> None:
    scenario = load_scenario("station-keeping", ["duration_s=60", "record_rate_hz=1000",
                             "current.window.start_s=10", "current.window.end_s=40"])  # fmt: skip
    spool_path = tmp_path / "run.f64"
    [spool] = _drive(scenario, "smc", [lambda g: RecordSpool(spool_path, g, 1000.0)], 7000)
    recorded = spool.close()
    overview = recorded.overview()
    assert recorded.n_rows == 60_000 and 10_000 < overview.n_samples <= OVERVIEW_ROWS
    step = np.diff(overview.time_s)
    np.testing.assert_allclose(step, 0.003, rtol=1e-9)  # every 3rd recorded row, evenly


def _temporal_rows(path: Path) -> dict[str, int]:
    rows: dict[str, int] = {}
    for chunk in RrdReader(path).store().stream():
        if not chunk.is_static:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def test_a_recording_from_the_spool_equals_one_from_the_signals(tmp_path: Path) -> None:
    """Written chunk by chunk from the spool, or from the whole signals: the same rows."""
    import rerun as rr

    from odin_sim.runs.comparison import execute_run, recording_info
    from odin_sim.runs.outputs.recording import write_run_recording

    scenario = load_scenario("station-keeping", ["duration_s=130"])  # 6500 rows: 3 chunks
    outcome = execute_run(scenario, "region_stsmc", tmp_path / "spool.f64")
    info = recording_info(scenario, outcome)
    signals = run(scenario, "region_stsmc").signals
    rr.set_strict_mode(True)
    try:
        write_run_recording(tmp_path / "spooled.rrd", outcome.recorded, info)
        write_run_recording(tmp_path / "whole.rrd", signals, info)
    finally:
        rr.set_strict_mode(False)
    spooled = _temporal_rows(tmp_path / "spooled.rrd")
    whole = _temporal_rows(tmp_path / "whole.rrd")
    assert spooled == whole and spooled["/world/vehicle"] == 6500
    store = {p: RrdReader(tmp_path / p).store() for p in ("spooled.rrd", "whole.rrd")}
    assert set(store["spooled.rrd"].schema().entity_paths()) == set(
        store["whole.rrd"].schema().entity_paths()
    )
    sizes = [(tmp_path / p).stat().st_size for p in ("spooled.rrd", "whole.rrd")]
    assert abs(sizes[0] - sizes[1]) < 0.02 * sizes[1]


def test_recording_size_follows_the_recorded_samples_not_the_run_length(tmp_path: Path) -> None:
    """60 s at 20 Hz and 240 s at 5 Hz record the same number of samples (1200 rows per
    entity, exactly) and files of the same size, though one run has four times the steps:
    within 10 %, what the different values' compression gives (measured 5.5 %); one byte per
    simulated step would add 25 %. Four times the samples: about four times the size."""
    from odin_sim.runs import cli

    sizes = {}
    for duration, rate in ((60, 20), (240, 5), (240, 20)):
        out = tmp_path / f"{duration}-{rate}"
        argv = ["run", "station-keeping", "-c", "smc", "--out", str(out), "-q",
                "--set", f"duration_s={duration}", "--set", f"record_rate_hz={rate}",
                "--set", "current.window.start_s=10",
                "--set", "current.window.end_s=40"]  # fmt: skip
        assert cli.main(argv) == 0
        assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "smc.rrd"]
        sizes[duration, rate] = (out / "smc.rrd").stat().st_size
        rows = _temporal_rows(out / "smc.rrd")
        assert set(rows.values()) == {duration * rate}  # rows 0, s, 2s, ... of t < duration
    assert abs(sizes[60, 20] - sizes[240, 5]) < 0.10 * sizes[60, 20]
    assert 3.0 < sizes[240, 20] / sizes[60, 20] < 4.5
