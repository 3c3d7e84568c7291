"""The Gymnasium environments (``odin_sim.envs``, issue 21): the API, seeding, bad options,
clipped actions, and the episode's metrics against a ``run`` of the same scenario."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import odin_sim.envs
from odin_sim.envs.agent import constant_agent
from odin_sim.envs.options import EnvOptionError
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
