"""odin-sim's Python API: scenarios, the closed-loop runner, metrics, comparisons, campaigns
and tunings (the ``odin-sim`` CLI is ``runs.cli``, a thin layer over these).

Every name below is imported on first use (PEP 562 ``__getattr__``), so that ``import
odin_sim.runs`` stays cheap::

    from odin_sim import runs

    scenario = runs.load_scenario("paper-constant")
    result = runs.run(scenario, "stsmc")  # one run in memory: signals and metrics
    comparison = runs.compare("paper-constant", out="out/constant", jobs=2)  # odin-sim compare
    one = runs.record_run("paper-constant", "smc", out="out/smc")  # odin-sim run
    campaign = runs.sweep_campaign("paper-monte-carlo", out="out/mc")  # odin-sim sweep
    tuning = runs.tune_gains("stsmc", out="out/tune-stsmc")  # odin-sim tune

``sweep_campaign`` and ``tune_gains`` are not named ``sweep`` and ``tune``: those are the
subpackages ``runs.sweep`` and ``runs.tune``, which an attribute of this package cannot also
be.
"""

from __future__ import annotations

import importlib
from typing import Any

EXPORTS: dict[str, str] = {
    # scenarios
    "Scenario": "odin_sim.runs.config.scenario",
    "ScenarioError": "odin_sim.runs.config.scenario",
    "load_scenario": "odin_sim.runs.config.scenario",
    "scenario_names": "odin_sim.runs.config.scenario",
    # one run in memory
    "RunResult": "odin_sim.runs.loop.closed_loop",
    "run": "odin_sim.runs.loop.closed_loop",
    "run_streaming": "odin_sim.runs.loop.closed_loop",
    "time_grid": "odin_sim.runs.loop.closed_loop",
    "compute_metrics": "odin_sim.runs.metrics.run_metrics",
    "comparison_table": "odin_sim.runs.metrics.run_metrics",
    "RecordSpool": "odin_sim.runs.outputs.record_spool",
    # odin-sim run / compare
    "Comparison": "odin_sim.runs.comparison",
    "RunOutcome": "odin_sim.runs.comparison",
    "compare": "odin_sim.runs.comparison",
    "compare_many": "odin_sim.runs.comparison",
    "record_run": "odin_sim.runs.comparison",
    "resolve_controllers": "odin_sim.runs.comparison",
    # odin-sim sweep / tune
    "Campaign": "odin_sim.runs.config.campaign",
    "load_campaign": "odin_sim.runs.config.campaign",
    "SweepOutcome": "odin_sim.runs.sweep.api",
    "sweep_campaign": "odin_sim.runs.sweep.api",
    "sweep_summary_table": "odin_sim.runs.sweep.stats:summary_table",
    "Tuning": "odin_sim.runs.config.tuning",
    "load_tuning": "odin_sim.runs.config.tuning",
    "TuneOutcome": "odin_sim.runs.tune.api",
    "tune_gains": "odin_sim.runs.tune.api",
    # errors
    "UserError": "odin_sim.runs.errors",
    "RunFailedError": "odin_sim.runs.errors",
    "SimulationUnstableError": "odin_sim.runs.errors",
    "ResumableStop": "odin_sim.runs.stopping",
}
"""Public name -> the module that defines it (``module:name`` when it is named differently
there), imported when the name is first used."""

__all__ = sorted(EXPORTS)


def __getattr__(name: str) -> Any:
    where = EXPORTS.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, _, attribute = where.partition(":")
    value = getattr(importlib.import_module(module), attribute or name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *EXPORTS})
