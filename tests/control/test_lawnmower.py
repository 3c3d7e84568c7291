"""The lawnmower path (``control.lawnmower.LawnmowerPath``) against closed forms.

Proofs: the pattern's length and duration are 11 × 200 + 10 × π × 5 m and that over 0.5 m/s
plus the ramps; |v_d| is the speed on every leg and turn; p_d and v_d are continuous at every
join; a_d is the derivative of v_d (central differences) and has the magnitude V²/r in turns;
integrating v_d gives p_d; the legs lie where the parameters say (heading, side, spacing,
depth with z up); the segment flown at a time is the right one; the shipped survey scenario
reads it.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from odin_sim.common.validation import InvalidValueError
from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.runs.config.scenario import ScenarioError, load_scenario

V, RAMP = 0.5, 20.0


def survey_path(**changes) -> LawnmowerPath:
    args = {
        "origin_m": np.array([0.0, 0.0]),
        "depth_m": 5.0,
        "heading_rad": 0.0,
        "leg_length_m": 200.0,
        "spacing_m": 10.0,
        "legs": 11,
        "speed_mps": V,
        "ramp_duration_s": RAMP,
        "side": "left",
    }
    return LawnmowerPath(**(args | changes))


PATH = survey_path()


def join_times(path: LawnmowerPath) -> np.ndarray:
    """Times at which the path passes from one segment to the next [s]."""
    pattern_joins = [
        path.pattern_start_s + (s.start_arc_m - path.lead_length_m) / path.speed_mps
        for s in path.segments[1:]
    ]
    return np.array(pattern_joins)


def test_length_and_duration_are_the_closed_forms():
    pattern = 11 * 200.0 + 10 * math.pi * 5.0
    assert PATH.pattern_length_m == pytest.approx(pattern, rel=1e-15)
    assert pattern == pytest.approx(2357.0796, abs=1e-4)
    assert PATH.lead_length_m == V * RAMP / 2 == 5.0
    assert PATH.total_length_m == pytest.approx(pattern + 10.0, rel=1e-15)
    assert PATH.pattern_end_s - PATH.pattern_start_s == pytest.approx(pattern / V, rel=1e-15)
    assert PATH.end_s == pytest.approx(2 * RAMP + pattern / V, rel=1e-15)
    assert PATH.end_s == pytest.approx(4754.159, abs=1e-3)
    kinds = [s.kind for s in PATH.segments]
    assert kinds == ["lead_in", *(["leg", "turn"] * 10), "leg", "lead_out"]
    assert sum(s.length_m for s in PATH.segments) == pytest.approx(PATH.total_length_m)


def test_integrating_the_velocity_gives_the_position_and_the_length():
    t = np.arange(0.0, PATH.end_s + 5.0, 0.01)
    p, v, _ = PATH.sample(t)
    travelled = np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))
    assert travelled == pytest.approx(PATH.total_length_m, abs=1e-5)
    integral = np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.01, axis=0)
    np.testing.assert_allclose(p[1:] - p[0], integral, rtol=0, atol=1e-6)
    np.testing.assert_allclose(p[-1], [205.0, 100.0, -5.0], atol=1e-9)  # at rest at the end
    np.testing.assert_array_equal(v[-1], [0.0, 0.0, 0.0])


def test_the_speed_is_constant_on_the_pattern_and_ramps_from_and_to_rest():
    t = np.linspace(PATH.pattern_start_s, PATH.pattern_end_s, 400_001)
    _, v, _ = PATH.sample(t)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), V, rtol=0, atol=1e-14)
    ramp = np.linspace(0.0, RAMP, 1001)
    speed = np.linalg.norm(PATH.sample(ramp)[1], axis=1)
    assert speed[0] == 0.0 and speed[-1] == pytest.approx(V, abs=1e-15)
    assert np.all(np.diff(speed) >= 0)
    before, after = PATH.sample(np.array([-3.0, PATH.end_s + 3.0]))[1]
    assert not before.any() and not after.any()


def test_position_and_velocity_are_continuous_at_every_join():
    joins = join_times(PATH)
    assert joins.shape == (22,)
    eps = 1e-7  # [s]
    p_before, v_before, _ = PATH.sample(joins - eps)
    p_after, v_after, _ = PATH.sample(joins + eps)
    # across 2 eps the point moves V · 2 eps; the velocity turns by at most |a| · 2 eps
    np.testing.assert_allclose(np.linalg.norm(p_after - p_before, axis=1), V * 2 * eps, rtol=1e-4)
    assert np.max(np.linalg.norm(v_after - v_before, axis=1)) < 0.06 * 2 * eps + 1e-12
    # the joins of the pattern are at the legs' ends: x = 0 or 200 m, y = 10 i
    leg_starts = [s.start_m for s in PATH.leg_segments()]
    for i, start in enumerate(leg_starts):
        np.testing.assert_allclose(start, [200.0 * (i % 2), 10.0 * i])


def test_the_acceleration_is_the_derivative_of_the_velocity_and_bounded():
    joins = join_times(PATH)
    rng = np.random.default_rng(0)
    t = rng.uniform(-5.0, PATH.end_s + 5.0, 20_000)
    h = 1e-4  # [s]
    away = np.min(np.abs(t[:, None] - joins[None, :]), axis=1) > 2 * h
    away &= np.abs(t - RAMP) > 2 * h
    away &= np.abs(t - PATH.pattern_end_s) > 2 * h
    t = t[away]
    _, v_ahead, _ = PATH.sample(t + h)
    _, v_behind, _ = PATH.sample(t - h)
    _, _, a = PATH.sample(t)
    np.testing.assert_allclose((v_ahead - v_behind) / (2 * h), a, rtol=0, atol=1e-8)
    # |a| = V²/r = 0.05 m/s² in every turn, 0 on the legs, at most 1.875 V / T_r on the ramps
    segment = PATH.segment_index(t)
    kinds = np.array([PATH.segments[i].kind for i in segment])
    magnitude = np.linalg.norm(a, axis=1)
    on_pattern = (t > RAMP) & (t < PATH.pattern_end_s)
    np.testing.assert_allclose(magnitude[(kinds == "turn") & on_pattern], V**2 / 5.0, rtol=1e-12)
    assert np.all(magnitude[(kinds == "leg") & on_pattern] == 0.0)
    assert magnitude.max() <= max(V**2 / 5.0, 1.875 * V / RAMP) * (1 + 1e-12)


def test_the_depth_is_constant_below_the_surface():
    t = np.linspace(-1.0, PATH.end_s + 1.0, 5001)
    p, v, a = PATH.sample(t)
    assert np.all(p[:, 2] == -5.0)  # W's z is up: 5 m deep is z = -5 m
    assert not v[:, 2].any() and not a[:, 2].any()


def test_the_segment_at_a_time_is_the_one_flown():
    segment = PATH.segment_index(np.array([-1.0, 10.0]))
    assert [PATH.segments[i].kind for i in segment] == ["lead_in", "lead_in"]
    for leg in PATH.leg_segments():
        middle = PATH.pattern_start_s + (leg.start_arc_m + 100.0 - 5.0) / V
        (i,) = PATH.segment_index(np.array([middle]))
        assert PATH.segments[i] is leg
        p, v, _ = PATH.sample(np.array([middle]))
        np.testing.assert_allclose(p[0, :2], leg.start_m + 100.0 * leg.direction, atol=1e-9)
        np.testing.assert_allclose(v[0, :2], V * leg.direction, atol=1e-15)
    (last,) = PATH.segment_index(np.array([PATH.end_s + 100.0]))
    assert PATH.segments[last].kind == "lead_out"


def test_heading_and_side_turn_and_mirror_the_pattern():
    # first leg along +y (heading 90°), the next ones to its right: +x
    path = survey_path(heading_rad=math.pi / 2, side="right", origin_m=[3.0, 4.0], legs=3)
    starts = [leg.start_m for leg in path.leg_segments()]
    np.testing.assert_allclose(starts, [[3.0, 4.0], [13.0, 204.0], [23.0, 4.0]], atol=1e-12)
    middle_turn = path.pattern_start_s + (200.0 + math.pi * 5.0 / 2) / V
    p, _, a = path.sample(np.array([middle_turn]))
    np.testing.assert_allclose(p[0], [8.0, 209.0, -5.0], atol=1e-9)  # the turn's apex
    np.testing.assert_allclose(a[0], [0.0, -(V**2) / 5.0, 0.0], atol=1e-12)  # towards its centre


def test_sampling_in_pieces_equals_sampling_at_once():
    t = np.arange(0, 300_000) * 0.001 + 1000.0  # crosses leg 2's end and turn 2
    whole = PATH.sample(t)
    pieces = [PATH.sample(t[a : a + 70_001]) for a in range(0, t.shape[0], 70_001)]
    for k in range(3):
        assert np.array_equal(np.concatenate([piece[k] for piece in pieces]), whole[k])


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"legs": 0}, "legs"),
        ({"legs": 2.0}, "legs"),
        ({"spacing_m": -1.0}, "spacing_m"),
        ({"speed_mps": 0.0}, "speed_mps"),
        ({"depth_m": -5.0}, "depth_m"),
        ({"side": "up"}, "side"),
        ({"origin_m": [0.0, 0.0, 0.0]}, "origin_m"),
    ],
)
def test_bad_parameters_name_their_field(changes: dict, field: str):
    with pytest.raises(InvalidValueError) as info:
        survey_path(**changes)
    assert info.value.field == field


def test_the_shipped_survey_scenario_reads_the_lawnmower():
    s = load_scenario("survey")
    assert s.path_kind == "lawnmower" and s.path == PATH
    np.testing.assert_array_equal(s.initial_eta, [-5.0, 0.0, -5.0, 0.0, 0.0, 0.0])  # p_d(0)
    assert s.path.end_s <= s.duration_s <= s.path.end_s + 10.0
    assert s.record_rate_hz == 5.0 and s.velocity_feedback == "ground"


def test_bad_lawnmower_fields_name_file_and_field(tmp_path: Path):
    text = textwrap.dedent(
        """\
        duration_s = 10.0
        velocity_feedback = "ground"
        [path]
        kind = "lawnmower"
        origin_m = [0.0, 0.0]
        depth_m = 5.0
        leg_length_m = 200.0
        spacing_m = 10.0
        legs = 2.5
        speed_mps = 0.5
        ramp_duration_s = 20.0
        [region]
        shape = "sphere"
        radius_m = 0.2
        [current]
        kind = "none"
        """
    )
    path = tmp_path / "mow.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "path.legs" and "an integer >= 1" in str(info.value)
    path.write_text(text.replace("legs = 2.5", "legs = 3\nlanes = 3"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.field == "path.lanes" and "unknown key" in str(info.value)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path.with_name("mow.toml"), ["path.lanes=3", "path.origin_m=[1.0]"])
    assert info.value.field in {"path.lanes", "path.origin_m"}
