"""Campaign files and their expansion: validation, seeds from SeedSequence, Latin hypercube,
overrides, and the statistics and storage helpers of ``odin-sim sweep`` (no cluster here)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from odin_sim.runs.config.campaign import (
    CampaignError,
    campaign_names,
    derived_seed,
    load_campaign,
    toml_value,
)
from odin_sim.runs.sweep.stats import bootstrap_ci, pareto_front, summarize
from odin_sim.runs.sweep.store import PartialStore
from odin_sim.runs.sweep.task import flatten_metrics

BASE = """
scenario = "station-keeping"
controllers = ["stsmc", "region_stsmc"]
seeds = { start = 3, count = 4 }
seed = 11
[set]
duration_s = 4.0
"current.window.start_s" = 1.0
"current.window.end_s" = 3.0
[grid]
"current.window.ramp_s" = [0.2, 0.5]
velocity_feedback = ["water", "ground"]
[sample]
n = 5
"current.velocity_mps" = { direction = 0.1 }
"thrusters.max_thrust_N" = { uniform = [30.0, 60.0] }
"""


def write(tmp_path: Path, text: str, name: str = "camp.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_expansion_is_the_full_product_with_unique_keys(tmp_path: Path):
    campaign = load_campaign(write(tmp_path, BASE))
    tasks = list(campaign.tasks())
    assert len(tasks) == campaign.size() == 2 * 4 * (2 * 2) * 5
    assert len({t.key for t in tasks}) == len(tasks)
    assert [t.index for t in tasks] == list(range(len(tasks)))
    first = tasks[0]
    assert first.columns["controller"] == "stsmc" and first.columns["seed"] == 3
    assert 'velocity_feedback="water"' in first.overrides
    assert "current.window.ramp_s=0.2" in first.overrides and "duration_s=4.0" in first.overrides
    assert first.overrides[-1] == f"seed={derived_seed(11, 3)}"


def test_run_seed_is_seedsequence_of_campaign_seed_and_seed_value(tmp_path: Path):
    campaign = load_campaign(write(tmp_path, BASE))
    for task in campaign.tasks():
        s = task.columns["seed"]
        expected = np.random.SeedSequence(11, spawn_key=(s, 0)).generate_state(1, np.uint32)[0]
        assert task.columns["run_seed"] == int(expected)
    seeds = {t.columns["seed"]: t.columns["run_seed"] for t in campaign.tasks()}
    assert len(set(seeds.values())) == len(seeds)  # each seed value its own realization
    other = load_campaign(write(tmp_path, BASE.replace("seed = 11", "seed = 12"), "b.toml"))
    assert {t.columns["run_seed"] for t in other.tasks()}.isdisjoint(seeds.values())


def test_controllers_and_grid_share_a_seeds_draws(tmp_path: Path):
    """Common random numbers: a seed value's sampled values do not depend on the rest."""
    campaign = load_campaign(write(tmp_path, BASE))
    by_draw: dict[tuple, set] = {}
    for t in campaign.tasks():
        value = (t.columns["current.velocity_mps"], t.columns["thrusters.max_thrust_N"])
        by_draw.setdefault((t.columns["seed"], t.columns["sample"]), set()).add(repr(value))
    assert all(len(v) == 1 for v in by_draw.values())
    # and one seed's design is the same whatever other seeds the campaign lists
    fewer = load_campaign(
        write(tmp_path, BASE.replace("start = 3, count = 4", "start = 5, count = 1"), "c.toml")
    )
    assert np.array_equal(fewer.design(5), campaign.design(5))


def test_latin_hypercube_has_one_point_per_stratum(tmp_path: Path):
    text = BASE.replace("n = 5", "n = 40")
    campaign = load_campaign(write(tmp_path, text))
    design = campaign.design(3)
    assert design.shape == (40, 3)  # direction: 2 dims, uniform scalar: 1
    for column in design.T:
        strata = np.floor(column * 40).astype(int)
        assert sorted(strata) == list(range(40))


def test_sampled_values_respect_their_distribution(tmp_path: Path):
    text = BASE + '"current.window.ramp_s" = { uniform = [0.1, 0.2] }\n'
    text = text.replace('"current.window.ramp_s" = [0.2, 0.5]\n', "")
    text = text.replace("{ direction = 0.1 }", "{ speed = [0.02, 0.2] }")
    campaign = load_campaign(write(tmp_path, text))
    for t in campaign.tasks():
        norm = float(np.linalg.norm(t.columns["current.velocity_mps"]))
        assert 0.02 - 1e-12 <= norm <= 0.2 + 1e-12
        assert 30.0 <= t.columns["thrusters.max_thrust_N"] <= 60.0
        assert 0.1 <= t.columns["current.window.ramp_s"] <= 0.2
    directions = load_campaign(write(tmp_path, BASE, "d.toml"))
    for t in directions.tasks():
        assert math.isclose(float(np.linalg.norm(t.columns["current.velocity_mps"])), 0.1)


def test_only_restricts_a_sampled_key_and_collapses_the_draws(tmp_path: Path):
    text = """
scenario = ["paper-constant", "paper-sine-noise"]
controllers = ["smc"]
seeds = [0, 1]
[sample]
n = 3
"current.velocity_mps" = { direction = 0.05, only = ["paper-constant"] }
"""
    tasks = list(load_campaign(write(tmp_path, text)).tasks())
    constant = [t for t in tasks if t.columns["scenario"] == "paper-constant"]
    sine = [t for t in tasks if t.columns["scenario"] == "paper-sine-noise"]
    assert len(constant) == 2 * 3 and len(sine) == 2
    assert all(t.columns["current.velocity_mps"] is None for t in sine)
    assert all(not any(o.startswith("current.velocity_mps") for o in t.overrides) for t in sine)


@pytest.mark.parametrize(
    "value",
    [
        0.1,
        1e-300,
        123456789.123,
        -0.0,
        3,
        True,
        "water",
        'a "quoted" \\ text',
        "control\ncharacters\x00\x1f\x7f and a\ttab",
        [0.1, -2.0, 3.5],
        math.inf,
        -math.inf,
    ],
)
def test_toml_literals_read_back_equal(value):
    assert tomllib.loads(f"v = {toml_value(value)}")["v"] == value


def test_shipped_campaigns_load():
    names = campaign_names()
    assert {"paper-monte-carlo", "current-envelope", "paper-sensitivity"} <= set(names)
    sizes = {n: load_campaign(n).size() for n in names}
    assert sizes["paper-monte-carlo"] == 2 * 4 * 2 * 50


BAD = [
    ("controllers = [\"stsmc\", \"region_stsmc\"]", "controllers = [\"nope\"]",
     "camp.toml: controllers: unknown controller 'nope' (expected one of: smc"),
    ("seeds = { start = 3, count = 4 }", "seeds = { start = 3, count = 0 }",
     "camp.toml: seeds.count: expected an integer >= 1"),
    ("seeds = { start = 3, count = 4 }", "seeds = [1, 1]", "camp.toml: seeds: expected each"),
    ("seed = 11", "seed = -1", "camp.toml: seed: expected an integer >= 0"),
    ("velocity_feedback = [\"water\", \"ground\"]", "velocity_feedback = [\"water\", 1]",
     "camp.toml: grid.velocity_feedback: expected values of one type"),
    ("velocity_feedback = [\"water\", \"ground\"]", "velocity_feedback = [\"water\", \"air\"]",
     "camp.toml: grid.velocity_feedback: gives an invalid scenario at"),
    ("n = 5", "n = 0", "camp.toml: sample.n: expected an integer >= 1"),
    ("{ uniform = [30.0, 60.0] }", "{ uniform = [60.0, 30.0] }",
     "camp.toml: sample.thrusters.max_thrust_N.uniform: expected lo <= hi"),
    ("{ uniform = [30.0, 60.0] }", "{ uniform = [-30.0, 60.0] }",
     "camp.toml: sample.thrusters.max_thrust_N: gives an invalid scenario"),
    ("{ uniform = [30.0, 60.0] }", "{ normal = [30.0, 60.0] }",
     "camp.toml: sample.thrusters.max_thrust_N: expected exactly one of uniform"),
    ("duration_s = 4.0", "duration_s = 4.0\nseed = 3", "camp.toml: set.seed: is set by"),
    ("duration_s = 4.0", "duration_s = 4.0\nbogus = 1", "camp.toml: set.bogus: gives an invalid"),
    ("duration_s = 4.0", "duration_s = 4.0\nvelocity_feedback = \"water\"",
     "camp.toml: grid.velocity_feedback: expected a key in one section only"),
    ("scenario = \"station-keeping\"", "scenario = \"nowhere\"", "camp.toml: scenario: unknown"),
    ("scenario = \"station-keeping\"", "", "camp.toml: scenario: missing (required)"),
    ("seed = 11", "seed = 11\nwhatever = 2", "camp.toml: whatever: unknown key"),
    ("[grid]", "[grid", "camp.toml: invalid TOML"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "message"), BAD, ids=[b[2] for b in BAD])
def test_bad_campaign_files_name_file_field_and_expectation(tmp_path: Path, old, new, message):
    assert old in BASE
    with pytest.raises(CampaignError) as info:
        load_campaign(write(tmp_path, BASE.replace(old, new, 1)))
    text = str(info.value)
    assert "\n" not in text and message in text, text
    assert text.startswith(str(tmp_path / "camp.toml"))


def test_bootstrap_interval_covers_the_mean_with_the_normal_width():
    rng = np.random.default_rng(1)
    values = rng.normal(10.0, 2.0, 400)
    low, high = bootstrap_ci(values, np.random.default_rng(2))
    assert low < values.mean() < high
    expected = 2 * 1.96 * values.std(ddof=1) / math.sqrt(values.size)
    assert 0.85 < (high - low) / expected < 1.15
    again = bootstrap_ci(values, np.random.default_rng(2))
    assert again == (low, high)


def test_pareto_front_equals_brute_force():
    rng = np.random.default_rng(3)
    x, y = rng.random(200), rng.random(200)
    front = set(pareto_front(x, y).tolist())
    dominated = {
        i for i in range(200) for j in range(200)
        if x[j] <= x[i] and y[j] <= y[i] and (x[j] < x[i] or y[j] < y[i])
    }  # fmt: skip
    assert front == set(range(200)) - dominated


def test_summary_counts_and_groups_by_controller_and_condition():
    rows = [
        {"controller": c, "k": k, "status": s, "metrics.max_error_m": v}
        for c, k, s, v in [
            ("a", 1.0, "ok", 1.0), ("a", 1.0, "ok", 3.0), ("a", 2.0, "error", None),
            ("b", 1.0, "ok", 5.0), ("b", 2.0, "unstable", None), ("b", 2.0, "ok", 7.0),
        ]
    ]  # fmt: skip
    summary = summarize(pa.Table.from_pylist(rows), ["a", "b"], ["k"], seed=0)
    got = {(g["controller"], g["condition"]["k"]): g for g in summary["groups"]}
    assert summary["runs"] == 6 and summary["failed"] == 2
    assert got[("a", 1.0)]["metrics"]["metrics.max_error_m"]["mean"] == 2.0
    assert got[("a", 1.0)]["metrics"]["metrics.max_error_m"]["median"] == 2.0
    assert got[("a", 2.0)]["metrics"]["metrics.max_error_m"]["count"] == 0
    assert got[("b", 2.0)]["failed"] == 1 and got[("b", 2.0)]["runs"] == 2


def test_a_survey_campaign_summarizes_the_survey_figures_and_a_paper_one_does_not():
    paper = [{"controller": "a", "status": "ok", "metrics.max_error_m": 1.0}]
    survey = [
        {**paper[0], "metrics.survey.energy_per_km_J": e, "metrics.survey.cross_track_rms_m": x}
        for e, x in ((6.0e4, 0.02), (8.0e4, 0.04))
    ]
    plain = summarize(pa.Table.from_pylist(paper), ["a"], [], seed=0)
    flown = summarize(pa.Table.from_pylist(survey), ["a"], [], seed=0)
    assert not any(m.startswith("metrics.survey.") for m in plain["units"])
    assert flown["units"]["metrics.survey.energy_per_km_J"] == "J/km"
    energy = flown["groups"][0]["metrics"]["metrics.survey.energy_per_km_J"]
    assert energy["count"] == 2 and energy["mean"] == 7.0e4
    assert flown["groups"][0]["metrics"]["metrics.survey.cross_track_rms_m"]["median"] == 0.03


def test_flattened_metrics_keep_every_leaf_but_the_duplicate_section():
    metrics = {
        "max_error_m": 1.0,
        "whole_run": {"max_error_m": 2.0, "axis": {"x": 3.0}},
        "perturbation": {"max_error_m": 1.0},
        "window": [1, 2],
    }
    assert flatten_metrics(metrics) == {
        "metrics.max_error_m": 1.0,
        "metrics.whole_run.max_error_m": 2.0,
        "metrics.whole_run.axis.x": 3.0,
        "metrics.window": [1.0, 2.0],
    }


def test_stored_rows_are_read_once_per_run_key(tmp_path: Path):
    campaign = load_campaign(write(tmp_path, BASE))
    store = PartialStore.open(tmp_path / "out", campaign, 3, resume=False)
    row = {"run": "a", "index": 1, "controller": "stsmc", "status": "ok", "metrics.x": 1.0}
    store.write_part([row, {**row, "run": "b", "index": 0, "metrics.x": None}])
    store.write_part([{**row, "metrics.x": 2.0}])  # a duplicated completion of "a"
    table = store.read_all(["controller"])
    assert table.column("run").to_pylist() == ["b", "a"]
    assert table.column("metrics.x").to_pylist() == [None, 1.0]
    assert store.done_keys() == {"a", "b"}


def test_resume_refuses_a_changed_campaign_file_and_writes_nothing(tmp_path: Path):
    from odin_sim.runs.errors import UserError

    campaign = load_campaign(write(tmp_path, BASE))
    PartialStore.open(tmp_path / "out", campaign, 3, resume=False)
    before = sorted(p.name for p in (tmp_path / "out").rglob("*"))
    with pytest.raises(UserError, match="holds a partial campaign"):
        PartialStore.open(tmp_path / "out", campaign, 3, resume=False)
    PartialStore.open(tmp_path / "out", campaign, 3, resume=True)  # the same file: fine
    changed = load_campaign(write(tmp_path, BASE.replace("seed = 11", "seed = 12")))
    with pytest.raises(UserError, match="the campaign file changed since the partial run"):
        PartialStore.open(tmp_path / "out", changed, 3, resume=True)
    assert sorted(p.name for p in (tmp_path / "out").rglob("*")) == before
