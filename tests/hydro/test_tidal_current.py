"""The tidal current (``hydro.currents.TidalCurrent``): a pure function of time on its ellipse.

Proofs: any split of a run into ranges of steps gives the whole run's rows bit for bit; V̇_c
is the derivative of V_c (central differences); V_c repeats after one period and not before;
the tip of V_c lies on the ellipse of semi-axes (major, minor) turned by the orientation and
turns the stated way; the scenario reads the kind with degrees and rejects bad values with the
field's name.
"""

from __future__ import annotations

import itertools
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from odin_sim.common.validation import InvalidValueError
from odin_sim.hydro.currents import M2_PERIOD_S, TidalCurrent
from odin_sim.runs.config.scenario import ScenarioError, load_scenario

TIDE = TidalCurrent(
    major_mps=0.25,
    minor_mps=0.08,
    orientation_rad=math.radians(30.0),
    phase_rad=math.radians(40.0),
)


def test_the_m2_period_is_12_42_hours():
    assert M2_PERIOD_S == pytest.approx(44712.0, abs=1e-9)
    assert TIDE.period_s == M2_PERIOD_S


@pytest.mark.parametrize("dt", [0.001, 0.01, 0.37])
def test_any_split_into_ranges_gives_the_whole_run_bit_for_bit(dt: float):
    n = 200_003
    velocity, acceleration = TIDE.realize(dt, n)
    assert velocity.shape == acceleration.shape == (n, 3)
    rng = np.random.default_rng(3)
    cuts = np.sort(rng.choice(np.arange(1, n), size=11, replace=False))
    bounds = [0, *cuts.tolist(), n]
    parts = [TIDE.realize_range(dt, a, b - a) for a, b in itertools.pairwise(bounds)]
    assert np.array_equal(np.concatenate([p[0] for p in parts]), velocity)
    assert np.array_equal(np.concatenate([p[1] for p in parts]), acceleration)
    # a range far into a long run equals those rows of the run
    first = 150_000
    v, a = TIDE.realize_range(dt, first, 7)
    assert np.array_equal(v, velocity[first : first + 7])
    assert np.array_equal(a, acceleration[first : first + 7])


@pytest.mark.parametrize("counterclockwise", [True, False])
def test_the_acceleration_is_the_derivative_of_the_velocity(counterclockwise: bool):
    tide = TidalCurrent(0.3, 0.1, 1.1, 0.4, counterclockwise=counterclockwise)
    t = np.linspace(0.0, 2 * tide.period_s, 97)
    h = 1.0  # [s]; the central difference's error is ~ ω² h² / 6 ≈ 3e-9 relative
    ahead, _ = tide.at(t + h)
    behind, _ = tide.at(t - h)
    _, acceleration = tide.at(t)
    scale = 2 * math.pi / tide.period_s * tide.major_mps
    np.testing.assert_allclose((ahead - behind) / (2 * h), acceleration, rtol=0, atol=1e-8 * scale)
    assert np.max(np.abs(acceleration)) > 0.5 * scale


def test_the_current_repeats_after_one_period_and_not_before():
    t = np.linspace(0.0, TIDE.period_s, 1001)
    v, a = TIDE.at(t)
    v_next, a_next = TIDE.at(t + TIDE.period_s)
    np.testing.assert_allclose(v_next, v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a_next, a, rtol=0, atol=1e-15)
    # within the period the vector points every way once: no shorter period
    angles = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    assert angles[-1] - angles[0] == pytest.approx(2 * math.pi, rel=1e-9)
    assert np.all(np.diff(angles) > 0)  # counterclockwise, monotonically


@pytest.mark.parametrize("counterclockwise", [True, False])
def test_the_tip_runs_on_the_ellipse_the_stated_way(counterclockwise: bool):
    theta = math.radians(30.0)
    tide = TidalCurrent(0.25, 0.08, theta, 0.0, counterclockwise=counterclockwise)
    t = np.linspace(0.0, tide.period_s, 500)
    v, _ = tide.at(t)
    assert np.all(v[:, 2] == 0.0)  # horizontal
    along = v[:, 0] * math.cos(theta) + v[:, 1] * math.sin(theta)
    across = -v[:, 0] * math.sin(theta) + v[:, 1] * math.cos(theta)
    np.testing.assert_allclose((along / 0.25) ** 2 + (across / 0.08) ** 2, 1.0, rtol=1e-12)
    # phase 0: full strength along the major axis at t = 0, along ±minor a quarter period on
    np.testing.assert_allclose(v[0], [0.25 * math.cos(theta), 0.25 * math.sin(theta), 0.0])
    quarter, _ = tide.at(np.array([tide.period_s / 4]))
    sign = 1.0 if counterclockwise else -1.0
    minor_axis = np.array([-math.sin(theta), math.cos(theta), 0.0])
    np.testing.assert_allclose(quarter[0], sign * 0.08 * minor_axis, atol=1e-15)
    turn = v[:-1, 0] * v[1:, 1] - v[:-1, 1] * v[1:, 0]  # z of V(t) × V(t + dt)
    assert np.all(np.sign(turn) == sign)


def test_the_phase_shifts_the_peak_to_phase_over_omega():
    tide = TidalCurrent(0.2, 0.0, 0.0, math.radians(90.0))
    peak = tide.period_s / 4
    v, _ = tide.at(np.array([0.0, peak]))
    np.testing.assert_allclose(v[1], [0.2, 0.0, 0.0], atol=1e-15)
    assert abs(v[0, 0]) < 1e-15  # a rectilinear tide at slack water


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"major_mps": -0.1}, "major_mps"),
        ({"major_mps": 0.1, "minor_mps": 0.2}, "minor_mps"),
        ({"major_mps": 0.1, "period_s": 0.0}, "period_s"),
        ({"major_mps": 0.1, "counterclockwise": 1}, "counterclockwise"),
        ({"major_mps": math.nan}, "major_mps"),
    ],
)
def test_bad_values_name_their_field(kwargs: dict, field: str):
    with pytest.raises(InvalidValueError) as info:
        TidalCurrent(**kwargs)
    assert info.value.field == field


SCENARIO = """\
duration_s = 10.0
velocity_feedback = "ground"
[path]
kind = "point"
position_m = [0.0, 0.0, -1.0]
[region]
shape = "sphere"
radius_m = 0.2
[current]
kind = "tidal"
major_mps = 0.3
{extra}
"""


def scenario_file(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "tide.toml"
    path.write_text(textwrap.dedent(SCENARIO.format(extra=extra)))
    return path


def test_the_scenario_reads_the_tidal_kind_in_degrees(tmp_path: Path):
    extra = "minor_mps = 0.1\norientation_deg = 30.0\nphase_deg = 90.0\ncounterclockwise = false"
    s = load_scenario(scenario_file(tmp_path, extra))
    assert s.current_kind == "tidal"
    assert s.current == TidalCurrent(0.3, 0.1, math.radians(30.0), math.radians(90.0),
                                     M2_PERIOD_S, False)  # fmt: skip
    default = load_scenario(scenario_file(tmp_path, ""))
    assert default.current == TidalCurrent(0.3)
    assert math.isnan(default.perturbation_window_s[0])  # no window: the whole run


@pytest.mark.parametrize(
    ("extra", "field", "expected"),
    [
        ("minor_mps = 0.5", "current.minor_mps", "a speed <= major_mps = 0.3 m/s"),
        ("period_s = -1.0", "current.period_s", ">= 2 timestep_s"),
        ("counterclockwise = 1", "current.counterclockwise", "true or false"),
        ("phase = 1.0", "current.phase", "unknown key"),
    ],
)
def test_bad_tidal_fields_name_file_and_field(tmp_path: Path, extra: str, field: str, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenario_file(tmp_path, extra))
    assert info.value.field == field and expected in str(info.value)
    assert "tide.toml" in str(info.value) and "\n" not in str(info.value)
