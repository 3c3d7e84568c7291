"""The Gymnasium environments (``odin_sim.envs``, issue 21): the API, seeding, bad options,
clipped actions, and the episode's metrics against a ``run`` of the same scenario."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import odin_sim.envs
from odin_sim.control.kinematics import rotation_matrix_into
from odin_sim.envs.agent import constant_agent
from odin_sim.envs.options import EnvOptionError
from odin_sim.hydro.allocation import allocate
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run_streaming

SK = "odin_sim/StationKeeping-v0"


def _same(a: object, b: object) -> bool:
    """Equal, NaN equal to NaN, recursively (metrics dicts)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_import_registers_the_three_ids() -> None:
    gym.register_envs(odin_sim.envs)
    for env_id in odin_sim.envs.IDS:
        assert env_id in gym.registry
        assert gym.registry[env_id].vector_entry_point is not None


@pytest.mark.parametrize("action", ["wrench", "thrusts"])
def test_station_keeping_passes_gymnasiums_checker(action: str) -> None:
    env = gym.make(SK, duration_s=5.0, action=action)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.control_period_s == pytest.approx(0.05)
    assert env.unwrapped.timestep_s == pytest.approx(0.001)


def _episode(env_id: str, seed: int, steps: int, **options: object) -> np.ndarray:
    env = gym.make(env_id, **options)
    actions = np.random.default_rng(7).uniform(-0.3, 0.3, (steps, 6)).astype(np.float32)
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        rows += [obs, [reward]]
        if terminated or truncated:
            break
    return np.concatenate(rows)


def test_reset_seed_reproduces_an_episode_bit_for_bit() -> None:
    options = {"duration_s": 5.0, "gust_std_mps": 0.05}
    first = _episode(SK, 3, 100, **options)
    again = _episode(SK, 3, 100, **options)
    other = _episode(SK, 4, 100, **options)
    assert first.shape == again.shape and np.array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


def test_an_unknown_option_names_itself_and_the_known_ones() -> None:
    with pytest.raises(EnvOptionError, match=r"unknown option 'max_speed'.*max_current_mps"):
        gym.make(SK, max_speed=1.0)


@pytest.mark.parametrize(
    ("option", "value", "expected"),
    [
        ("control_period_s", -1.0, r"option control_period_s: expected a finite number > 0"),
        ("action", "torque", r"option action: expected one of .*wrench.*thrusts"),
        ("set", 3, r"option set: expected a list of"),
    ],
)
def test_a_bad_option_value_names_the_option_and_the_expectation(option, value, expected) -> None:
    with pytest.raises(EnvOptionError, match=expected):
        gym.make(SK, **{option: value})


def test_a_bad_override_is_one_option_error() -> None:
    with pytest.raises(EnvOptionError, match=r"option scenario/set: .*thrusters.max_thrust_N"):
        gym.make(SK, set=["thrusters.max_thrust_N=-3"])


def test_actions_outside_the_box_are_clipped_and_counted() -> None:
    env = gym.make(SK, duration_s=2.0).unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(6, 0.5, dtype=np.float32))
    assert not info["action_clipped"] and info["clipped_steps"] == 0
    _, _, _, _, info = env.step(np.array([3.0, 0, 0, 0, 0, -2.0], dtype=np.float32))
    assert info["action_clipped"] and info["clipped_steps"] == 1
    assert env.vehicle.parameters[0] == pytest.approx(env.wrench_max[0])  # clipped to +1
    assert env.vehicle.parameters[5] == pytest.approx(-env.wrench_max[5])
    with pytest.raises(ValueError, match="action: expected finite numbers"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0], dtype=np.float32))


def test_episode_metrics_equal_a_run_of_the_same_scenario_and_constant_wrench() -> None:
    """An episode of one constant action is a ``run_streaming`` of the agent with that wrench
    on the episode's scenario (``info["overrides"]``): the same loop, the same metrics."""
    env = gym.make(SK, duration_s=6.0, max_error_m=50.0).unwrapped
    _, info = env.reset(seed=11)
    overrides = info["overrides"]
    action = np.array([0.2, -0.1, 0.3, 0.0, 0.05, -0.02], dtype=np.float32)
    done = False
    while not done:
        _, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    assert truncated and info["tick"] == 120
    scenario = load_scenario("station-keeping", overrides)
    wrench = action.astype(float) * env.wrench_max
    streamed = run_streaming(scenario, constant_agent(wrench, tracks_region=True))
    assert streamed.metrics["n_samples"] == 120
    assert _same(info["metrics"], streamed.metrics)


SENSED_WITH_FAULT = [
    'current={kind="constant", velocity_mps=[0.05, 0.0, 0.02]}',
    "faults.0.thruster=3",
    'faults.0.kind="dead"',
    "faults.0.at_s=2.0",
    "faults.0.detected_after_s=0.5",
]


def test_sensing_and_faults_pass_through_to_the_episode_and_its_metrics() -> None:
    """Realistic sensing and a dead thruster (``set=``): the episode is the run of the same
    scenario (its noise, estimator and fault included), metrics and all."""
    env = gym.make(
        "odin_sim/Scenario-v0", scenario="station-keeping", sensing="realistic",
        duration_s=4.0, set=SENSED_WITH_FAULT, max_error_m=50.0,
    ).unwrapped  # fmt: skip
    _, info = env.reset(seed=5)
    action = np.array([0.1, 0.2, -0.1, 0.0, 0.0, 0.01], dtype=np.float32)
    done = False
    while not done:
        obs, _, terminated, truncated, step_info = env.step(action)
        done = terminated or truncated
    assert truncated and step_info["tick"] == 80
    scenario = load_scenario("station-keeping", info["overrides"])
    assert scenario.sensing.realistic and scenario.faults.faults
    streamed = run_streaming(scenario, constant_agent(action.astype(float) * env.wrench_max, True))
    assert _same(step_info["metrics"], streamed.metrics)
    assert "estimation" in str(sorted(streamed.metrics)) or streamed.metrics.get("n_samples") == 80
    assert np.all(np.isfinite(obs))


@pytest.mark.parametrize(
    ("env_id", "options"),
    [
        ("odin_sim/PaperTrack-v0", {"case": "a"}),
        ("odin_sim/PaperTrack-v0", {"case": "b"}),
        ("odin_sim/Scenario-v0", {"scenario": "helix", "reward_error": "point"}),
    ],
)
def test_the_other_environments_pass_gymnasiums_checker(env_id: str, options: dict) -> None:
    env = gym.make(env_id, **options)
    check_env(env.unwrapped, skip_render_check=True)


def test_scenario_env_needs_a_well_formed_scenario() -> None:
    with pytest.raises(EnvOptionError, match=r"option scenario: expected a shipped scenario"):
        gym.make("odin_sim/Scenario-v0")
    with pytest.raises(EnvOptionError, match=r"option scenario/set: .*no-such-scenario"):
        gym.make("odin_sim/Scenario-v0", scenario="no-such-scenario")
    with pytest.raises(EnvOptionError, match=r"option scenario: expected a shipped scenario"):
        gym.make("odin_sim/Scenario-v0", scenario=3)


def _vector_rollout(n: int, steps: int, actions: np.ndarray, **options: object) -> tuple:
    venv = gym.make_vec(SK, num_envs=n, vectorization_mode="vector_entry_point", **options)
    obs, _ = venv.reset(seed=20)
    observations, rewards, ends, infos = [obs], [], [], []
    for k in range(steps):
        obs, reward, terminated, truncated, info = venv.step(actions[k])
        observations.append(obs)
        rewards.append(reward)
        ends.append(terminated | truncated)
        infos.append(info)
    return np.array(observations), np.array(rewards), np.array(ends), infos


@pytest.mark.parametrize(("n", "action"), [(1, "wrench"), (3, "wrench"), (2, "thrusts")])
def test_vector_env_steps_each_vehicle_as_the_single_env_with_seed_plus_i(
    n: int, action: str
) -> None:
    """Sub-environment i of ``make_vec`` (one compiled call for all: in parallel for n > 1,
    on the calling thread for n = 1) is the single environment reset with seed 20 + i, bit
    for bit, through autoresets (next-step mode: the step after the end returns the next
    episode's first observation, reward 0)."""
    steps, options = 45, {"duration_s": 1.0, "gust_std_mps": 0.05, "action": action}
    size = 6 if action == "wrench" else 8
    actions = np.random.default_rng(1).uniform(-0.5, 0.5, (steps, n, size)).astype(np.float32)
    observations, rewards, ends, infos = _vector_rollout(n, steps, actions, **options)
    assert ends[19].all() and not ends[20].any() and np.all(rewards[20] == 0.0)
    assert infos[19]["_metrics"].all() and np.all(infos[19]["metrics"]["n_samples"] == 20)
    for i in range(n):
        env = gym.make(SK, **options)
        obs, _ = env.reset(seed=20 + i)
        single, single_rewards = [obs], []
        for k in range(steps):
            if k > 0 and ends[k - 1, i]:  # the vector env's autoreset: the next episode starts
                obs, _ = env.reset()
                single.append(obs)
                single_rewards.append(0.0)
                continue
            obs, reward, _, _, _ = env.step(actions[k, i])
            single.append(obs)
            single_rewards.append(reward)
        assert np.array_equal(np.array(single), observations[:, i])
        assert np.array_equal(np.array(single_rewards), rewards[:, i])


def test_vector_env_refuses_what_its_shared_slots_cannot_run() -> None:
    with pytest.raises(EnvOptionError, match=r"vector_entry_point: expected ideal sensing"):
        gym.make_vec(SK, num_envs=2, vectorization_mode="vector_entry_point", sensing="realistic")


def test_the_wrench_scale_is_what_the_blind_allocation_gives_unscaled_per_axis() -> None:
    """τ_max,i e_i is allocated without scaling, 1.01 τ_max,i e_i is not: the action's
    scale is the largest pure wrench per axis the thrusters give through the allocation."""
    env = gym.make(SK).unwrapped
    simulator = env.vehicle.simulator
    for i in range(6):
        for factor, attainable in ((1.0 - 1e-9, True), (1.01, False)):
            tau = np.zeros(6)
            tau[i] = factor * env.wrench_max[i]
            scale = allocate(tau, simulator.allocation, env.vehicle.max_thrust, np.empty(8))
            assert (scale >= 1.0) is attainable, (i, factor)


def test_an_action_commands_its_scaled_wrench_and_the_observation_is_laid_out_as_documented():
    """After a step: the commanded wrench recorded by the loop is a ⊙ τ_max; the observation
    is the measured η, ν (ideal sensing over ground: the true state), Rᵀ(p_d − p) and v_d."""
    env = gym.make(
        SK, set=['velocity_feedback="ground"'], initial_offset_m=0.5, max_current_mps=0.0
    ).unwrapped  # fmt: skip
    env.reset(seed=2)
    action = np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.02], dtype=np.float32)
    for _ in range(5):
        obs, *_ = env.step(action)
    vehicle = env.vehicle
    row = vehicle.row - 1  # the row of the last tick acted on
    assert np.array_equal(vehicle.out.wrench_command[row], action.astype(float) * env.wrench_max)
    eta, nu = vehicle.simulator.eta, vehicle.simulator.nu
    np.testing.assert_allclose(obs[0:6], eta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(obs[6:12], nu, rtol=0, atol=1e-12)
    R = rotation_matrix_into(eta[3], eta[4], eta[5], np.empty((3, 3)))
    p_d = np.array([0.0, 0.0, -1.0])
    np.testing.assert_allclose(obs[12:15], R.T @ (p_d - eta[:3]), rtol=0, atol=1e-12)
    assert np.all(obs[15:18] == 0.0)  # a set point: v_d = 0
    assert abs(obs[12:15]).max() > 0.01  # the start is off the point: the test can see a sign


@pytest.mark.parametrize(("error", "effort"), [("region", "wrench"), ("point", "power")])
def test_the_reward_is_the_documented_sum_of_error_and_effort(error: str, effort: str) -> None:
    options = {"reward_error": error, "reward_effort": effort, "initial_offset_m": 0.6}
    env = gym.make(SK, error_weight=2.0, effort_weight=0.5, **options).unwrapped
    env.reset(seed=4)
    action = np.array([0.4, 0.0, -0.3, 0.0, 0.1, 0.0], dtype=np.float32)
    for _ in range(3):
        _, reward, _, _, info = env.step(action)
    distance = float(np.linalg.norm(env.vehicle.simulator.eta[:3] - np.array([0.0, 0.0, -1.0])))
    e = max(0.0, distance - 0.2) if error == "region" else distance
    if effort == "wrench":
        E = float(np.sum(action.astype(float) ** 2) / 6)
    else:
        thrust = env.vehicle.simulator.data.act  # the thrusters' lagged state after the step
        E = float(np.sum((thrust / env.vehicle.max_thrust) ** 2) / 8)
    assert e > 0.05 and E > 1e-3
    assert info["error_m"] == pytest.approx(e, abs=1e-12)
    assert info["effort"] == pytest.approx(E, rel=1e-12)
    assert reward == pytest.approx(-2.0 * e - 0.5 * E, rel=1e-12)


def test_an_episode_beyond_the_bound_terminates_with_the_rest_of_its_error_as_penalty() -> None:
    env = gym.make(SK, max_error_m=0.5, initial_offset_m=0.0, max_current_mps=0.0).unwrapped
    env.reset(seed=1)
    push = np.array([1.0, 0, 0, 0, 0, 0], dtype=np.float32)
    step, terminated, truncated = 0, False, False
    while not (terminated or truncated) and step < 400:
        _, reward, terminated, truncated, info = env.step(push)
        step += 1
    assert terminated and not truncated
    assert np.linalg.norm(env.vehicle.simulator.eta[:3] - [0, 0, -1]) > 0.5
    left = 1200 - step
    assert reward < -0.5 * left and info["metrics"]["n_samples"] == step
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step(push)


def test_episodes_across_chunks_of_inputs_equal_the_run(monkeypatch) -> None:
    """Inputs made 50 ticks at a time (3 chunks, the last short): the same signals as the run's
    one chunk, with realistic sensing's noise stream too."""
    monkeypatch.setattr("odin_sim.envs.vehicle.CHUNK_TICKS", 50)
    env = gym.make(
        "odin_sim/Scenario-v0", scenario="station-keeping", sensing="realistic",
        duration_s=6.0, set=SENSED_WITH_FAULT, max_error_m=50.0,
    ).unwrapped  # fmt: skip
    assert env.vehicle.chunk_ticks == 50
    _, info = env.reset(seed=8)
    action = np.array([0.1, -0.2, 0.1, 0.0, 0.02, 0.0], dtype=np.float32)
    done = False
    while not done:
        obs, _, terminated, truncated, step_info = env.step(action)
        done = terminated or truncated
    assert truncated and len(env.vehicle.chunks) == 3 and np.all(np.isfinite(obs))
    scenario = load_scenario("station-keeping", info["overrides"])
    streamed = run_streaming(scenario, constant_agent(action.astype(float) * env.wrench_max, True))
    assert _same(step_info["metrics"], streamed.metrics)
