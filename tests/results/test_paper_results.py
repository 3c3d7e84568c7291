"""End-to-end regression of the paper comparisons against the committed ``docs/results``.

Every ``docs/results/*/metrics.json`` (the four cases under both velocity readings, the
region controller with the printed Eq. 21, and the four cases with realistic sensing) is
rerun here from its own ``scenario`` and ``meta.overrides``, every controller it holds, full
length, and every number of its metrics compared. Runs go to two worker processes (the
machine has two cores); 36 paper-length runs of about 1.5–2 s each.

Each run is one simulation in chunks of 7.3 s (7300 ticks: boundaries fall inside the
window, the ramps and the convergence) whose chunks go both to a collector of the whole
signals and to the streaming metrics (``runs.metrics.stream``, what ``odin-sim`` reports):
``compute_metrics`` of the whole signals is compared with the committed figures, and the
streaming metrics with ``compute_metrics`` — bit for bit for maxima, counts and crossing
times, 1e-12 relative for sums (tests/runs/metrics/test_metric_stream.py) — and with the
committed ones.

Tolerance: the runs are deterministic (same seed, same code, same machine: bit-identical, which
was checked by running this file twice), but another machine's libm or CPU may round
transcendental functions differently, and a closed loop amplifies a last-bit difference
somewhat over 270 s. A relative 1e-6 (absolute 1e-9 for values near zero, and one sample,
1 ms, for times that are threshold crossings) allows for that; a changed law, gain or metric
moves these figures by far more. A deliberate change: regenerate with
``python tools/report.py`` and commit the new ``docs/results``.
"""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from tests.support.metric_differences import committed_differences, metric_differences
from tests.support.paths import REPO

RESULTS = REPO / "docs" / "results"
REGENERATE = "if the change is deliberate, regenerate with `python tools/report.py`"


def _committed() -> list[tuple[str, str, dict]]:
    """(folder, controller, committed metrics) for every run of every results folder."""
    cases = []
    for path in sorted(RESULTS.glob("*/metrics.json")):
        data = json.loads(path.read_text())
        for controller, metrics in data["runs"].items():
            cases.append((path.parent.name, controller, metrics))
    return cases


STREAM_CHUNK_TICKS = 7300
"""Ticks per chunk of the runs here: 7.3 s at 1 kHz, an odd size against the scenario's times."""


def _metrics_of(job: tuple[str, list[str], str]) -> tuple[dict, dict]:
    """Worker: run one controller on a shipped scenario with overrides, in chunks; its
    metrics from the whole signals (compute_metrics) and streamed (RunMetrics)."""
    from odin_sim.runs.config.scenario import load_scenario
    from odin_sim.runs.loop.closed_loop import drive, make_simulator, prepare
    from odin_sim.runs.metrics.run_metrics import compute_metrics
    from odin_sim.runs.metrics.stream import RunMetrics
    from odin_sim.runs.signals import SignalCollector

    scenario_name, overrides, controller = job
    scenario = load_scenario(scenario_name, overrides)
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, controller, simulator)
    collector, stream = SignalCollector(prepared.grid), RunMetrics(prepared.grid, scenario.metrics)
    drive(scenario, simulator, prepared, [collector, stream], None, True, STREAM_CHUNK_TICKS)
    return compute_metrics(collector.signals(), scenario.metrics), stream.result()


@pytest.fixture(scope="module")
def fresh_metrics() -> dict[tuple[str, str], dict]:
    jobs, keys = [], []
    for path in sorted(RESULTS.glob("*/metrics.json")):
        data = json.loads(path.read_text())
        for controller in data["runs"]:
            jobs.append((data["scenario"], list(data["meta"]["overrides"]), controller))
            keys.append((path.parent.name, controller))
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        return dict(zip(keys, pool.map(_metrics_of, jobs), strict=True))


def test_every_committed_comparison_is_there() -> None:
    """tools/report.py's comparisons (4 cases, and λ_p = 1), and the sensed comparisons."""
    folders = {folder for folder, _, _ in _committed()}
    expected = {f"paper-{case}-{feedback}{suffix}" for case in ("constant", "sine-noise")
                for feedback in ("water", "ground") for suffix in ("", "-lam_p1")}  # fmt: skip
    expected |= {f"paper-{case}-sensed-{feedback}" for case in ("constant", "sine-noise")
                 for feedback in ("water", "ground")}  # fmt: skip
    assert folders == expected
    assert len(_committed()) == 4 * 4 + 4 + 4 * 4


@pytest.mark.parametrize(
    ("folder", "controller", "committed"),
    _committed(),
    ids=[f"{folder}-{controller}" for folder, controller, _ in _committed()],
)
def test_paper_comparison_reproduces_the_committed_metrics(
    fresh_metrics: dict, folder: str, controller: str, committed: dict
) -> None:
    whole, streamed = fresh_metrics[(folder, controller)]
    for label, fresh in (("whole signals", whole), ("streamed", streamed)):
        differences = committed_differences(committed, fresh, "metrics")
        assert not differences, (
            f"docs/results/{folder}/metrics.json, {controller} ({label}): {len(differences)} "
            f"figure(s) changed ({REGENERATE}):\n  " + "\n  ".join(differences[:15])
        )


@pytest.mark.parametrize(
    ("folder", "controller"),
    [(folder, controller) for folder, controller, _ in _committed()],
    ids=[f"{folder}-{controller}" for folder, controller, _ in _committed()],
)
def test_streamed_metrics_equal_the_whole_run_metrics(
    fresh_metrics: dict, folder: str, controller: str
) -> None:
    whole, streamed = fresh_metrics[(folder, controller)]
    differences = metric_differences(whole, streamed)
    assert not differences, "\n  ".join(differences[:15])
