"""Model checks in the style of mujoco_menagerie's model tests, plus B, allocation and currents."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from odin_sim.assets import ODIN_XML, SCENE_XML
from odin_sim.hydro.allocation import allocate, allocation_matrix
from odin_sim.hydro.currents import (
    ConstantCurrent,
    NoCurrent,
    PerAxisCurrent,
    SineNoiseCurrent,
    WindowedCurrent,
)
from odin_sim.hydro.model import THRUSTER_NAMES, build_model
from odin_sim.hydro.simulator import Simulator

NOISY_SINE = SineNoiseCurrent(
    amplitude_mps=(0.05, 0.05, 0.02),
    frequency_hz=0.1,
    mean_mps=(0.02, 0.0, 0.0),
    noise_std_mps=(0.03, 0.02, 0.01),
    seed=42,
)


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters that are not zero, by warning name."""
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(len(data.warning))
        if data.warning[i].number
    }


@pytest.mark.parametrize("xml", [ODIN_XML, SCENE_XML], ids=["odin", "scene"])
def test_bare_model_random_controls_raise_no_warning(xml) -> None:
    """The MJCF alone (no hydro), random controls over the full range for 3 s."""
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    low, high = model.actuator_ctrlrange.T
    for _ in range(150):
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, nstep=20)
    assert _warnings(data) == {}
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
def test_simulator_random_thrusts_raise_no_warning_and_no_nan(compiled: bool) -> None:
    """Random commands up to ±60 N (beyond the 50 N limit) at 50 Hz for 4 s, noisy current."""
    sim = Simulator(current=NOISY_SINE, compiled=compiled)
    rng = np.random.default_rng(1)
    for _ in range(200):
        sim.set_thrusts(rng.uniform(-60.0, 60.0, size=8))
        sim.step(20)
        assert np.all(np.isfinite(sim.data.qpos)) and np.all(np.isfinite(sim.data.qvel))
    assert _warnings(sim.data) == {}
    assert np.all(np.isfinite(sim.data.act))
    assert np.abs(sim.thrust).max() <= 50.0
    assert np.abs(sim.thrust_command).max() == pytest.approx(50.0)


def test_every_element_is_named() -> None:
    """Every body, joint, geom, site, actuator and sensor has a unique, non-empty name."""
    model = build_model().model
    kinds = {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_SENSOR: model.nsensor,
    }
    for kind, count in kinds.items():
        names = [mujoco.mj_id2name(model, kind, i) for i in range(count)]
        assert all(names), (kind, names)
        assert len(set(names)) == len(names), (kind, names)
    actuators = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    assert tuple(actuators) == THRUSTER_NAMES
    for i in range(model.nu):  # a thruster's site and actuator share a name
        site = model.actuator_trnid[i, 0]
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, site) == actuators[i]


def test_configuration_matrix_has_rank_six() -> None:
    """B (6x8) from the sites: rank 6, unit force columns, moment columns r × e."""
    vehicle = build_model()
    B = vehicle.configuration_matrix
    assert B.shape == (6, 8)
    assert np.linalg.matrix_rank(B) == 6
    np.testing.assert_allclose(np.linalg.norm(B[:3], axis=0), 1.0, atol=1e-6)
    # column k against the realized generalized force of thruster k alone, from MuJoCo
    model = vehicle.model
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for k in range(8):
        data.act[:] = 0.0
        data.act[k] = 1.0
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.qfrc_actuator[:6], B[:, k], atol=1e-12)


def test_allocation_reproduces_an_attainable_wrench() -> None:
    """u = W⁻¹Bᵀ(BW⁻¹Bᵀ)⁻¹τ within the limits: B·u = τ to 1e-9, no scaling."""
    sim = Simulator()
    B = sim.vehicle.configuration_matrix
    pinv = allocation_matrix(B)
    rng = np.random.default_rng(5)
    for _ in range(20):
        tau = rng.normal(size=6) * np.array([20, 20, 20, 5, 5, 5])
        u = np.empty(8)
        scale = allocate(tau, pinv, sim.vehicle.max_thrust, u)
        assert scale == 1.0
        assert np.abs(u).max() < 50.0
        np.testing.assert_allclose(B @ u, tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(sim.set_wrench(tau), tau, rtol=0, atol=1e-9)
        np.testing.assert_allclose(sim.thrust_command, u, rtol=0, atol=1e-12)


def test_allocation_scales_an_unattainable_wrench_along_its_direction() -> None:
    """Beyond the limit, the commanded wrench is the request scaled down (direction kept)."""
    sim = Simulator()
    tau = np.array([300.0, -100.0, 50.0, 10.0, -20.0, 40.0])
    commanded = sim.set_wrench(tau)
    assert np.abs(sim.thrust_command).max() == pytest.approx(50.0)
    ratio = commanded / tau
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
    assert 0.0 < ratio[0] < 1.0


def test_sine_noise_current_same_seed_is_bit_identical() -> None:
    """Same seed: the same samples bit for bit; another seed: other samples."""
    v1, a1 = NOISY_SINE.realize(0.001, 5000)
    v2, a2 = dataclasses.replace(NOISY_SINE).realize(0.001, 5000)
    assert v1.tobytes() == v2.tobytes()
    assert a1.tobytes() == a2.tobytes()
    v3, _ = dataclasses.replace(NOISY_SINE, seed=43).realize(0.001, 5000)
    assert np.abs(v3 - v1).max() > 1e-3


CURRENTS = {
    "none": NoCurrent(),
    "constant": ConstantCurrent((0.1, -0.2, 0.05)),
    "sine_noise": NOISY_SINE,
    "windowed": WindowedCurrent(NOISY_SINE, start_s=0.5, end_s=2.0, ramp_s=0.3),
    "per_axis": PerAxisCurrent(x=NOISY_SINE, z=ConstantCurrent((0.0, 0.0, 0.1))),
}


@pytest.mark.parametrize("name", list(CURRENTS))
def test_realize_is_prefix_consistent(name: str) -> None:
    """The first m rows of realize(dt, n > m) are realize(dt, m), bit for bit."""
    current = CURRENTS[name]
    for m, n in [(1, 2), (1000, 3000), (2048, 4096)]:
        v_m, a_m = current.realize(0.001, m)
        v_n, a_n = current.realize(0.001, n)
        assert v_n.shape == (n, 3) and a_n.shape == (n, 3)
        assert v_n[:m].tobytes() == v_m.tobytes()
        assert a_n[:m].tobytes() == a_m.tobytes()


def test_stepping_in_pieces_equals_stepping_at_once() -> None:
    """The simulator re-realizes its current as it runs; pieces and one go agree bit for bit."""
    thrusts = np.array([5.0, -3.0, 2.0, 4.0, 1.0, -2.0, 3.0, 0.5])
    one = Simulator(current=NOISY_SINE)
    one.set_thrusts(thrusts)
    one.step(3000)
    pieces = Simulator(current=NOISY_SINE)
    pieces.set_thrusts(thrusts)
    for n in (1, 999, 1000, 1000):
        pieces.step(n)
    assert one.data.qpos.tobytes() == pieces.data.qpos.tobytes()
    assert one.data.qvel.tobytes() == pieces.data.qvel.tobytes()


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
def test_mujocos_sensors_off_leave_the_motion_unchanged_to_the_bit(compiled: bool) -> None:
    """``mujoco_sensors=False`` (what every run uses) skips MuJoCo's sensor stage only: the
    state after 2 s of random thrusts in a noisy current is the same to the bit as with the
    sensors computed, and the sensors read zero instead of the vehicle's motion."""
    rng = np.random.default_rng(3)
    commands = rng.uniform(-40.0, 40.0, size=(20, 8))
    sims = {on: Simulator(current=NOISY_SINE, compiled=compiled, mujoco_sensors=on)
            for on in (True, False)}  # fmt: skip
    for sim in sims.values():
        for thrusts in commands:
            sim.set_thrusts(thrusts)
            sim.step(100)
    with_sensors, without = sims[True].data, sims[False].data
    for field in ("qpos", "qvel", "act", "qacc", "qfrc_applied"):
        assert getattr(with_sensors, field).tobytes() == getattr(without, field).tobytes(), field
    assert np.abs(with_sensors.sensor("imu_gyro").data).max() > 1e-3
    assert not without.sensordata.any()
