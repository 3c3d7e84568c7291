"""Each sensor's output against its parameters: noise σ, bias drift, rate, dropouts, gravity.

Statistics over n samples: a sample standard deviation is within 4/√(2n) of σ (relative),
a dropout fraction within 4√(p(1 − p)/n) of p (4σ bounds: a correct model fails ~1e-4).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from odin_sim.common.frames import quat_error, quat_from_euler_into, rotation_matrix
from odin_sim.hydro.sensing.layout import (
    C_AHRS,
    C_BT,
    C_BT_LOST,
    C_DEPTH,
    C_IMU,
    C_USBL,
    C_WT,
    C_WT_LOST,
    S_COUNT,
    S_IMU,
)
from odin_sim.hydro.sensing.replay import replay
from odin_sim.hydro.sensing.sensors import (
    ahrs_sample,
    depth_sample,
    dvl_sample,
    imu_sample,
    usbl_sample,
)
from odin_sim.hydro.sensing.stage import draw_noise, parameter_vector, state_vector
from odin_sim.hydro.simulator import Simulator
from odin_sim.runs.config.scenario import load_scenario

N = 20000
RNG_SEED = 7
GRAVITY = 9.81


def _scenario(*overrides: str):
    return load_scenario("station-keeping", ["sensing.mode=realistic", *overrides],
                         check_vehicle=False)  # fmt: skip


def _params(scenario) -> np.ndarray:
    return parameter_vector(scenario.sensing, 0.0, scenario.control_rate_hz, GRAVITY)


def _assert_std(samples: np.ndarray, sigma: float) -> None:
    n = samples.shape[0]
    assert np.std(samples, axis=0) == pytest.approx(np.full(samples.shape[1:], sigma),
                                                    rel=4.0 / math.sqrt(2 * n))  # fmt: skip


def test_imu_white_noise_and_bias_random_walk() -> None:
    scenario = _scenario()
    imu = scenario.sensing.imu
    params = _params(scenario)
    dt = 1.0 / imu.rate_hz
    noise = np.random.default_rng(RNG_SEED).standard_normal((N, 12))
    omega = np.array([0.1, -0.2, 0.3])
    force = np.array([0.0, 0.0, GRAVITY])
    bias = np.array([1e-3, -2e-3, 0.5e-3, 0.01, -0.02, 0.03])
    out, biases = np.empty((N, 6)), np.empty((N + 1, 6))
    biases[0] = bias
    for k in range(N):
        imu_sample(omega, force, bias, noise[k], params, dt, out[k])
        biases[k + 1] = bias
    white = out - np.concatenate([omega, force]) - biases[:-1]
    _assert_std(white[:, :3], imu.gyro_noise_rad_s_rthz * math.sqrt(imu.rate_hz))
    _assert_std(white[:, 3:], imu.accel_noise_mps2_rthz * math.sqrt(imu.rate_hz))
    steps = np.diff(biases, axis=0)
    _assert_std(steps[:, :3], imu.gyro_bias_walk_rad_s_rts * math.sqrt(dt))
    _assert_std(steps[:, 3:], imu.accel_bias_walk_mps2_rts * math.sqrt(dt))
    # the output itself drifts with the bias: block means follow the walking bias
    blocks = out.reshape(20, N // 20, 6).mean(axis=1) - np.concatenate([omega, force])
    true_blocks = biases[:-1].reshape(20, N // 20, 6).mean(axis=1)
    white_of_mean = imu.accel_noise_mps2_rthz * math.sqrt(imu.rate_hz / (N // 20))
    assert np.abs(blocks - true_blocks)[:, 3:].max() < 5 * white_of_mean


def test_ahrs_noise_per_axis() -> None:
    scenario = _scenario()
    ahrs = scenario.sensing.ahrs
    params = _params(scenario)
    noise = np.random.default_rng(RNG_SEED).standard_normal((N, 3))
    q = np.empty(4)
    quat_from_euler_into(0.3, -0.2, 2.0, q)
    q_m, err = np.empty(4), np.empty((N, 3))
    for k in range(N):
        ahrs_sample(q, noise[k], params, q_m)
        quat_error(q, q_m, err[k])
    rp, heading = math.radians(ahrs.roll_pitch_std_deg), math.radians(ahrs.heading_std_deg)
    _assert_std(err[:, :2], rp)
    _assert_std(err[:, 2:], heading)


def test_dvl_noise_proportional_to_speed_plus_floor_and_dropouts() -> None:
    scenario = _scenario("sensing.dvl.dropout_probability=0.2")
    dvl = scenario.sensing.dvl
    params = _params(scenario)
    rng = np.random.default_rng(RNG_SEED)
    noise = np.concatenate([rng.standard_normal((N, 6)), rng.random((N, 2))], axis=1)
    R = rotation_matrix(0.1, -0.05, 1.2)
    v_world = np.array([0.6, 0.3, -0.1])
    current = np.array([0.05, 0.05, 0.05])
    out, valid = np.empty((N, 6)), np.empty((N, 2))
    for k in range(N):
        dvl_sample(R, v_world, current, noise[k], params, out[k], valid[k])
    bottom, water = R.T @ v_world, R.T @ (v_world - current)
    _assert_std(out[:, :3] - bottom,
                dvl.bottom_scale * np.linalg.norm(bottom) + dvl.bottom_floor_mps)  # fmt: skip
    _assert_std(out[:, 3:] - water,
                dvl.water_scale * np.linalg.norm(water) + dvl.water_floor_mps)  # fmt: skip
    assert np.abs(np.mean(out[:, :3] - bottom, axis=0)).max() < 1e-3  # unbiased
    p = dvl.dropout_probability
    lost = 1.0 - valid.mean(axis=0)
    assert lost == pytest.approx([p, p], abs=4 * math.sqrt(p * (1 - p) / N))


def test_depth_and_usbl_noise() -> None:
    scenario = _scenario()
    params = _params(scenario)
    noise = np.random.default_rng(RNG_SEED).standard_normal((N, 3))
    depth = np.array([[depth_sample(-3.0, noise[k], params)] for k in range(N)])
    _assert_std(depth + 3.0, scenario.sensing.depth.std_m)
    usbl = scenario.sensing.usbl
    p = np.array(usbl.transceiver_m) + np.array([12.0, -16.0, 0.0])  # 20 m slant range
    fixes = np.empty((N, 3))
    for k in range(N):
        usbl_sample(p, noise[k], params, fixes[k])
    _assert_std(fixes - p, usbl.std_floor_m + usbl.std_per_range * 20.0)


def _at_rest(scenario, duration_s: float, euler: tuple[float, float, float]):
    """The stage on a vehicle at rest at ``euler`` [rad]; returns the stage's state."""
    n = round(duration_s * scenario.control_rate_hz) + 1
    eta = np.tile(np.array([0.0, 0.0, -2.0, *euler]), (n, 1))
    nu, current = np.zeros((n, 6)), np.zeros((n, 3))
    state = state_vector(scenario.sensing)
    noise = draw_noise(scenario.sensing, 3, n, scenario.control_rate_hz)
    replay(eta, nu, current, _params(scenario), state, noise, np.empty((n, 12)),
           np.empty((n, 18)), np.empty(n), np.empty((n, 18)))  # fmt: skip
    return state


def test_sensor_rates_and_usbl_latency_in_the_stage() -> None:
    scenario = _scenario("sensing.dvl.dropout_probability=0")
    counts = _at_rest(scenario, 20.0, (0.0, 0.0, 0.0))[S_COUNT : S_COUNT + 8]
    s = scenario.sensing
    expected = {C_IMU: 20 * s.imu.rate_hz + 1, C_AHRS: 20 * s.ahrs.rate_hz + 1,
                C_BT: 20 * s.dvl.rate_hz + 1, C_WT: 20 * s.dvl.rate_hz + 1,
                C_DEPTH: 20 * s.depth.rate_hz + 1, C_BT_LOST: 0, C_WT_LOST: 0,
                # fixes taken at 0, 1, … 20 s; the one of 20 s arrives after the run
                C_USBL: 20 * s.usbl.rate_hz}  # fmt: skip
    assert {k: counts[k] for k in expected} == expected


def test_accelerometer_at_rest_reads_plus_g_up_like_mujocos_sensor() -> None:
    quiet = [f"sensing.imu.{k}=0" for k in ("gyro_noise_rad_s_rthz", "accel_noise_mps2_rthz",
             "gyro_bias_initial_rad_s", "accel_bias_initial_mps2", "gyro_bias_walk_rad_s_rts",
             "accel_bias_walk_mps2_rts")]  # fmt: skip
    scenario = _scenario(*quiet)
    roll, pitch = math.radians(30.0), math.radians(-20.0)
    state = _at_rest(scenario, 0.1, (roll, pitch, 1.0))
    f = state[S_IMU + 3 : S_IMU + 6]
    expected = rotation_matrix(roll, pitch, 1.0).T @ np.array([0.0, 0.0, GRAVITY])
    np.testing.assert_allclose(f, expected, atol=1e-12)
    # MuJoCo's own accelerometer on the MJCF's IMU site, vehicle neutral and at rest, level
    sim = Simulator()
    sim.step(1)
    mj_accel = sim.data.sensor("imu_accelerometer").data
    np.testing.assert_allclose(mj_accel, [0.0, 0.0, sim.model.opt.gravity[2] * -1.0], atol=1e-6)
    assert mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, "imu") >= 0
