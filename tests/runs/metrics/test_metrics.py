"""Run metrics against closed forms: convergence, two-norms, chattering, effort, windows."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.runs.metrics.run_metrics import (
    PAPER_TABLE,
    MetricSettings,
    comparison_table,
    compute_metrics,
    convergence_time,
    decimation_indices,
)
from odin_sim.runs.signals import RunSignals

NAN = float("nan")
REQUIRED_KEYS = {
    "max_error_m",
    "convergence_time_s",
    "force_norm_N",
    "moment_norm_Nm",
    "force_rms_N",
    "moment_rms_Nm",
    "chattering",
    "thruster_effort",
    "inside_region_fraction",
    "norm_sample_rate_hz",
}


def make_signals(
    time_s: np.ndarray,
    *,
    position_error: np.ndarray | None = None,
    wrench_realized: np.ndarray | None = None,
    thrust: np.ndarray | None = None,
    thrust_command: np.ndarray | None = None,
    region_radius_m: float = NAN,
    window: tuple[float, float] = (NAN, NAN),
) -> RunSignals:
    """A RunSignals with zeros wherever a signal is not given."""
    n = time_s.shape[0]

    def given(x: np.ndarray | None, width: int) -> np.ndarray:
        return np.zeros((n, width)) if x is None else np.asarray(x, dtype=float)

    return RunSignals(
        time_s=time_s,
        eta=np.zeros((n, 6)),
        nu=np.zeros((n, 6)),
        position_desired=np.zeros((n, 3)),
        position_error=given(position_error, 3),
        wrench_command=np.zeros((n, 6)),
        wrench_realized=given(wrench_realized, 6),
        thrust_command=given(thrust_command, 8),
        thrust=given(thrust, 8),
        current=np.zeros((n, 3)),
        sliding=np.zeros((n, 6)),
        region_radius_m=region_radius_m,
        perturbation_window_s=window,
    )


def times(duration_s: float, rate_hz: float) -> np.ndarray:
    return np.arange(round(duration_s * rate_hz) + 1) / rate_hz


# ---------------------------------------------------------------------------------------------
# Convergence


def test_exponential_error_converges_at_tau_ln_e0_over_tol() -> None:
    rate, tau, e0 = 100.0, 1.5, 0.5
    settings = MetricSettings(convergence_tolerance_m=0.02)
    t = times(12.0, rate)
    e = e0 * np.exp(-t / tau)
    direction = np.array([1.0, 2.0, 2.0]) / 3.0  # unit vector
    run = make_signals(t, position_error=np.outer(e, direction))
    m = compute_metrics(run, settings)

    expected = tau * math.log(e0 / 0.02)
    assert expected - 1e-9 <= m["convergence_time_s"] <= expected + 1.0 / rate
    for axis, c in zip("xyz", direction, strict=True):
        expected_axis = tau * math.log(e0 * c / 0.02)
        got = m["convergence_time_axis_s"][axis]
        assert expected_axis - 1e-9 <= got <= expected_axis + 1.0 / rate
    assert m["max_error_m"] == pytest.approx(e0)


def test_convergence_is_measured_from_the_window_start() -> None:
    rate, tau, e0, start = 50.0, 2.0, 0.3, 10.0
    t = times(40.0, rate)
    e = np.where(t >= start, e0 * np.exp(-(t - start) / tau), 0.0)
    run = make_signals(t, position_error=np.c_[e, 0 * e, 0 * e], window=(start, 40.0))
    m = compute_metrics(run)
    expected = tau * math.log(e0 / 0.02)
    assert expected - 1e-9 <= m["convergence_time_s"] <= expected + 1.0 / rate
    # Over the whole run the error first rises from 0 at t = start: measured from t = 0.
    assert m["whole_run"]["convergence_time_s"] == pytest.approx(start + expected, abs=1 / rate)


def test_settling_and_recovery_are_measured_to_the_end_of_the_run() -> None:
    """An error held at 0.1 m during the window [10, 30] s, then decaying with τ = 2 s.

    It never converges inside the window (None); it settles ``20 + τ ln(0.1/0.02)`` s after the
    window starts and ``τ ln(0.1/0.02)`` s after it ends.
    """
    rate, tau, level, start, end = 50.0, 2.0, 0.1, 10.0, 30.0
    t = times(60.0, rate)
    e = np.where((t >= start) & (t <= end), level, 0.0)
    e = np.where(t > end, level * np.exp(-(t - end) / tau), e)
    m = compute_metrics(make_signals(t, position_error=np.c_[e, 0 * e, 0 * e], window=(start, end)))
    decay = tau * math.log(level / 0.02)
    assert m["convergence_time_s"] is None
    assert decay - 1e-9 <= m["recovery_time_s"] <= decay + 1.0 / rate
    assert (end - start) + decay - 1e-9 <= m["settling_time_s"] <= (end - start) + decay + 1 / rate


def test_settling_and_recovery_are_none_without_a_window() -> None:
    t = times(5.0, 10.0)
    m = compute_metrics(make_signals(t))
    assert m["settling_time_s"] is None and m["recovery_time_s"] is None


def test_convergence_never_settles_is_none_and_never_leaves_is_zero() -> None:
    t = times(5.0, 10.0)
    assert convergence_time(t, np.full(t.size, 0.5), 0.02) is None
    assert convergence_time(t, np.full(t.size, 0.01), 0.02) == 0.0
    # Leaves and comes back: the final entry counts, not the first.
    e = np.full(t.size, 0.01)
    e[10:20] = 1.0
    assert convergence_time(t, e, 0.02) == pytest.approx(t[20])


def test_region_controller_converges_to_r_plus_tolerance() -> None:
    t = times(20.0, 20.0)
    e = 0.205 + 0.5 * np.exp(-t)  # settles on the boundary of r = 0.2, inside r + 0.01
    err = np.c_[0 * e, 0 * e, e]
    region = compute_metrics(make_signals(t, position_error=err, region_radius_m=0.2))
    point = compute_metrics(make_signals(t, position_error=err))
    expected = math.log(0.5 / 0.005)
    assert expected - 1e-9 <= region["convergence_time_s"] <= expected + 1 / 20
    assert region["convergence_threshold_m"] == pytest.approx(0.01)  # on the distance to r
    assert region["convergence_threshold_axis_m"]["z"] == pytest.approx(0.21)
    assert region["region_radius_m"] == pytest.approx(0.2)
    assert region["max_excess_m"] == pytest.approx(0.505)
    assert point["convergence_time_s"] is None
    assert point["region_radius_m"] is None
    assert point["max_excess_m"] == pytest.approx(point["max_error_m"])


# ---------------------------------------------------------------------------------------------
# Force and moment


@pytest.mark.parametrize("norm_rate", [10.0, 3.0])
def test_constant_force_two_norm_rms_and_integral(norm_rate: float) -> None:
    rate, start, end = 100.0, 2.0, 7.0
    t = times(10.0, rate)
    on = (t >= start - 1e-9) & (t <= end + 1e-9)
    wrench = np.zeros((t.size, 6))
    wrench[on, :3] = [3.0, 4.0, 0.0]  # |F| = 5 N
    wrench[on, 3:] = [0.0, 0.0, -2.0]  # |M| = 2 N m
    run = make_signals(t, wrench_realized=wrench, window=(start, end))
    m = compute_metrics(run, MetricSettings(norm_sample_rate_hz=norm_rate))

    duration = end - start
    for key, value in (("force", 5.0), ("moment", 2.0)):
        norm_key = "force_norm_N" if key == "force" else "moment_norm_Nm"
        rms_key = "force_rms_N" if key == "force" else "moment_rms_Nm"
        integral_key = "force_integral_Ns" if key == "force" else "moment_integral_Nms"
        lo = value * math.sqrt(duration * norm_rate - 1)
        hi = value * math.sqrt(duration * norm_rate + 1)
        assert lo <= m[norm_key] <= hi
        assert m[rms_key] == pytest.approx(value)
        assert m[integral_key] == pytest.approx(value * duration)
        # Whole run: zero outside the window, the trapezoid adds at most one sample's worth.
        whole = m["whole_run"]
        assert lo <= whole[norm_key] <= value * math.sqrt(duration * norm_rate + 2)
        assert whole[integral_key] == pytest.approx(value * duration, abs=value / rate)
        assert whole[rms_key] == pytest.approx(value * math.sqrt(on.sum() / t.size))
    assert m["norm_sample_rate_hz"] == norm_rate
    assert m["norm_sample_count"] == math.floor(duration * norm_rate) + 1


def test_decimation_is_an_exact_stride_when_the_rate_divides() -> None:
    np.testing.assert_array_equal(decimation_indices(101, 100.0, 10.0), np.arange(0, 101, 10))
    idx = decimation_indices(101, 100.0, 3.0)  # nearest samples to m / 3 s
    np.testing.assert_array_equal(idx, [0, 33, 67, 100])
    with pytest.raises(ValueError, match="norm_sample_rate_hz"):
        decimation_indices(101, 100.0, 200.0)


def test_norm_rate_above_signal_rate_is_rejected() -> None:
    run = make_signals(times(2.0, 10.0))
    with pytest.raises(ValueError, match="norm_sample_rate_hz"):
        compute_metrics(run, MetricSettings(norm_sample_rate_hz=50.0))


# ---------------------------------------------------------------------------------------------
# Thrusters


def square_wave(t: np.ndarray, amplitude: float, freq: float, n: int = 8) -> np.ndarray:
    phases = 0.1 + 0.37 * np.arange(n)  # no zero crossing falls on a sample
    return amplitude * np.sign(np.sin(2 * np.pi * freq * t[:, None] + phases[None, :]))


def test_square_wave_thrust_chattering_is_4_a_f_per_thruster() -> None:
    rate, duration, amp, freq = 1000.0, 10.0, 2.0, 1.5
    t = times(duration, rate)
    thrust = square_wave(t, amp, freq)
    command = square_wave(t, 3.0 * amp, 2 * freq)
    m = compute_metrics(make_signals(t, thrust=thrust, thrust_command=command))
    one_jump = 8 * 2 * amp / duration  # one transition more or fewer per thruster
    assert m["chattering"] == pytest.approx(8 * 4 * amp * freq, abs=one_jump)
    assert m["chattering_command"] == pytest.approx(8 * 4 * 3 * amp * 2 * freq, abs=3 * one_jump)


def test_smooth_thrust_does_not_chatter() -> None:
    t = times(10.0, 100.0)
    thrust = np.outer(t / 10.0, np.ones(8))  # ramp 0 -> 1 N on each thruster
    m = compute_metrics(make_signals(t, thrust=thrust, thrust_command=thrust))
    assert m["chattering"] == pytest.approx(8 * 1.0 / 10.0)
    assert m["chattering_command"] == pytest.approx(m["chattering"])


def test_constant_thrust_effort() -> None:
    u = np.array([1.0, -2.0, 3.0, -4.0, 0.5, 0.0, -1.5, 2.5])
    t = times(6.0, 50.0)
    run = make_signals(t, thrust=np.tile(u, (t.size, 1)), window=(1.0, 5.0))
    m = compute_metrics(run)
    assert m["thruster_effort"] == pytest.approx(np.abs(u).sum() * 4.0)
    assert m["thruster_effort_sq"] == pytest.approx((u**2).sum() * 4.0)
    assert m["whole_run"]["thruster_effort"] == pytest.approx(np.abs(u).sum() * 6.0)
    assert m["chattering"] == 0.0


# ---------------------------------------------------------------------------------------------
# Inside fraction and error statistics


def test_inside_fraction_and_error_statistics_point_controller() -> None:
    t = times(9.9, 10.0)  # 100 samples
    e = np.where(np.arange(t.size) < 40, 0.01, 0.5)
    m = compute_metrics(make_signals(t, position_error=np.c_[0 * e, e, 0 * e]))
    assert m["inside_region_fraction"] == pytest.approx(0.4)
    assert m["mean_error_m"] == pytest.approx(0.4 * 0.01 + 0.6 * 0.5)
    assert m["rms_error_m"] == pytest.approx(math.sqrt(0.4 * 0.01**2 + 0.6 * 0.5**2))
    assert m["max_error_m"] == pytest.approx(0.5)


def test_inside_fraction_region_controller_uses_r_plus_tolerance() -> None:
    t = times(9.9, 10.0)  # 100 samples
    e = np.select([np.arange(t.size) < 30, np.arange(t.size) < 70], [0.1, 0.209], 0.22)
    run = make_signals(t, position_error=np.c_[e, 0 * e, 0 * e], region_radius_m=0.2)
    assert compute_metrics(run)["inside_region_fraction"] == pytest.approx(0.7)
    wide = MetricSettings(region_tolerance_m=0.05)
    assert compute_metrics(run, wide)["inside_region_fraction"] == pytest.approx(1.0)


# ---------------------------------------------------------------------------------------------
# Windows, settings, output


def test_nan_window_makes_the_perturbation_section_the_whole_run() -> None:
    t = times(5.0, 20.0)
    rng = np.random.default_rng(0)
    run = make_signals(
        t,
        position_error=rng.normal(size=(t.size, 3)),
        wrench_realized=rng.normal(size=(t.size, 6)),
        thrust=rng.normal(size=(t.size, 8)),
    )
    m = compute_metrics(run)
    assert m["perturbation"] == m["whole_run"]
    assert m["perturbation_is_whole_run"] is True
    assert m["perturbation_window_s"] is None
    for key in m["whole_run"]:
        assert m[key] == m["whole_run"][key]


def test_window_selects_its_samples_and_clips_to_the_run() -> None:
    t = times(10.0, 10.0)
    e = np.where((t > 3.0) & (t < 4.0), 1.0, 0.0)  # a bump inside the window
    run = make_signals(t, position_error=np.c_[e, e, e], window=(2.0, 20.0))
    m = compute_metrics(run)
    assert m["window_s"] == [pytest.approx(2.0), pytest.approx(10.0)]
    assert m["n_samples"] == 81
    assert m["perturbation_is_whole_run"] is False
    assert m["perturbation_window_s"] == [2.0, 20.0]
    outside = compute_metrics(make_signals(t, position_error=np.c_[e, e, e], window=(5.0, 9.0)))
    assert outside["max_error_m"] == 0.0
    assert outside["whole_run"]["max_error_m"] == pytest.approx(math.sqrt(3.0))


@pytest.mark.parametrize("window", [(NAN, 3.0), (5.0, 2.0), (20.0, 30.0)])
def test_bad_windows_are_rejected(window: tuple[float, float]) -> None:
    with pytest.raises(ValueError, match="perturbation_window_s"):
        compute_metrics(make_signals(times(10.0, 10.0), window=window))


def test_settings_defaults() -> None:
    s = MetricSettings()
    assert (s.norm_sample_rate_hz, s.convergence_tolerance_m, s.region_tolerance_m) == (
        10.0,
        0.02,
        0.01,
    )


@pytest.mark.parametrize(
    "field", ["norm_sample_rate_hz", "convergence_tolerance_m", "region_tolerance_m"]
)
@pytest.mark.parametrize("value", [0.0, -1.0, NAN, math.inf, "1", True])
def test_settings_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        MetricSettings(**{field: value})


def test_bad_signal_shapes_name_the_signal() -> None:
    t = times(1.0, 10.0)
    with pytest.raises(ValueError, match="wrench_realized"):
        compute_metrics(make_signals(t, wrench_realized=np.zeros((t.size, 3))))


def test_output_is_json_without_nan_even_for_a_diverged_run() -> None:
    t = times(3.0, 10.0)
    thrust = np.ones((t.size, 8))
    thrust[-5:] = np.nan  # a run that blew up
    error = np.full((t.size, 3), 0.3)
    run = make_signals(t, position_error=error, thrust=thrust, window=(1.0, 3.0))
    m = compute_metrics(run)
    assert REQUIRED_KEYS <= m.keys()
    assert REQUIRED_KEYS <= m["perturbation"].keys() and REQUIRED_KEYS <= m["whole_run"].keys()
    assert m["convergence_time_s"] is None
    assert m["thruster_effort"] is None
    json.dumps(m, allow_nan=False)


# ---------------------------------------------------------------------------------------------
# Comparison table


def test_paper_table_holds_the_papers_figures() -> None:
    def column(key: str) -> list[float | None]:
        return [PAPER_TABLE[c][key] for c in PAPER_CONTROLLERS]

    assert column("force_norm_N") == [442.45, 440.13, 463.45, 356.72]
    assert column("moment_norm_Nm") == [449.58, 463.97, 172.27, 65.02]
    assert column("max_error_m") == [0.3, 0.3, 0.4, 0.02]
    assert column("convergence_time_s") == [180.0, None, 30.0, 5.0]
    assert PAPER_TABLE["smc"]["convergence_time_z_s"] == 15.0


def test_comparison_table_renders_every_controller_and_the_ratios() -> None:
    t = times(10.0, 10.0)
    metrics = {}
    for scale, name in zip((4.0, 3.0, 2.0, 1.0), PAPER_CONTROLLERS, strict=True):
        wrench = np.tile([scale, 0, 0, 0, 0, 2 * scale], (t.size, 1))
        metrics[name] = compute_metrics(make_signals(t, wrench_realized=wrench))
    text = comparison_table(metrics, PAPER_TABLE)
    for name in PAPER_CONTROLLERS:
        assert sum(line.startswith(name + " ") for line in text.splitlines()) == 5
    for paper_value in ("442.45", "65.02", "180.0", "0.300"):
        assert paper_value in text
    smc_force_row = next(line for line in text.splitlines() if line.startswith("smc "))
    cells = smc_force_row.split()
    # sim, paper, sim ratio, paper ratio (442.45 / 356.72 = 1.24), RMS, RMS ratio; the sim
    # two-norm of a constant 4 N over 101 samples at 10 Hz is 4 √101 = 40.20 N
    assert cells[1] == "40.20"
    assert cells[2] == "442.45"
    assert cells[3] == "4.00"
    assert cells[4] == f"{442.45 / 356.72:.2f}" == "1.24"
    assert cells[5] == "4.000" and cells[6] == "4.00"
    for header in ("sim [N]", "paper [N m]", "sim [m]", "paper [s]", "chattering [N/s]"):
        assert header in text
    assert "10 Hz" in text


def test_comparison_table_marks_missing_figures() -> None:
    t = times(2.0, 10.0)
    run = make_signals(t, position_error=np.full((t.size, 3), 1.0))
    text = comparison_table({"stsmc": compute_metrics(run)}, PAPER_TABLE)
    convergence = text.split("Convergence")[1]
    stsmc_row = next(line for line in convergence.splitlines() if line.startswith("stsmc "))
    assert stsmc_row.split()[1] == "never"
    fuzzy_row = next(line for line in convergence.splitlines() if line.startswith("fuzzy_smc "))
    assert fuzzy_row.split()[1:3] == ["n/a", "n/a"]


def test_comparison_table_puts_each_figure_under_its_own_header() -> None:
    """Every measured figure a distinct number, so that a cell under the wrong header (or a
    ratio to the wrong controller) shows: each block's stsmc row, cell by cell."""
    keys = [
        "force_norm_N", "force_rms_N", "moment_norm_Nm", "moment_rms_Nm", "max_error_m",
        "max_excess_m", "convergence_time_s", "settling_time_s", "recovery_time_s",
        "chattering", "chattering_command", "thruster_effort", "inside_region_fraction",
    ]  # fmt: skip
    mine = {k: 1.0 + i for i, k in enumerate(keys)}
    mine["convergence_time_axis_s"] = {"x": 50.0, "y": 60.0, "z": 70.0}
    reference = {k: 2.0 * v for k, v in mine.items() if k != "convergence_time_axis_s"}
    reference["convergence_time_axis_s"] = {"x": 1.0, "y": 1.0, "z": 1.0}
    for figures in (mine, reference):
        figures["norm_sample_rate_hz"] = 10.0
    paper = {"stsmc": {"force_norm_N": 300.0, "convergence_time_z_s": 12.0},
             "region_stsmc": {"force_norm_N": 100.0}}  # fmt: skip
    text = comparison_table({"stsmc": mine, "region_stsmc": reference}, paper)
    rows = [line.split()[1:] for line in text.splitlines() if line.startswith("stsmc ")]
    assert rows == [
        ["1.00", "300.00", "0.50", "3.00", "2.000", "0.50"],  # force: sim, paper, ratios, RMS
        ["3.00", "n/a", "0.50", "n/a", "4.000", "0.50"],  # moment
        ["5.000", "n/a", "0.50", "n/a", "6.000"],  # maximum error, beyond r
        ["7.0", "n/a", "0.50", "n/a", "70.0", "12.0", "8.0", "9.0"],  # times: z, settle, recover
        ["10.00", "0.50", "11.00", "12.00", "0.50", "13.000"],  # simulation only
    ]
