"""Scenario files: the shipped ones load and say what the paper says; every bad input is one
clear error naming the file and the field; ``--set`` overrides are applied and validated."""

from __future__ import annotations

import dataclasses
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.control.reference import HelixPath, PaperPath, PointPath
from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
from odin_sim.control.registry import PAPER_CONTROLLERS, make_gains, registered_names
from odin_sim.hydro.currents import PerAxisCurrent, SineNoiseCurrent, WindowedCurrent
from odin_sim.hydro.model import ThrusterParams
from odin_sim.hydro.params import HydroParams
from odin_sim.runs.config.scenario import (
    SCENARIO_DIR,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_override,
    resolve_scenario,
    scenario_names,
)
from odin_sim.runs.metrics.run_metrics import MetricSettings

SHIPPED = (
    "helix",
    "paper-constant",
    "paper-constant-fault",
    "paper-constant-sensed",
    "paper-sine-noise",
    "paper-sine-noise-sensed",
    "station-keeping",
    "station-keeping-stuck",
    "survey",
)

MINIMAL = """\
duration_s = 10.0
velocity_feedback = "ground"

[path]
kind = "point"
position_m = [1.0, 2.0, -3.0]

[region]
shape = "sphere"
radius_m = 0.5

[current]
kind = "none"
"""


def write(tmp_path: Path, text: str, name: str = "custom.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(name_or_path: str | Path, overrides: list[str] | None = None) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(name_or_path), overrides or [])
    return info.value


# --------------------------------------------------------------------------- shipped files


def test_shipped_scenarios_are_the_four_documented_ones():
    assert scenario_names() == SHIPPED
    assert all((SCENARIO_DIR / f"{n}.toml").is_file() for n in SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_loads_typed(name: str):
    s = load_scenario(name)
    assert isinstance(s, Scenario)
    assert s.name == name and s.source == (SCENARIO_DIR / f"{name}.toml").resolve()
    assert s.description and "\n" not in s.description
    assert isinstance(s.hydro, HydroParams) and isinstance(s.thrusters, ThrusterParams)
    assert isinstance(s.metrics, MetricSettings)
    assert isinstance(s.path, PaperPath | PointPath | HelixPath | LawnmowerPath)
    assert isinstance(s.region, SphereRegion | BoxRegion | EllipsoidRegion)
    assert s.initial_eta.shape == (6,) and not s.initial_eta.flags.writeable
    # the survey is fixed on the ground and under a tide from t = 0 (test_lawnmower.py)
    survey = name == "survey"
    assert s.velocity_feedback == ("ground" if survey else "water")
    assert s.physics_steps_per_control == 1 and s.control_rate_hz == 1000.0
    assert s.thrusters == ThrusterParams(max_thrust=50.0, time_constant=0.05)
    # a window inside the run, which the metrics use as the perturbed period
    start, end = s.perturbation_window_s
    assert (math.isnan(start) and math.isnan(end)) if survey else 0 < start < end <= s.duration_s
    # gains: λ for every controller, λ_p for the region controller, all valid
    # every registered controller (plug-ins loaded in this process too) has its table
    assert set(s.controller_gains) == set(registered_names())
    for controller in PAPER_CONTROLLERS:
        gains = dataclasses.asdict(make_gains(controller, s.controller_gains[controller]))
        assert gains["lam"] == 1.0
    assert s.controller_gains["region_stsmc"]["lam_p"] == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration_s = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("name", ["paper-constant", "paper-sine-noise"])
def test_paper_scenarios_state_the_papers_experiment(name: str):
    s = load_scenario(name)
    assert isinstance(s.path, PaperPath)
    np.testing.assert_array_equal(s.initial_eta, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(s.path.initial_m, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(s.path.start_tracking_m, [1.5, 0.0, -1.2])
    np.testing.assert_array_equal(s.path.finish_m, [10.0, 0.0, 0.0])
    assert s.duration_s == s.path.end_s == 270.0  # the run ends at the finish
    assert s.region == SphereRegion(radius_m=0.2, kp=1.0)
    assert s.region_size_m == 0.2
    assert s.hydro.quadratic_drag == "isotropic"  # the paper's hull is a sphere
    assert s.perturbation_window_s == (100.0, 200.0)
    assert isinstance(s.current, WindowedCurrent)
    t = np.arange(0.0, 270.0, 0.01)
    v, _ = s.current.realize(0.01, t.size)
    assert np.all(v[t < 100.0] == 0.0) and np.all(v[t > 201.0] == 0.0)  # off outside
    inside = (t > 101.0) & (t < 200.0)
    if name == "paper-constant":
        np.testing.assert_allclose(v[inside], 0.05)
    else:
        assert isinstance(s.current.inner, SineNoiseCurrent)
        assert s.current.inner.amplitude_mps == (0.05, 0.05, 0.05)
        assert s.current.inner.seed == s.seed
        assert 0.03 < np.max(v[inside]) < 0.1  # 0.05 m/s sine plus a little noise


def test_every_value_in_the_shipped_files_has_a_unit_or_a_comment():
    """A number whose key has no unit suffix sits in a commented paragraph (between blank
    lines)."""
    units = ("_s", "_m", "_hz", "_N", "_mps", "_deg", "_kg_m3")
    for name in SHIPPED:
        text = (SCENARIO_DIR / f"{name}.toml").read_text()
        for paragraph in text.split("\n\n"):
            lines = [ln for ln in paragraph.splitlines() if not ln.startswith("[")]
            commented = any(ln.lstrip().startswith("#") or " # " in ln for ln in lines)
            for line in lines:
                if "=" in line and not line.lstrip().startswith("#"):
                    key = line.split("=")[0].strip()
                    value = line.split("=", 1)[1].strip()
                    numeric = value[0] in "-+0123456789[" or value in ("inf", "nan")
                    ok = key.endswith(units) or commented or not numeric
                    assert ok, f"{name}.toml: {line}"


# --------------------------------------------------------------------------- names and files


def test_a_path_works_like_a_name():
    by_path = load_scenario(str(SCENARIO_DIR / "station-keeping.toml"))
    by_name = load_scenario("station-keeping")
    assert by_path.source == by_name.source
    assert by_path.duration_s == by_name.duration_s and by_path.name == "station-keeping"


def test_unknown_name_lists_the_shipped_ones():
    message = str(error_of("no-such-scenario"))
    assert message.startswith("no-such-scenario: unknown scenario")
    assert all(n in message for n in SHIPPED)


def test_missing_file_and_directory(tmp_path: Path):
    assert "no such file" in str(error_of(tmp_path / "missing.toml"))
    assert "is a directory" in str(error_of(f"{tmp_path}/"))
    assert resolve_scenario(SCENARIO_DIR / "helix.toml").name == "helix.toml"


def test_invalid_toml_names_the_file(tmp_path: Path):
    path = write(tmp_path, "duration_s = = 3\n")
    message = str(error_of(path))
    assert message.startswith(str(path)) and "invalid TOML" in message
    assert "\n" not in message


def test_minimal_file_takes_the_documented_defaults(tmp_path: Path):
    s = load_scenario(str(write(tmp_path, MINIMAL)))
    assert s.name == "custom" and s.description == ""
    assert (s.seed, s.timestep_s, s.control_rate_hz, s.record_rate_hz) == (0, 0.001, 1000.0, 50.0)
    assert s.model_error == 0.0 and s.hydro == HydroParams() and s.thrusters == ThrusterParams()
    assert s.metrics == MetricSettings()
    assert all(math.isnan(w) for w in s.perturbation_window_s)
    np.testing.assert_array_equal(s.initial_eta, [1.0, 2.0, -3.0, 0.0, 0.0, 0.0])
    assert s.controller_gains == {name: {} for name in registered_names()}
    assert s.n_control_steps == 10_000


def test_helix_default_start_is_the_paths_first_point(tmp_path: Path):
    text = MINIMAL.replace(
        'kind = "point"\nposition_m = [1.0, 2.0, -3.0]',
        'kind = "helix"\ncenter_m = [0.0, 0.0, -1.0]\nradius_m = 2.0\nrise_per_turn_m = -0.5\n'
        "period_s = 60.0\nphase0_deg = 90.0",
    )
    s = load_scenario(str(write(tmp_path, text)))
    assert isinstance(s.path, HelixPath) and s.path.ramp_duration_s == 60.0
    np.testing.assert_allclose(s.initial_eta[:3], [0.0, 2.0, -1.0], atol=1e-12)


def test_box_ellipsoid_and_per_axis_windows(tmp_path: Path):
    text = MINIMAL.replace(
        'shape = "sphere"\nradius_m = 0.5',
        'shape = "box"\nhalf_sizes_m = [0.2, 0.3, inf]\nkp = [1.0, 2.0, 3.0]',
    ).replace(
        'kind = "none"\n',
        'kind = "per_axis"\n[current.x]\nkind = "constant"\nvelocity_mps = [0.1, 0.0, 0.0]\n'
        "[current.x.window]\nstart_s = 2.0\nend_s = 4.0\n"
        '[current.z]\nkind = "sine_noise"\namplitude_mps = 0.05\nfrequency_hz = 0.1\n'
        "seed = 99\n[current.z.window]\nstart_s = 3.0\nend_s = 8.0\nramp_s = 0.5\n",
    )
    s = load_scenario(str(write(tmp_path, text)))
    assert isinstance(s.region, BoxRegion) and s.region_shape == "box"
    assert isinstance(s.current, PerAxisCurrent) and s.current_kind == "per_axis"
    assert isinstance(s.current.z, WindowedCurrent) and s.current.z.inner.seed == 99
    assert s.perturbation_window_s == (2.0, 8.0)  # the union of the windows
    ellipsoid = MINIMAL.replace("radius_m = 0.5", "semi_axes_m = [0.3, 0.2, 0.1]\nkp = 0.01")
    ellipsoid = ellipsoid.replace('shape = "sphere"', 'shape = "ellipsoid"')
    s = load_scenario(str(write(tmp_path, ellipsoid)))
    assert isinstance(s.region, EllipsoidRegion) and s.region_size_m == 0.3


# --------------------------------------------------------------------------- overrides


def test_overrides_are_applied_before_validation():
    s = load_scenario(
        "paper-constant",
        [
            "duration_s=20",
            "velocity_feedback=ground",  # a bare word is a string
            "current.velocity_mps=[0.1, 0, 0]",
            "current.window.start_s=5",
            "current.window.end_s=15.5",
            "controllers.smc.K=12.5",
            "controllers.common.lam=2",
            "metrics.norm_sample_rate_hz=5",
        ],
    )
    assert s.duration_s == 20.0 and s.velocity_feedback == "ground"
    assert s.perturbation_window_s == (5.0, 15.5)
    assert s.current.inner.velocity_mps == (0.1, 0.0, 0.0)  # type: ignore[union-attr]
    assert s.controller_gains["smc"] == {"lam": 2, "K": 12.5}
    assert s.controller_gains["region_stsmc"] == {"lam": 2, "lam_p": 0.0}
    assert s.metrics.norm_sample_rate_hz == 5
    assert s.overrides[0] == "duration_s=20" and s.config["duration_s"] == 20  # type: ignore[index]
    # the shipped file is untouched
    assert load_scenario("paper-constant").duration_s == 270.0


def test_hydro_quadratic_drag_field():
    """[hydro] quadratic_drag reaches HydroParams; the other hydro fields keep their values."""
    s = load_scenario("paper-constant", ["hydro.quadratic_drag=per_axis"])
    assert s.hydro == HydroParams(quadratic_drag="per_axis")


def test_override_can_add_a_table(tmp_path: Path):
    path = write(tmp_path, MINIMAL)
    s = load_scenario(
        str(path),
        [
            "current.kind=constant",
            "current.velocity_mps=[0, 0.1, 0]",
            "current.window.start_s=2",
            "current.window.end_s=4",
            "thrusters.max_thrust_N=30",
        ],
    )
    assert s.perturbation_window_s == (2.0, 4.0) and s.thrusters.max_thrust == 30
    assert isinstance(s.current, WindowedCurrent)


def test_shortening_a_run_needs_the_window_moved_too():
    error = error_of("station-keeping", ["duration_s=3"])
    assert error.field == "current.window.start_s" and "inside the run" in str(error)
    assert "(from --set)" not in str(error)  # the window itself came from the file


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("duration_s=10", 10),
        ("duration_s = 1e3", 1000.0),
        ("velocity_feedback=water", "water"),
        ('description="two words"', "two words"),
        ("description=two words", "two words"),
        ("current.velocity_mps=[1, 2, 3]", [1, 2, 3]),
        ("thing=true", True),
        ("x=nan", None),
    ],
)
def test_parse_override_values(text: str, value: object):
    parts, parsed = parse_override(text)
    assert parts == tuple(text.split("=")[0].strip().split("."))
    if value is None:
        assert isinstance(parsed, float) and math.isnan(parsed)
    else:
        assert parsed == value


@pytest.mark.parametrize(
    "text", ["duration_s", "=3", "a..b=1", "a b=1", "duration_s=", "x=[1, 2", 'x="open']
)
def test_malformed_overrides_name_the_file(text: str):
    error = error_of("paper-constant", [text])
    assert str(error).startswith(str(SCENARIO_DIR / "paper-constant.toml"))
    assert "--set" in str(error) and "\n" not in str(error)


# (override, dotted field, words of the expectation)
BAD = [
    ("bogus=1", "bogus", "unknown key"),
    ("path.bogus=1", "path.bogus", "unknown key"),
    ("hydro.density=1000", "hydro.density", "unknown key"),
    ("duration_s=-1", "duration_s", "> 0"),
    ("duration_s=0", "duration_s", "> 0"),
    ("duration_s=nan", "duration_s", "finite"),
    ("duration_s=inf", "duration_s", "finite"),
    ("duration_s=ten", "duration_s", "expected a finite number"),
    ("duration_s=true", "duration_s", "expected a finite number"),
    ("duration_s=0.0005", "duration_s", "two control steps"),
    ("seed=1.5", "seed", "integer"),
    ("seed=-1", "seed", "integer >= 0"),
    ("timestep_s=0", "timestep_s", "> 0"),
    ("control_rate_hz=300", "control_rate_hz", "whole number of physics steps"),
    ("control_rate_hz=2000", "control_rate_hz", "whole number of physics steps"),
    ("control_rate_hz=-5", "control_rate_hz", "> 0"),
    ("record_rate_hz=0", "record_rate_hz", "> 0"),
    ("record_rate_hz=2000", "record_rate_hz", "<= control_rate_hz"),
    ("velocity_feedback=air", "velocity_feedback", '"ground" | "water"'),
    ("model_error=-0.95", "model_error", ">= -0.9"),
    ("hydro.water_density_kg_m3=0", "hydro.water_density_kg_m3", "> 0"),
    ("hydro.net_buoyancy_N=1e6", "hydro.net_buoyancy_N", "ballast"),
    ("hydro.quadratic_drag=cubic", "hydro.quadratic_drag", '"isotropic" | "per_axis"'),
    ("thrusters.max_thrust_N=0", "thrusters.max_thrust_N", "> 0"),
    ("thrusters.time_constant_s=-0.05", "thrusters.time_constant_s", "> 0"),
    ("path=3", "path", "expected a table"),
    ("path.kind=spiral", "path.kind", '"paper" | "point" | "helix"'),
    ("path.kind=point", "path.position_m", "missing"),
    ("path.approach=jump", "path.approach", '"step" | "smooth"'),
    ("path.line_duration_s=0", "path.line_duration_s", ">= timestep_s = 0.001 s"),
    ("path.finish_m=[10, 0]", "path.finish_m", "3 finite numbers"),
    ("initial.position_m=[0, inf, 0]", "initial.position_m", "finite"),
    ("initial.euler_deg=[0, 90, 0]", "initial.euler_deg", "pitch"),
    ("initial.euler_deg=[0, 89.5, 0]", "initial.euler_deg", "inside ±89 deg"),
    ("region.shape=cube", "region.shape", '"sphere" | "box" | "ellipsoid"'),
    ("region.radius_m=0", "region.radius_m", "> 0"),
    ("region.radius_m=-0.2", "region.radius_m", "> 0"),
    ("region.radius_m=nan", "region.radius_m", "finite"),
    ("region.kp=0", "region.kp", "> 0"),
    ("region.shape=box", "region.half_sizes_m", "missing"),
    ("current.kind=storm", "current.kind", '"none" | "constant" | "sine_noise" | "per_axis"'),
    ("current.velocity_mps=[0.1, 0.1]", "current.velocity_mps", "3 finite numbers"),
    ("current.velocity_mps=[0.1, nan, 0]", "current.velocity_mps", "finite"),
    ("current.velocity_mps=fast", "current.velocity_mps", "3 finite numbers"),
    ("current.window.start_s=300", "current.window.start_s", "inside the run"),
    ("current.window.end_s=300", "current.window.end_s", "inside the run"),
    ("current.window.end_s=50", "current.window.end_s", "after start_s"),
    ("current.window.start_s=-1", "current.window.start_s", ">= 0"),
    ("current.window.ramp_s=-1", "current.window.ramp_s", ">= 0"),
    ("current.window.length_s=3", "current.window.length_s", "unknown key"),
    ("metrics.norm_sample_rate_hz=5000", "metrics.norm_sample_rate_hz", "<= control_rate_hz"),
    ("metrics.region_tolerance_m=0", "metrics.region_tolerance_m", "> 0"),
    ("controllers.smc.K=-1", "controllers.smc.K", "> 0"),
    ("controllers.smc.bogus=1", "controllers.smc.bogus", "unknown gain"),
    ("controllers.common.bogus=1", "controllers.common.bogus", "unknown gain"),
    ("controllers.common.lam=0", "controllers.common.lam", "> 0"),
    ("controllers.pid.K=1", "controllers.pid", "unknown key"),
    ("description=[1]", "description", "expected a string"),
]


@pytest.mark.parametrize(("override", "field", "expected"), BAD, ids=[b[0] for b in BAD])
def test_each_bad_field_is_one_message_naming_file_and_field(
    override: str, field: str, expected: str
):
    error = error_of("paper-constant", [override])
    message = str(error)
    source = str(SCENARIO_DIR / "paper-constant.toml")
    assert message.startswith(f"{source}: {field}: "), message
    assert error.field == field and expected in message, message
    assert "\n" not in message


def test_sine_noise_fields_are_validated():
    for override, field in [
        ("current.noise_std_mps=[-0.01, 0, 0]", "current.noise_std_mps"),
        ("current.frequency_hz=-1", "current.frequency_hz"),
        ("current.noise_filter_time_s=0", "current.noise_filter_time_s"),
        ("current.seed=-3", "current.seed"),
        ("current.velocity_mps=[0, 0, 0]", "current.velocity_mps"),  # not a sine_noise key
    ]:
        error = error_of("paper-sine-noise", [override])
        assert error.field == field and "(from --set)" in str(error)


def test_errors_in_the_file_itself_name_the_file_and_field(tmp_path: Path):
    cases = {
        "velocity_feedback": (MINIMAL.replace('velocity_feedback = "ground"\n', ""), "missing"),
        "region": (MINIMAL.replace('[region]\nshape = "sphere"\nradius_m = 0.5\n', ""), "missing"),
        "region.radius_m": (MINIMAL.replace("radius_m = 0.5", "radius_m = -0.5"), "> 0"),
        "path.position_m": (MINIMAL.replace("[1.0, 2.0, -3.0]", '"here"'), "3 finite numbers"),
        "durations": ("durations = 3\n" + MINIMAL, "unknown key"),
    }
    for field, (text, expected) in cases.items():
        path = write(tmp_path, text, f"case-{field.replace('.', '-')}.toml")
        error = error_of(path)
        assert str(error).startswith(f"{path}: {field}: ") and expected in str(error)
        assert "(from --set)" not in str(error)


# --------------------------------------------------------------------------- seeds


def test_seed_seeds_the_noise_unless_the_current_sets_its_own():
    a = load_scenario("paper-sine-noise", ["seed=3"])
    b = load_scenario("paper-sine-noise", ["seed=4"])
    assert a.current.inner.seed == 3 and b.current.inner.seed == 4  # type: ignore[union-attr]
    va, _ = a.current.realize(0.01, 20_000)
    vb, _ = b.current.realize(0.01, 20_000)
    va_again, _ = load_scenario("paper-sine-noise", ["seed=3"]).current.realize(0.01, 20_000)
    np.testing.assert_array_equal(va, va_again)
    assert not np.array_equal(va, vb)
    own = load_scenario("paper-sine-noise", ["seed=4", "current.seed=11"])
    assert own.current.inner.seed == 11  # type: ignore[union-attr]
