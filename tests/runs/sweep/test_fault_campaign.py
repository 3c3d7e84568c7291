"""Fault entries as override keys and campaign axes: ``faults.<i>.<field>`` (``faults.0.at_s``).

The key addresses entry i of the scenario's ``[[faults]]`` (counted from 0, like the loader's
``faults[0].at_s``); one past the last entry appends one. The values are checked by the
scenario's own fault rules (``runs.config.faults``), from ``--set``, from an overrides file
and from a campaign's ``[set]``/``[grid]`` alike. Last, a tiny fault campaign (2 thrusters ×
1 onset × 1 controller × 2 allocators, 4 s simulated each) through ``odin-sim sweep`` on a
1-worker cluster: the rows carry the fault columns with the asked values, and the fault acted.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from odin_sim.runs import cli
from odin_sim.runs.config.campaign import CampaignError, load_campaign
from odin_sim.runs.config.overrides import read_overrides_file
from odin_sim.runs.config.scenario import SCENARIO_DIR, dotted_key, load_scenario
from odin_sim.runs.loop.closed_loop import run
from odin_sim.runs.metrics.run_metrics import compute_metrics
from odin_sim.runs.sweep.task import flatten_metrics

FAULT_SCENARIO = "paper-constant-fault"  # one entry: thruster 1 dead at 150 s, known at +0.5 s


# --------------------------------------------------------------------------- the key


def test_an_entry_field_replaces_only_that_field():
    fault = load_scenario(FAULT_SCENARIO, ["faults.0.thruster=6", "faults.0.at_s=60.0"])
    (entry,) = fault.faults.faults
    assert (entry.thruster, entry.kind, entry.at_s) == (6, "dead", 60.0)
    assert entry.detected_after_s == 0.5  # the file's, untouched
    assert load_scenario(FAULT_SCENARIO).faults.faults[0].thruster == 1  # the file is untouched


def test_one_past_the_last_entry_appends_one_and_an_absent_list_is_created():
    second = [
        "faults.1.thruster=5", 'faults.1.kind="stuck"', "faults.1.value_N=10.0",
        "faults.1.at_s=20.0", 'faults.1.detected_after_s="never"',
    ]  # fmt: skip
    faults = load_scenario(FAULT_SCENARIO, second).faults.faults
    assert [(f.thruster, f.kind, f.value) for f in faults] == [(1, "dead", 0.0), (5, "stuck", 10.0)]
    assert faults[1].detected_after_s == np.inf
    first = ["faults.0.thruster=3", "faults.0.kind=reversed", "faults.0.at_s=1.0",
             "faults.0.detected_after_s=0"]  # fmt: skip
    (entry,) = load_scenario("paper-constant", first).faults.faults  # a scenario without faults
    assert (entry.thruster, entry.kind, entry.at_s) == (3, "reversed", 1.0)


def test_the_allocator_is_a_key_like_any_other():
    scenario = load_scenario(FAULT_SCENARIO, ["thrusters.allocator=box_qp"])
    assert scenario.faults.allocator == "box_qp"


def test_dotted_key_is_the_inverse_of_the_loaders_field_names():
    assert dotted_key("faults[0].at_s") == "faults.0.at_s"
    assert dotted_key("faults[12]") == "faults.12"
    assert dotted_key("current.window.ramp_s") == "current.window.ramp_s"


BAD_KEYS = [
    ("faults.0.thruster=9", "faults[0].thruster: expected an integer 1–8, got 9 (from --set)"),
    ("faults.0.thruster=2.0", "faults[0].thruster: expected an integer 1–8, got 2.0 (from --set)"),
    ("faults.0.at_s=270.0",
     "faults[0].at_s: expected a time >= 0 s and < duration_s = 270 s, got 270.0 (from --set)"),
    ("faults.0.kind=melted", 'faults[0].kind: expected one of "dead" | "stuck"'),
    ("faults.0.detected_after_s=-1",
     'faults[0].detected_after_s: expected a delay >= 0 s or "never"'),
    ("faults.0.kind=stuck", "faults[0].value_N: missing (required)"),
    ("faults.0.efficiency=0.5", 'faults[0].efficiency: unknown key for kind "dead"'),
    ("faults.2.at_s=1.0", "faults[2]: --set 'faults.2.at_s=1.0': expected an entry index 0–1 "
     "after faults (an array of 1 table, counted from 0; 1 appends one), got '2'"),
    ("faults.at_s=1.0", "faults: --set 'faults.at_s=1.0': expected an entry index 0–1"),
    ("faults.1.thruster=1",  # a new entry is checked whole, and it came from --set
     'faults[1].kind: expected one of "dead" | "stuck" | "degraded" | "reversed", got nothing '
     "(None) (from --set)"),
    ("current.velocity_mps.0=0.1",
     "current.velocity_mps: --set 'current.velocity_mps.0=0.1': current.velocity_mps is "
     "[0.05, 0.05, 0.05] (an array), not a table or an array of tables"),
]  # fmt: skip


@pytest.mark.parametrize(("override", "expected"), BAD_KEYS, ids=[b[0] for b in BAD_KEYS])
def test_bad_fault_keys_exit_2_with_one_line_and_write_nothing(
    override: str, expected: str, tmp_path: Path, user_error
) -> None:
    out = tmp_path / "out"
    argv = ["run", FAULT_SCENARIO, "-c", "smc", "--set", override, "--out", str(out)]
    line = user_error(argv, out)
    source = SCENARIO_DIR / f"{FAULT_SCENARIO}.toml"
    assert line.startswith(f"odin-sim: error: {source}: {expected}"), line


def test_an_overrides_file_takes_the_same_keys(tmp_path: Path):
    path = tmp_path / "faults.toml"
    path.write_text('"faults.0.thruster" = 7\n[faults.0]\nat_s = 42.0\n')
    overrides = read_overrides_file(path)
    assert overrides == ["faults.0.thruster=7", "faults.0.at_s=42.0"]
    (entry,) = load_scenario(FAULT_SCENARIO, overrides).faults.faults
    assert (entry.thruster, entry.at_s) == (7, 42.0)


# --------------------------------------------------------------------------- campaign axes

CAMPAIGN = """
scenario = "paper-constant-fault"
controllers = ["stsmc"]
seeds = [0]
[set]
duration_s = 4.0
"current.window.start_s" = 1.0
"current.window.end_s" = 3.0
"faults.0.detected_after_s" = 0.1
[grid]
"faults.0.thruster" = [1, 5]
"faults.0.at_s" = [1.5]
"thrusters.allocator" = ["pseudo_inverse", "box_qp"]
"""
GRID_KEYS = ("faults.0.thruster", "faults.0.at_s", "thrusters.allocator")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "camp.toml"
    path.write_text(text)
    return path


def test_fault_axes_expand_into_overrides_and_integer_columns(tmp_path: Path):
    campaign = load_campaign(write(tmp_path, CAMPAIGN))
    assert campaign.grid_keys == GRID_KEYS
    tasks = list(campaign.tasks())
    combos = [tuple(t.columns[k] for k in GRID_KEYS) for t in tasks]
    assert combos == [(1, 1.5, "pseudo_inverse"), (1, 1.5, "box_qp"),
                      (5, 1.5, "pseudo_inverse"), (5, 1.5, "box_qp")]  # fmt: skip
    assert all(type(t.columns["faults.0.thruster"]) is int for t in tasks)  # not 1.0: the rule
    assert "faults.0.thruster=5" in tasks[2].overrides and "faults.0.at_s=1.5" in tasks[2].overrides
    assert 'thrusters.allocator="box_qp"' in tasks[3].overrides
    (entry,) = load_scenario(tasks[3].scenario, list(tasks[3].overrides)).faults.faults
    assert (entry.thruster, entry.at_s, entry.detected_after_s) == (5, 1.5, 0.1)


BAD_CAMPAIGNS = [
    ('"faults.0.thruster" = [1, 5]', '"faults.0.thruster" = [1, 9]',
     "grid.faults.0.thruster: gives an invalid scenario at faults.0.thruster=9, faults.0.at_s=1.5, "
     'thrusters.allocator="pseudo_inverse": expected an integer 1–8, got 9 (paper-constant-fault)'),
    ('"faults.0.thruster" = [1, 5]', '"faults.0.thruster" = [1.0, 5.0]',
     "grid.faults.0.thruster: gives an invalid scenario at faults.0.thruster=1.0"),
    ('"faults.0.at_s" = [1.5]', '"faults.0.at_s" = [1.5, 4.0]',
     "grid.faults.0.at_s: gives an invalid scenario at faults.0.thruster=1, faults.0.at_s=4.0, "
     'thrusters.allocator="pseudo_inverse": expected a time >= 0 s and < duration_s = 4 s'),
    ('"faults.0.detected_after_s" = 0.1', '"faults.0.detected_after_s" = "soon"',
     'set.faults.0.detected_after_s: gives an invalid scenario at faults.0.thruster=1'),
    ('"faults.0.at_s" = [1.5]', '"faults.2.at_s" = [1.5]',
     "grid.faults.2: gives an invalid scenario at faults.0.thruster=1, faults.2.at_s=1.5, "
     'thrusters.allocator="pseudo_inverse": expected an entry index 0–1 after faults'),
    ('"thrusters.allocator" = ["pseudo_inverse", "box_qp"]',
     '"thrusters.allocator" = ["pseudo_inverse", "lp"]',
     "grid.thrusters.allocator: gives an invalid scenario at faults.0.thruster=1, "
     'faults.0.at_s=1.5, thrusters.allocator="lp": expected one of "pseudo_inverse" | "box_qp"'),
]  # fmt: skip


@pytest.mark.parametrize(
    ("old", "new", "message"), BAD_CAMPAIGNS, ids=[b[1] for b in BAD_CAMPAIGNS]
)
def test_bad_fault_axes_name_the_campaign_file_the_key_and_the_expectation(
    tmp_path: Path, old: str, new: str, message: str
) -> None:
    assert old in CAMPAIGN
    path = write(tmp_path, CAMPAIGN.replace(old, new))
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert str(info.value).startswith(f"{path}: {message}"), str(info.value)
    assert "\n" not in str(info.value) and "--set" not in str(info.value)


def test_a_bad_fault_axis_stops_sweep_with_exit_2_and_writes_nothing(tmp_path: Path, user_error):
    path = write(tmp_path, CAMPAIGN.replace("[1, 5]", "[1, 9]"))
    out = tmp_path / "out"
    line = user_error(["sweep", str(path), "--out", str(out), "--workers", "1", "-q"], out)
    assert line.startswith(f"odin-sim: error: {path}: grid.faults.0.thruster: ")


# --------------------------------------------------------------------------- a tiny campaign


def test_a_tiny_fault_campaign_runs_and_its_rows_carry_the_faults(tmp_path: Path, capsys):
    """2 thrusters × 1 onset × 1 controller × 2 allocators through ``odin-sim sweep``."""
    path = write(tmp_path, CAMPAIGN)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out), "--workers", "1", "-q"]) == 0
    table = pq.read_table(out / "runs.parquet")
    rows = table.to_pylist()
    asked = [(r["faults.0.thruster"], r["faults.0.at_s"], r["thrusters.allocator"]) for r in rows]
    assert asked == [(1, 1.5, "pseudo_inverse"), (1, 1.5, "box_qp"),
                     (5, 1.5, "pseudo_inverse"), (5, 1.5, "box_qp")]  # fmt: skip
    assert str(table.schema.field("faults.0.thruster").type) == "int64"
    assert {r["status"] for r in rows} == {"ok"}
    # the fault acted: another thruster dead is another run, under either allocator
    for allocator in ("pseudo_inverse", "box_qp"):
        one, five = (r for r in rows if r["thrusters.allocator"] == allocator)
        energy = "metrics.whole_run.thruster_effort_sq"
        assert one[energy] != five[energy]
        assert one["metrics.fault_deviation_max_m"] != five["metrics.fault_deviation_max_m"]
    # and a row is its scenario's run: rerun here, its metrics are the row's and the dead
    # thruster's realized force is gone (the 0.05 s lag: e^-20 of it after 1 s) while the
    # others work on
    task = list(load_campaign(path).tasks())[3]  # thruster 5, box_qp
    scenario = load_scenario(task.scenario, list(task.overrides))
    signals = run(scenario, task.controller).signals
    again = flatten_metrics(compute_metrics(signals, scenario.metrics))
    assert all(rows[3][k] == v for k, v in again.items()), "the row is not its scenario's run"
    before = signals.time_s < 1.5
    after = signals.time_s >= 2.5
    thrust = np.abs(signals.thrust)
    assert thrust[before, 4].max() > 1.0  # thruster 5 worked before its onset [N]
    assert thrust[after, 4].max() < 1e-6  # [N]
    assert thrust[after][:, [5, 6, 7]].max() > 1.0  # the other verticals carry on [N]
    assert np.all(signals.thrust_command[after, 4] == 0.0)  # known: box_qp commands it no more
