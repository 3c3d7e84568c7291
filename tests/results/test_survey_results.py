"""End-to-end regression of the survey mission against the committed ``docs/results``.

``docs/results/missions/survey/metrics.json`` (``tools/survey_report.py``: ``odin-sim compare
survey``, the four controllers over the whole 4760 s lawnmower mission under the M2 tide) is
rerun here as ``odin-sim`` runs it, streamed (``runs.loop.closed_loop.run_streaming``: bounded
memory, the survey's cross-track and energy figures included), every controller in one of two
worker processes, and every number compared with the tolerances of
``tests/results/test_paper_results.py`` (bit-identical on this machine; relative 1e-6 allows another
machine's libm). A deliberate change: regenerate with ``python tools/survey_report.py``.
"""

from __future__ import annotations

import json
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import pytest

from tests.support.metric_differences import committed_differences
from tests.support.paths import REPO

COMMITTED = REPO / "docs/results/missions/survey/metrics.json"
REGENERATE = "if the change is deliberate, regenerate with `python tools/survey_report.py`"


def _streamed_metrics(job: tuple[str, list[str], str]) -> dict:
    """Worker: one controller on the scenario with overrides, streamed; its metrics."""
    from odin_sim.runs.config.scenario import load_scenario
    from odin_sim.runs.loop.closed_loop import run_streaming

    scenario_name, overrides, controller = job
    return run_streaming(load_scenario(scenario_name, overrides), controller).metrics


@pytest.fixture(scope="module")
def committed() -> dict:
    return json.loads(COMMITTED.read_text())


@pytest.fixture(scope="module")
def fresh(committed: dict) -> dict[str, dict]:
    controllers = list(committed["runs"])
    jobs = [(committed["scenario"], list(committed["meta"]["overrides"]), c) for c in controllers]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        return dict(zip(controllers, pool.map(_streamed_metrics, jobs), strict=True))


def test_the_committed_survey_holds_the_four_controllers_and_the_whole_mission(
    committed: dict,
) -> None:
    assert committed["scenario"] == "survey"
    assert set(committed["runs"]) == {"smc", "fuzzy_smc", "stsmc", "region_stsmc"}
    for metrics in committed["runs"].values():
        assert committed["meta"]["duration_s"] == 4760.0
        assert 4760.0 - 1e-3 - 1e-9 <= metrics["duration_s"] <= 4760.0  # the last tick [s]
        assert metrics["survey"]["legs"] == 11
        assert len(metrics["survey"]["per_leg"]["cross_track_rms_m"]) == 11


@pytest.mark.parametrize("controller", ["smc", "fuzzy_smc", "stsmc", "region_stsmc"])
def test_the_survey_reproduces_the_committed_metrics(
    committed: dict, fresh: dict, controller: str
) -> None:
    differences = committed_differences(committed["runs"][controller], fresh[controller], "metrics")
    assert not differences, (
        f"{COMMITTED.relative_to(COMMITTED.parents[3])}, {controller}: {len(differences)} "
        f"figure(s) changed ({REGENERATE}):\n  " + "\n  ".join(differences[:15])
    )
