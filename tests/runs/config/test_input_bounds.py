"""Sizes refused up front (common.limits), and every defect the fuzzing found, as regressions.

Each defect keeps its minimal example (the issue's, or Hypothesis's shrunk case from
``tests/runs/config/test_fuzz_inputs.py`` / ``benchmarks/fuzz.py``).
Counts that would loop or allocate
without bound are checked to be refused *before* anything is expanded: in a child process
under a 300 MB address-space budget, so that a regression fails within seconds with a
MemoryError instead of growing the test to gigabytes.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from odin_sim.common import limits
from odin_sim.common.validation import InvalidValueError
from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.runs.config.campaign import CampaignError, campaign_names, load_campaign
from odin_sim.runs.config.scenario import ScenarioError, load_scenario, scenario_names
from odin_sim.runs.config.tuning import TuningError, load_tuning, tuning_names
from odin_sim.runs.errors import one_line
from odin_sim.runs.loop.dry_run import loop_inputs, non_finite, path_over_run
from tests.support import fuzz_inputs as fz


def _refused(name: str, *overrides: str) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(name, list(overrides))
    breaches = fz.refusal_breaches(str(info.value), info.value.source)
    assert not breaches, breaches
    return info.value


# --------------------------------------------------------------------------- the issue's


@pytest.mark.parametrize("legs", ["1000000", "99999999999"])
def test_survey_with_a_million_legs_is_refused_not_hung(legs):
    error = _refused("survey", f"path.legs={legs}")
    assert error.field == "path.legs" and "10000" in error.reason and legs in error.reason


def test_lawnmower_path_itself_refuses_too_many_legs_and_huge_sizes():
    args = dict(origin_m=(0.0, 0.0), depth_m=5.0, heading_rad=0.0, leg_length_m=200.0,
                spacing_m=10.0, speed_mps=0.5, ramp_duration_s=20.0)  # fmt: skip
    with pytest.raises(InvalidValueError, match="legs"):
        LawnmowerPath(legs=limits.MAX_LAWNMOWER_LEGS + 1, **args)
    LawnmowerPath(legs=limits.MAX_LAWNMOWER_LEGS, **args)  # the limit itself is allowed
    for name in ("leg_length_m", "spacing_m"):  # 1e308: NaN geometry, numpy warnings
        with pytest.raises(InvalidValueError, match=name):
            LawnmowerPath(legs=11, **{**args, name: 1e308})


def test_subnormal_control_rate_is_refused_not_an_overflow_traceback():
    error = _refused("survey", "control_rate_hz=1e-320")
    assert error.field == "control_rate_hz"


@pytest.mark.parametrize("key", ["path.leg_length_m", "path.spacing_m"])
@pytest.mark.parametrize("value", ["1e308", "1.0e20"])
def test_huge_lawnmower_sizes_are_refused_not_nan_geometry(key, value):
    error = _refused("survey", f"{key}={value}")
    assert error.field == key and "1e+07" in error.reason


def test_the_largest_lawnmower_has_finite_geometry():
    scenario = load_scenario(
        "survey", ["path.leg_length_m=1e7", "path.spacing_m=1e7", "path.legs=10000"]
    )
    assert not non_finite(path_over_run(scenario))


# --------------------------------------------------------------------------- found by fuzzing


def test_a_key_with_a_line_break_gives_a_one_line_error(tmp_path, user_error):
    # shrunk: a top-level key '\x07\'\x0b...' (and 'a\nb'), echoed raw as "unknown key"
    raw = tomllib.loads((Path(fz.SCENARIO_DIR) / "station-keeping.toml").read_text())
    raw["a\nb\x0b\x85\u2028"] = 1
    path = tmp_path / "case.toml"
    path.write_text(fz.to_toml(raw))
    error = _refused(str(path))
    assert "a\\nb\\x0b\\x85\\u2028" in str(error)
    out = tmp_path / "out"
    line = user_error(["run", str(path), "-c", "smc", "--out", str(out)], out)
    assert "unknown key" in line


def test_a_very_long_value_gives_a_short_line(tmp_path):
    error = _refused("station-keeping", "path.position_m=[" + "0.5, " * 100_000 + "0.5]")
    assert len(str(error)) <= 1100 and "position_m" in str(error)
    assert one_line("x" * 5000).count("characters cut") == 1


def test_a_file_past_the_size_limit_is_refused_before_it_is_parsed(tmp_path, user_error):
    # shrunk: an overrides file 'Inf = [0.5, 0.5, ...]' (100 000 numbers, 500 kB), refused
    # as an unknown key after 3.9 s of parsing it four times
    path = tmp_path / "overrides.toml"
    path.write_text("Inf = [" + "0.5, " * 100_000 + "0.5]\n")
    out = tmp_path / "out"
    argv = ["run", "station-keeping", "-c", "smc", "--overrides", str(path), "--out", str(out)]
    line = user_error(argv, out)
    assert f"{path}: expected at most 262144 bytes (common.limits.MAX_FILE_BYTES)" in line
    assert f"= {path.stat().st_size} bytes" in line


@pytest.mark.parametrize(
    ("loader", "error"),
    [(load_scenario, ScenarioError), (load_campaign, CampaignError), (load_tuning, TuningError)],
)
@pytest.mark.parametrize("name", ["é" * 1000, "a\x00b", "x/" + "y" * 5000 + ".toml"])
def test_an_unusable_file_name_is_refused_not_an_oserror(loader, error, name):
    # shrunk: a tuning whose scenario = "é" * 1000: OSError [Errno 36] File name too long
    with pytest.raises(error, match=r"no such|unknown"):
        loader(name)


def test_an_unusable_out_folder_is_refused_not_an_oserror(tmp_path, user_error):
    out = tmp_path / ("x" * 300)  # a name past NAME_MAX: OSError from Path.exists()
    line = user_error(["run", "station-keeping", "-c", "smc", "--out", str(out)])
    assert line.startswith("odin-sim: error: --out ") and "not a usable path" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("loader", "error"),
    [(load_scenario, ScenarioError), (load_campaign, CampaignError), (load_tuning, TuningError)],
)
def test_an_unknown_home_folder_is_a_missing_file_not_a_runtime_error(loader, error):
    # found while fixing the one below: Path("~nosuchuser").expanduser() raises RuntimeError
    with pytest.raises(error, match=r"no such|unknown"):
        loader("~nosuchuser/x.toml" if loader is not load_scenario else "~nosuchuser")


def test_a_campaigns_missing_overrides_file_names_the_campaign_and_its_field(tmp_path):
    # shrunk (benchmarks/fuzz.py, 4 of 10 000 campaigns): overrides = "1.0", refused with the
    # overrides file's path alone, naming neither the campaign file nor its field
    path = _campaign(tmp_path, """\
        scenario = "survey"
        controllers = ["stsmc"]
        seeds = [0]
        overrides = "1.0"
    """)  # fmt: skip
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert str(info.value).startswith(f"{path}: overrides: {tmp_path / '1.0'}: no such file")


@pytest.mark.parametrize("section", ["set", "grid"])
def test_a_campaign_key_that_is_no_scenario_key_is_named_at_its_section(tmp_path, section):
    # shrunk (benchmarks/fuzz.py, 20 of 10 000 campaigns): [set] 'Do\\' = 0.0, refused as
    # "gives an invalid scenario: expected a key of letters ..." naming no field
    value = "0.0" if section == "set" else "[0.0, 1.0]"
    path = _campaign(tmp_path, f"""\
        scenario = "paper-constant"
        controllers = ["smc"]
        seeds = [0]
        [{section}]
        "Do\\\\" = {value}
    """)  # fmt: skip
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert info.value.field == f"{section}.Do\\" and "expected a scenario key" in info.value.reason


# --------------------------------------------------------------------------- scenario limits


def test_too_many_physics_steps_per_tick_are_refused_with_the_estimate():
    error = _refused("station-keeping", "control_rate_hz=1.0")
    assert error.field == "control_rate_hz"
    assert "MAX_STEPS_PER_TICK" in error.reason and "1000" in error.reason


def test_too_many_recorded_samples_are_refused_with_the_estimate():
    error = _refused("station-keeping", "duration_s=200000", "record_rate_hz=1000")
    assert error.field == "record_rate_hz" and "MAX_RECORD_SAMPLES" in error.reason
    assert "2e+08" in error.reason


@pytest.mark.parametrize(
    "override",
    [
        "path.position_m=[1e8, 0, 0]",
        "initial.position_m=[0, 0, -1e300]",
        "region.radius_m=1e200",
        "current.velocity_mps=[1e5, 0, 0]",
    ],
)
def test_magnitudes_past_the_limits_are_refused(override):
    _refused("station-keeping", override)


@pytest.mark.parametrize(
    ("name", "override", "field"),
    [
        # found by probing each number at 1e±300 (a NumPy warning, NaN desired acceleration)
        ("helix", "path.period_s=1e-300", "path.period_s"),
        ("helix", "path.ramp_duration_s=1e-300", "path.ramp_duration_s"),
        ("survey", "path.ramp_duration_s=1e-300", "path.ramp_duration_s"),
        ("paper-constant", "path.line_duration_s=1e-300", "path.line_duration_s"),
        ("paper-constant", "path.approach_duration_s=1e-300", "path.approach_duration_s"),
        ("paper-constant", "model_error=1e308", "model_error"),
        ("paper-constant", "hydro.water_density_kg_m3=1e308", "hydro.water_density_kg_m3"),
        # found by test_every_number_at_its_edges (tracebacks and NumPy warnings)
        ("helix", "control_rate_hz=5e-324", "control_rate_hz"),  # ZeroDivisionError
        ("paper-sine-noise", "current.frequency_hz=1e308", "current.frequency_hz"),
        ("paper-sine-noise", "current.noise_filter_time_s=5e-324", "current.noise_filter_time_s"),
        ("survey", "current.period_s=5e-324", "current.period_s"),  # tidal
        ("paper-constant", "path.line_duration_s=1e308", "path.line_duration_s"),  # Overflow
        ("helix", "path.ramp_duration_s=1e308", "path.ramp_duration_s"),
        ("survey", "path.spacing_m=5e-324", "path.spacing_m"),  # divide by zero in a turn
        ("paper-constant-sensed", "sensing.ahrs.rate_hz=5e-324", "sensing.ahrs.rate_hz"),
    ],
)
def test_overflowing_path_and_vehicle_numbers_are_refused(name, override, field):
    assert _refused(name, override).field == field


def test_a_helix_faster_than_the_speed_limit_is_refused_with_its_speed():
    error = _refused("helix", "path.period_s=0.01")
    assert error.field == "path.period_s" and "MAX_SPEED_MPS" in error.reason
    assert "1258 m/s" in error.reason  # |(2π · 2 m, -0.5 m)| / 0.01 s


# --------------------------------------------------------------------------- campaigns


def _campaign(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "campaign.toml"
    path.write_text(textwrap.dedent(text))
    return path


def _in_a_small_child(code: str, tmp_path: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a child process under a 300 MB data budget and a 60 s timeout."""

    def budget() -> None:
        resource.setrlimit(resource.RLIMIT_DATA, (300 * 2**20, 300 * 2**20))

    return subprocess.run(
        [sys.executable, "-c", code], preexec_fn=budget, capture_output=True, text=True,
        timeout=60, cwd=tmp_path,
    )  # fmt: skip


def test_a_hundred_million_seeds_are_refused_before_they_are_made(tmp_path):
    path = _campaign(tmp_path, """\
        scenario = "paper-constant"
        controllers = ["smc"]
        seeds = { start = 0, count = 100000000 }
    """)  # fmt: skip
    child = _in_a_small_child(
        "from odin_sim.runs.config.campaign import load_campaign, CampaignError\n"
        f"try:\n    load_campaign({str(path)!r})\n"
        "except CampaignError as exc:\n    print(exc)\n",
        tmp_path,
    )
    assert child.returncode == 0, child.stderr[-2000:]
    line = child.stdout.strip()
    assert line.startswith(str(path)) and "seeds.count" in line and "100000000" in line
    assert "MAX_RUNS" in line and "100000" in line


def test_sweep_refuses_a_huge_campaign_before_a_cluster_starts(tmp_path, monkeypatch, user_error):
    from odin_sim.runs.sweep import cluster as sweep_cli

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started for a refused campaign")

    monkeypatch.setattr(sweep_cli, "dask_client", no_cluster)
    path = _campaign(tmp_path, """\
        scenario = "paper-constant"
        controllers = ["smc", "stsmc", "fuzzy_smc", "region_stsmc"]
        seeds = { start = 0, count = 100000000 }
    """)  # fmt: skip
    out = tmp_path / "out"
    line = user_error(["sweep", str(path), "--out", str(out)], out)
    assert "seeds.count" in line and "100000 runs" in line


def test_a_grid_product_past_the_limit_is_refused_before_it_is_expanded(tmp_path):
    axes = "\n".join(f'"controllers.smc.K{i}" = [1.0, 2.0, 3.0]' for i in range(25))
    path = _campaign(tmp_path, """\
        scenario = "paper-constant"
        controllers = ["smc"]
        seeds = [0]
        [grid]
    """ + axes)  # fmt: skip
    child = _in_a_small_child(
        "from odin_sim.runs.config.campaign import load_campaign, CampaignError\n"
        f"try:\n    load_campaign({str(path)!r})\n"
        "except CampaignError as exc:\n    print(exc)\n",
        tmp_path,
    )
    assert child.returncode == 0, child.stderr[-2000:]
    assert ": grid: " in child.stdout and "MAX_GRID_COMBINATIONS" in child.stdout
    assert f"= {3**25} grid combinations" in child.stdout  # the estimate, 3^25


def test_runs_past_the_limit_are_refused_with_the_product(tmp_path):
    path = _campaign(tmp_path, """\
        scenario = "paper-constant"
        controllers = ["smc", "stsmc"]
        seeds = { start = 0, count = 30000 }
        [grid]
        velocity_feedback = ["water", "ground"]
    """)  # fmt: skip
    with pytest.raises(
        CampaignError,
        match=r"seeds: .*2 controllers × 30000 seeds × 2 runs per seed .* = 120000 runs",
    ):
        load_campaign(path)


@pytest.mark.parametrize("name", campaign_names())
def test_shipped_campaigns_are_within_the_limits_with_room_to_spare(name):
    campaign = load_campaign(name, check_scenarios=False)
    assert campaign.run_count() == sum(1 for _ in campaign.tasks())  # the count is exact
    assert campaign.run_count() * 10 <= limits.MAX_RUNS
    assert campaign.grid_size() * 10 <= limits.MAX_GRID_COMBINATIONS


# --------------------------------------------------------------------------- tunings


def _tuning(tmp_path: Path, trials: int, seeds: str = "[1]") -> Path:
    path = tmp_path / "tuning.toml"
    path.write_text(textwrap.dedent(f"""\
        scenario = "paper-constant"
        controller = "smc"
        seeds = {seeds}
        trials = {trials}
        [gains]
        K = {{ low = 1.0, high = 10.0 }}
        [objectives]
        force_rms_N = "minimize"
    """))  # fmt: skip
    return path


def test_a_hundred_million_trials_are_refused(tmp_path):
    with pytest.raises(TuningError, match=r"trials: .*MAX_TUNING_TRIALS.*100000000"):
        load_tuning(_tuning(tmp_path, 100_000_000))


def test_trials_times_seeds_past_the_run_limit_are_refused(tmp_path):
    seeds = "[" + ", ".join(str(i) for i in range(20)) + "]"
    with pytest.raises(TuningError, match=r"trials: .*MAX_RUNS.*10000 trials × 20 seeds"):
        load_tuning(_tuning(tmp_path, 10_000, seeds))


def test_tune_refuses_huge_trials_option_before_a_cluster_starts(tmp_path, monkeypatch, user_error):
    from odin_sim.runs.sweep import cluster as sweep_cli

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started for a refused --trials")

    monkeypatch.setattr(sweep_cli, "dask_client", no_cluster)
    out = tmp_path / "out"
    argv = ["tune", str(_tuning(tmp_path, 2)), "--trials", "100000000", "--out", str(out)]
    line = user_error(argv, out)
    assert line.startswith("odin-sim: error: --trials: expected at most 10000 trials")


def test_infinite_gain_bounds_are_refused(tmp_path):
    path = _tuning(tmp_path, 2)
    path.write_text(path.read_text().replace("high = 10.0", "high = inf"))
    with pytest.raises(TuningError, match=r"gains.K.high: expected a finite number"):
        load_tuning(path)


@pytest.mark.parametrize("name", tuning_names())
def test_shipped_tunings_are_within_the_limits_with_room_to_spare(name):
    tuning = load_tuning(name, check_scenario=False)
    assert tuning.trials * 100 <= limits.MAX_TUNING_TRIALS
    assert tuning.trials * len(tuning.seeds) * 100 <= limits.MAX_RUNS


# --------------------------------------------------------------------------- shipped scenarios


@pytest.mark.parametrize("name", scenario_names())
def test_shipped_scenarios_are_within_the_limits_with_room_to_spare(name):
    s = load_scenario(name)
    assert s.duration_s / s.timestep_s * 100 <= limits.MAX_PHYSICS_STEPS
    assert s.physics_steps_per_control * 10 <= limits.MAX_STEPS_PER_TICK
    assert s.duration_s * s.record_rate_hz * 100 <= limits.MAX_RECORD_SAMPLES
    p, v, _ = s.path.sample(np.linspace(0.0, s.duration_s, 101))
    assert np.abs(p).max() * 100 <= limits.MAX_DISTANCE_M
    assert np.abs(v).max() * 100 <= limits.MAX_SPEED_MPS
    if s.path_kind == "lawnmower":
        assert s.path.legs * 100 <= limits.MAX_LAWNMOWER_LEGS


@pytest.mark.parametrize("name", scenario_names())
def test_shipped_scenarios_dry_run_to_finite_inputs(name):
    s = load_scenario(name)
    inputs = loop_inputs(s, "region_stsmc", max_ticks=2000)
    assert not non_finite({**inputs, **path_over_run(s)})


def test_the_dry_run_names_a_non_finite_input():
    s = load_scenario("station-keeping")
    inputs = loop_inputs(s, "smc", max_ticks=10)
    assert non_finite(inputs) == []
    inputs["path.p_d"] = inputs["path.p_d"].copy()
    inputs["path.p_d"][3, 1] = np.nan
    inputs["thrusters.faults.at_s"] = np.full(8, np.inf)  # "never": allowed
    assert non_finite(inputs) == ["path.p_d"]


def test_limits_reason_names_the_limit_and_the_estimate():
    assert limits.over_limit(10, "MAX_RUNS", "runs") is None
    reason = limits.over_limit(4 * 10**8, "MAX_RUNS", "runs", "4 controllers × 100000000 seeds")
    assert reason == (
        "expected at most 100000 runs (common.limits.MAX_RUNS), got 4 controllers × "
        "100000000 seeds = 400000000 runs"
    )
    assert limits.over_limit(2.5e8, "MAX_RECORD_SAMPLES", "samples").endswith("2.5e+08 samples")
    assert limits.over_limit(float("nan"), "MAX_RUNS", "runs") is not None
