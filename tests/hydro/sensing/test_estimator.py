"""The error-state EKF: consistent over many noise seeds, exact without noise.

Consistency (Bar-Shalom's NEES test): one closed-loop run gives a true trajectory
(``tests/data/sensing-consistency.toml``: ODIN moves 1 m and turns 40° against a constant
current); the realistic stage is replayed on it with ``SEEDS`` noise seeds
(``sensing.replay``, no MuJoCo). With ε_k the NEES of the 18 error states at IMU tick k, a
consistent filter has SEEDS · mean_seeds(ε_k) ~ χ²(18 · SEEDS): the seed-average must lie in
the two-sided 95 % interval at (nearly) every tick, and its time average near 18.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from odin_sim.hydro.sensing.replay import replay
from odin_sim.hydro.sensing.stage import draw_noise, parameter_vector, state_vector
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.paths import DATA

SCENARIO = DATA / "sensing-consistency.toml"
SEEDS = 16
BURN_IN_S = 2.0  # [s] the prior's zero current is a draw of P₀ only from here on
GRAVITY = 9.81


@pytest.fixture(scope="module")
def truth():
    """The true trajectory (the controller sees the exact state; 30 s at 1 kHz)."""
    scenario = load_scenario(SCENARIO, ["sensing.mode=ideal"])
    return run(scenario, "smc").signals


def _replay(signals, overrides: list[str], seed: int):
    scenario = load_scenario(SCENARIO, overrides, check_vehicle=False)
    n = signals.n_samples
    params = parameter_vector(scenario.sensing, 0.0, scenario.control_rate_hz, GRAVITY)
    state = state_vector(scenario.sensing)
    noise = draw_noise(scenario.sensing, seed, n, scenario.control_rate_hz)
    estimate, errors, nees = np.empty((n, 12)), np.empty((n, 18)), np.empty(n)
    replay(signals.eta, signals.nu, signals.current, params, state, noise, estimate, errors,
           nees, np.empty((n, 18)))  # fmt: skip
    return estimate, errors, nees


def test_nees_stays_within_its_chi_square_bounds(truth) -> None:
    nees = np.array([_replay(truth, [], seed)[2] for seed in range(SEEDS)])
    t = truth.time_s
    rows = ~np.isnan(nees[0]) & (t >= BURN_IN_S)
    mean = nees[:, rows].mean(axis=0)
    low, high = chi2.ppf([0.025, 0.975], 18 * SEEDS) / SEEDS
    inside = np.mean((mean > low) & (mean < high))
    # measured: 0.93 inside [15.2, 21.1], time average 16.9 (slightly conservative: the
    # filter lets the current walk, the truth holds it constant)
    assert inside >= 0.90, (inside, mean.mean())
    assert 15.0 < mean.mean() < 21.0


QUIET = [
    "sensing.imu.gyro_noise_rad_s_rthz=0", "sensing.imu.accel_noise_mps2_rthz=0",
    "sensing.imu.gyro_bias_walk_rad_s_rts=0", "sensing.imu.accel_bias_walk_mps2_rts=0",
    "sensing.imu.gyro_bias_initial_rad_s=0", "sensing.imu.accel_bias_initial_mps2=0",
    "sensing.ahrs.roll_pitch_std_deg=0", "sensing.ahrs.heading_std_deg=0",
    "sensing.dvl.bottom_scale=0", "sensing.dvl.bottom_floor_mps=0", "sensing.dvl.water_scale=0",
    "sensing.dvl.water_floor_mps=0", "sensing.dvl.dropout_probability=0", "sensing.depth.std_m=0",
    "sensing.usbl.std_floor_m=0", "sensing.usbl.std_per_range=0", "sensing.usbl.latency_s=0",
    *(f"sensing.{s}.rate_hz=1000" for s in ("imu", "ahrs", "dvl", "depth", "usbl")),
]  # fmt: skip


def test_without_noise_at_1_khz_the_estimate_converges_to_the_truth(truth) -> None:
    estimate, errors, _ = _replay(truth, QUIET, seed=5)
    scenario = load_scenario(SCENARIO, QUIET, check_vehicle=False)
    draw = draw_noise(scenario.sensing, 5, truth.n_samples, 1000.0).init[0]
    # the initial estimate is off by the P₀ draw (0.1 m, 0.01 m/s, 1° scaled normals) …
    assert np.abs(draw[6:9]).max() * scenario.sensing.estimator.initial_position_std_m > 0.01
    late = truth.time_s >= 0.0
    position = np.abs(estimate[late, :3] - truth.eta[late, :3]).max()
    attitude = np.abs(estimate[late, 3:6] - truth.eta[late, 3:6]).max()
    velocity = np.abs(estimate[late, 6:] - truth.nu[late]).max()
    current = np.abs(errors[late, 15:]).max()
    # … and from the first tick's updates on it is the truth (to rounding and variance floor)
    assert position < 1e-9 and attitude < 1e-9 and velocity < 1e-9 and current < 1e-9, (
        position,
        attitude,
        velocity,
        current,
    )
    assert math.isfinite(np.abs(errors).max())


def test_the_late_usbl_fix_is_compared_with_the_estimate_of_its_own_time() -> None:
    """At 0.5 m/s a 0.5 s late fix is 0.25 m behind: used as if current, it biases p̂ by that.

    Straight run along x, level, at constant speed (the stage on this analytic truth): the
    along-track error must average ~0 (measured 0.01 m), not −v·latency = −0.25 m.
    """
    speed, duration = 0.5, 60.0  # [m/s], [s]
    t = np.arange(0.0, duration, 0.001)
    eta = np.zeros((t.size, 6))
    eta[:, 0], eta[:, 2] = speed * t, -2.0
    nu = np.zeros((t.size, 6))
    nu[:, 0] = speed
    truth = type("Truth", (), {"eta": eta, "nu": nu, "current": np.zeros((t.size, 3)),
                               "n_samples": t.size})  # fmt: skip
    errors = [_replay(truth, [], seed)[1][t >= 30.0, 0] for seed in range(4)]
    along = -float(np.mean(errors))  # p̂_x − p_x [m]
    assert abs(along) < 0.08, along
