"""Survey metrics (``runs.metrics.survey``) against closed forms, fed whole or in chunks.

Proofs: a vehicle exactly on the path has zero cross-track, along-track and depth error; a
known lateral, longitudinal or vertical offset gives that offset on every leg (with the sign
of the side it lies on); a constant thrust gives energy P · t with P = 8 |T|^{3/2} / √(2ρA);
the distance is the path's length; updating in several chunks, of a synthetic run or of a
real closed-loop run, gives the one-update figures bit for bit; a run cut short leaves the
legs it never reached undefined; metrics.json and the summary (``odin-sim run``) and a
campaign's rows (``odin-sim sweep``'s engine) carry the survey section, and only for
lawnmower scenarios; the survey figure is drawn for lawnmower scenarios only.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.runs import cli
from odin_sim.runs.config.campaign import load_campaign
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from odin_sim.runs.metrics import survey as survey_metrics
from odin_sim.runs.metrics.survey import PROPELLER_DIAMETER_M, SurveyMetrics, survey_section
from odin_sim.runs.outputs.survey_figures import write_survey_figures
from odin_sim.runs.signals import RunSignals
from odin_sim.runs.sweep.engine import run_campaign

RHO = 1025.0
DT = 0.01  # [s]: the synthetic runs' sample period


def small_path(heading_deg: float = 0.0) -> LawnmowerPath:
    """Three legs of 20 m, 4 m apart, at 0.5 m/s: about 130 s."""
    return LawnmowerPath(
        origin_m=(1.0, -2.0),
        depth_m=3.0,
        heading_rad=math.radians(heading_deg),
        leg_length_m=20.0,
        spacing_m=4.0,
        legs=3,
        speed_mps=0.5,
        ramp_duration_s=4.0,
    )


def synthetic_signals(path: LawnmowerPath, offset=None, thrust=0.0, noise=0.0) -> RunSignals:
    """The vehicle at p_d + offset(t, p_d, v_d) [m], every thruster at ``thrust`` [N]."""
    t = np.arange(0.0, path.end_s + 1.0, DT)
    p_d, v_d, _ = path.sample(t)
    p = p_d + (0.0 if offset is None else offset(t, p_d, v_d))
    rng = np.random.default_rng(1)
    if noise:
        p = p + noise * rng.standard_normal(p.shape)
    n = t.shape[0]
    eta = np.zeros((n, 6))
    eta[:, :3] = p
    u = np.full((n, 8), float(thrust))
    if noise:
        u = u + 10.0 * rng.standard_normal(u.shape)
    zeros6 = np.zeros((n, 6))
    return RunSignals(
        time_s=t, eta=eta, nu=zeros6, position_desired=p_d, position_error=p - p_d,
        wrench_command=zeros6, wrench_realized=zeros6, thrust_command=u, thrust=u,
        current=np.zeros((n, 3)), sliding=zeros6, region_radius_m=math.nan,
        perturbation_window_s=(math.nan, math.nan),
    )  # fmt: skip


def rows(signals: RunSignals, start: int, stop: int) -> RunSignals:
    """Rows start … stop − 1 of every per-sample array."""
    return replace(
        signals,
        **{
            f.name: getattr(signals, f.name)[start:stop]
            for f in fields(signals)
            if isinstance(getattr(signals, f.name), np.ndarray)
        },
    )


def metrics_of(signals: RunSignals, path: LawnmowerPath, cuts=()) -> dict:
    survey = SurveyMetrics(path, RHO)
    bounds = [0, *cuts, signals.n_samples]
    for start, stop in itertools.pairwise(bounds):
        survey.update(rows(signals, start, stop))
    return survey.result()


@pytest.mark.parametrize("heading_deg", [0.0, 30.0])
def test_a_vehicle_on_the_path_has_no_error_and_flies_its_length(heading_deg: float):
    path = small_path(heading_deg)
    m = metrics_of(synthetic_signals(path), path)
    legs = m["per_leg"]
    assert m["legs"] == 3 and all(n > 0 for n in legs["samples"])
    for key in ("cross_track_rms_m", "cross_track_max_m", "along_track_rms_m"):
        assert max(abs(x) for x in legs[key]) < 1e-12, key
    assert max(legs["depth_error_rms_m"]) == 0.0
    assert m["cross_track_rms_m"] < 1e-12 and m["turn_error_max_m"] < 1e-12
    # the distance flown is the path's length, less the chords' shortfall in the turns
    # (2 · π r / (V dt) steps of V dt − 2 r sin(V dt / 2r) each: 3.3e-6 m); each leg's is its
    # 20 m (± one sample's step)
    step = 0.5 * DT
    chords = 2 * math.pi * 2.0 / step * (step - 2 * 2.0 * math.sin(step / 4.0))
    assert m["distance_m"] == pytest.approx(path.total_length_m - chords, abs=1e-7)
    np.testing.assert_allclose(legs["distance_m"], 20.0, atol=0.5 * DT + 1e-9)
    # leg samples: 20 m at 0.5 m/s = 40 s at 100 Hz
    np.testing.assert_allclose(legs["samples"], 4000, atol=1)


def test_a_known_offset_is_measured_on_every_leg():
    path = small_path(30.0)
    across = path.across  # towards the next legs: left of leg 0, right of leg 1, left of leg 2

    def lateral(t, p_d, v_d):
        out = np.zeros_like(p_d)
        out[:, :2] = 0.3 * across
        return out

    m = metrics_of(synthetic_signals(path, lateral), path)["per_leg"]
    np.testing.assert_allclose(m["cross_track_rms_m"], 0.3, rtol=1e-12)
    np.testing.assert_allclose(m["cross_track_max_m"], 0.3, rtol=1e-12)
    np.testing.assert_allclose(m["cross_track_mean_m"], [0.3, -0.3, 0.3], rtol=1e-12)
    np.testing.assert_allclose(m["along_track_rms_m"], 0.0, atol=1e-12)

    def behind_and_shallow(t, p_d, v_d):
        speed = np.linalg.norm(v_d, axis=1, keepdims=True)
        out = -0.2 * np.divide(v_d, speed, out=np.zeros_like(v_d), where=speed > 0)
        out[:, 2] = 0.07  # [m] shallower
        return out

    m = metrics_of(synthetic_signals(path, behind_and_shallow), path)
    legs = m["per_leg"]
    np.testing.assert_allclose(legs["along_track_rms_m"], 0.2, rtol=1e-12)
    np.testing.assert_allclose(legs["cross_track_rms_m"], 0.0, atol=1e-12)
    np.testing.assert_allclose(legs["depth_error_rms_m"], 0.07, rtol=1e-12)
    assert m["depth_error_rms_m"] == pytest.approx(0.07, rel=1e-12)
    assert m["turn_error_max_m"] == pytest.approx(math.hypot(0.2, 0.0), rel=1e-9)


def test_a_constant_thrust_gives_power_times_time():
    path = small_path()
    thrust = 12.5  # [N] on each of the eight thrusters
    signals = synthetic_signals(path, thrust=-thrust)  # the sign does not matter
    m = metrics_of(signals, path)
    area = math.pi * PROPELLER_DIAMETER_M**2 / 4
    power = 8 * thrust**1.5 / math.sqrt(2 * RHO * area)  # [W]
    duration = signals.time_s[-1] - signals.time_s[0]
    assert m["mission_time_s"] == pytest.approx(duration, rel=1e-15)
    assert m["energy_J"] == pytest.approx(power * duration, rel=1e-12)
    assert m["mean_power_W"] == pytest.approx(power, rel=1e-12)
    assert m["energy_per_km_J"] == pytest.approx(power * duration / (m["distance_m"] / 1000))
    assert m["effort_sq_N2s"] == pytest.approx(8 * thrust**2 * duration, rel=1e-12)
    assert m["path_distance_m"] == pytest.approx(path.total_length_m, rel=1e-12)  # at rest
    assert m["energy_per_path_km_J"] == pytest.approx(
        power * duration / (path.total_length_m / 1000), rel=1e-12
    )
    legs = m["per_leg"]
    leg_time = np.asarray(legs["distance_m"]) / 0.5
    np.testing.assert_allclose(legs["energy_J"], power * leg_time, rtol=1e-3)
    np.testing.assert_allclose(legs["energy_per_km_J"], power / 0.5 * 1000, rtol=1e-9)


def test_chunks_give_the_whole_run_bit_for_bit():
    path = small_path(30.0)
    signals = synthetic_signals(path, thrust=5.0, noise=0.05)
    whole = metrics_of(signals, path)
    rng = np.random.default_rng(7)
    for count in (2, 5, 40):
        cuts = np.sort(rng.choice(np.arange(1, signals.n_samples), count - 1, replace=False))
        assert metrics_of(signals, path, cuts.tolist()) == whole
    one_row_at_the_seams = [1, 2, 4000, 4001, 4002]
    assert metrics_of(signals, path, one_row_at_the_seams) == whole


def test_a_run_cut_short_leaves_the_legs_it_never_reached_undefined():
    path = small_path()
    signals = synthetic_signals(path, thrust=1.0)
    cut = int(np.searchsorted(signals.time_s, path.pattern_start_s + 30.0))  # in leg 0
    m = metrics_of(rows(signals, 0, cut), path)
    legs = m["per_leg"]
    assert legs["samples"][1:] == [0, 0] and legs["samples"][0] > 0
    for key, values in legs.items():
        if key != "samples":
            assert values[1:] == [None, None] and values[0] is not None, key
    assert m["turn_error_max_m"] is None
    before_the_legs = metrics_of(rows(signals, 0, 100), path)
    assert before_the_legs["cross_track_rms_m"] is None and before_the_legs["leg_samples"] == 0
    json.dumps(before_the_legs, allow_nan=False)  # JSON-ready: None, never NaN


SHORT_SURVEY = ["duration_s=30.0"]  # the 20 s ramp on the lead-in and 10 s of leg 0


def test_a_real_run_fed_in_chunks_gives_the_one_update_figures(monkeypatch):
    scenario = load_scenario("survey", SHORT_SURVEY)
    signals = run(scenario, "region_stsmc").signals
    whole = metrics_of(signals, scenario.path)
    assert metrics_of(signals, scenario.path, [1, 9_999, 20_000, 20_001, 25_000]) == whole
    monkeypatch.setattr(survey_metrics, "FEED_ROWS", 7_000)  # survey_section's own chunks
    assert whole == survey_section(scenario, signals)["survey"]
    leg0 = whole["per_leg"]
    assert leg0["samples"][0] == 10_000 and leg0["cross_track_rms_m"][0] < 0.2
    assert whole["energy_J"] > 0 and whole["distance_m"] == pytest.approx(10.0, abs=0.5)


def test_survey_section_only_for_lawnmower_scenarios():
    station = load_scenario("station-keeping")
    signals = synthetic_signals(small_path())
    assert survey_section(station, signals) == {}


def test_metrics_json_and_the_summary_have_the_survey_section(tmp_path: Path, capsys):
    out = tmp_path / "out"
    argv = ["run", "survey", "-c", "stsmc", "--out", str(out), "--set", *SHORT_SURVEY]
    assert cli.main(argv) == 0
    survey = json.loads((out / "metrics.json").read_text())["runs"]["stsmc"]["survey"]
    assert survey["legs"] == 11 and len(survey["per_leg"]["cross_track_rms_m"]) == 11
    assert survey["per_leg"]["samples"][0] == 10_000 and survey["energy_per_km_J"] > 0
    printed = capsys.readouterr().out
    assert f"energy per km        {survey['energy_per_km_J'] / 1e3:.1f} kJ/km" in printed
    assert f"cross-track RMS      {survey['cross_track_rms_m']:.4f} m" in printed


def test_the_survey_figure_is_written_for_lawnmower_scenarios_only(tmp_path: Path):
    scenario = load_scenario("survey")
    signals = synthetic_signals(scenario.path, thrust=3.0, noise=0.01)
    runs = {"stsmc": (signals, {"survey": metrics_of(signals, scenario.path)})}
    (written,) = write_survey_figures(tmp_path / "figures", scenario, runs)
    assert written == tmp_path / "figures" / "survey.png"
    data = written.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 50_000
    station = load_scenario("station-keeping")
    assert write_survey_figures(tmp_path / "other", station, runs) == []
    assert not (tmp_path / "other").exists()


CAMPAIGN = """
description = "survey in sweep: 2 controllers, 30 s of the mission"
scenario = "survey"
controllers = ["stsmc", "region_stsmc"]
seeds = [0]
seed = 1
[set]
duration_s = 30.0
"""


def test_the_survey_runs_in_a_campaign_with_its_metrics_as_columns(tmp_path: Path, local_client):
    campaign_file = tmp_path / "survey-campaign.toml"
    campaign_file.write_text(CAMPAIGN)
    out = tmp_path / "out"
    with local_client(1) as client:
        run_campaign(load_campaign(campaign_file), out, client, figures=False)
    table = pq.read_table(out / "runs.parquet")
    assert table.column("status").to_pylist() == ["ok", "ok"]
    names = set(table.column_names)
    for key in ("energy_per_km_J", "cross_track_rms_m", "per_leg.cross_track_rms_m"):
        assert f"metrics.survey.{key}" in names, key
    per_leg = table.column("metrics.survey.per_leg.cross_track_rms_m").to_pylist()
    assert [len(legs) for legs in per_leg] == [11, 11]
    assert all(legs[0] is not None and legs[1] is None for legs in per_leg)
    energy = table.column("metrics.survey.energy_per_km_J").to_pylist()
    # the row equals the run's own figures: one run again, in this process
    scenario = load_scenario("survey", SHORT_SURVEY)
    expected = survey_section(scenario, run(scenario, "stsmc").signals)["survey"]
    assert energy[0] == expected["energy_per_km_J"]
    assert per_leg[0] == expected["per_leg"]["cross_track_rms_m"]
