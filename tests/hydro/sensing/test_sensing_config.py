"""The ``[sensing]`` table: defaults, overrides, and one-line errors naming file and field."""

from __future__ import annotations

import pytest

from odin_sim.hydro.sensing.config import SensingConfig
from odin_sim.hydro.sensing.stage import decimations
from odin_sim.runs.config.scenario import ScenarioError, load_scenario


def test_without_a_sensing_table_the_controllers_get_the_exact_state() -> None:
    scenario = load_scenario("paper-constant")
    assert scenario.sensing == SensingConfig()
    assert not scenario.sensing.realistic


def test_overrides_reach_the_parameters() -> None:
    scenario = load_scenario(
        "station-keeping",
        ["sensing.mode=realistic", "sensing.imu.rate_hz=100", "sensing.dvl.water_track=false",
         "sensing.usbl.transceiver_m=[1, 2, 3]"],
    )  # fmt: skip
    sensing = scenario.sensing
    assert sensing.realistic and sensing.imu.rate_hz == 100.0
    assert sensing.dvl.water_track is False and sensing.dvl.bottom_track is True
    assert sensing.usbl.transceiver_m == (1.0, 2.0, 3.0)
    assert decimations(sensing, scenario.control_rate_hz) == (10, 20, 200, 100, 1000, 500)


BAD = [
    ("sensing.mode=perfect", "sensing.mode", "ideal"),
    ("sensing.imu.rate_hz=0", "sensing.imu.rate_hz", "> 0 Hz"),
    ("sensing.imu.rate_hz=300", "sensing.imu.rate_hz", "divides control_rate_hz"),
    ("sensing.ahrs.heading_std_deg=-1", "sensing.ahrs.heading_std_deg", ">= 0"),
    ("sensing.dvl.dropout_probability=1", "sensing.dvl.dropout_probability", "[0, 1)"),
    ("sensing.dvl.bottom_track=1", "sensing.dvl.bottom_track", "true or false"),
    ("sensing.dvl.rate=5", "sensing.dvl.rate", "unknown key"),
    ("sensing.depth.std_m='a'", "sensing.depth.std_m", "finite number"),
    ("sensing.usbl.latency_s=1.5", "sensing.usbl.latency_s", "< 1 / rate_hz"),
    ("sensing.usbl.transceiver_m=[1, 2]", "sensing.usbl.transceiver_m", "3 numbers"),
    ("sensing.gps.rate_hz=1", "sensing.gps", "unknown key"),
    ("sensing.imu=3", "sensing.imu", "expected a table"),
]


@pytest.mark.parametrize(("override", "field", "expected"), BAD)
def test_bad_sensing_parameters_name_the_file_and_the_field(
    override: str, field: str, expected: str
) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario("station-keeping", ["sensing.mode=realistic", override], check_vehicle=False)
    error = info.value
    assert error.field == field
    assert expected in error.reason
    assert "station-keeping.toml" in str(error) and "\n" not in str(error)


def test_the_cli_exits_2_with_one_line_and_writes_nothing(tmp_path, user_error) -> None:
    out = tmp_path / "out"
    argv = ["run", "station-keeping", "--controller", "smc", "--out", str(out), "-q",
            "--set", "sensing.mode=realistic", "--set", "sensing.depth.rate_hz=-10"]  # fmt: skip
    line = user_error(argv, out)
    assert "sensing.depth.rate_hz" in line and "station-keeping.toml" in line
