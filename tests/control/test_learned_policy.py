"""The learned policy plug-in (examples/learned_policy.py): it runs from the committed weights
without torch, computes what the environment's action path computes, and refuses a bad file.

The equivalence is proved against the environment itself: an episode of
``odin_sim/StationKeeping-v0`` driven by the weights (numpy) and ``run`` of the same episode's
scenario (``info["overrides"]``) with the plug-in give the same measured states and wrenches,
tick by tick; and at every step the plug-in's kernel, given the environment's tick record,
returns the wrench the environment wrote for the same action.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import odin_sim.envs  # noqa: F401  (registers the environments)
from odin_sim.control.interface import OUT_SIZE, OUT_SLIDING, OUT_TAU
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.paths import REPO

MODULE = REPO / "examples" / "learned_policy.py"
SPEC = f"{MODULE}:Policy"
SHORT = ["duration_s=3", "current.window.start_s=0.5", "current.window.end_s=2.5"]


def _module():
    spec = importlib.util.spec_from_file_location("learned_policy_under_test", MODULE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


LP = _module()
WEIGHTS = LP.load_weights(LP.DEFAULT_WEIGHTS)


def test_committed_weights_are_small_and_torch_free() -> None:
    """The committed file loads with numpy alone (no pickle) and is small."""
    assert LP.DEFAULT_WEIGHTS.stat().st_size < 100_000  # [bytes]
    assert WEIGHTS.weights[-1].shape[0] == 6
    # building the controller from it never imports torch:
    done = subprocess.run(
        [sys.executable, "-c", f"import runpy, sys; runpy.run_path({str(MODULE)!r})['__getattr__']"
         "('Policy'); assert 'torch' not in sys.modules, 'torch imported'"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr


@pytest.fixture(scope="module")
def short_run():
    scenario = load_scenario("station-keeping", SHORT)  # 1 kHz control, as shipped
    return run(scenario, SPEC)


def test_plugin_runs_a_short_scenario(short_run) -> None:
    """From the committed weights: finite, within τ_max, held for the trained period."""
    s = short_run.signals
    assert np.all(np.isfinite(s.eta)) and np.all(np.isfinite(s.wrench_command))
    assert np.all(np.abs(s.wrench_command) <= WEIGHTS.wrench_limit * (1 + 1e-12))
    hold = round(WEIGHTS.period_s * 1000.0)  # ticks of 1 ms
    changes = np.flatnonzero(np.any(np.diff(s.wrench_command, axis=0) != 0.0, axis=1)) + 1
    assert changes.size > 0 and np.all(changes % hold == 0)


def test_plugin_wrench_is_the_policy_of_the_observation(short_run) -> None:
    """At each evaluation tick τ = tanh(network(o)) · τ_max, o built from the measured state
    the signals hold (numpy reference of the network)."""
    s = short_run.signals
    hold = round(WEIGHTS.period_s * 1000.0)
    for row in range(0, s.time_s.shape[0], hold):
        tick = np.zeros(23)
        tick[1] = 0.001
        tick[2:8] = s.eta_measured[row]
        tick[8:14] = s.nu_measured[row]
        tick[14:17] = s.position_desired[row]
        # v_d = 0 (a fixed point; the signals do not hold it)
        observation = np.empty(18)
        LP.env_observation(tick, observation)
        expected = LP.policy_action(WEIGHTS, observation) * WEIGHTS.wrench_limit
        np.testing.assert_allclose(s.wrench_command[row], expected, rtol=1e-12, atol=1e-12)


def _episode(options: dict, seed: int):
    env = gym.make("odin_sim/StationKeeping-v0", **options)
    observation, info = env.reset(seed=seed)
    overrides = info["overrides"]
    vehicle = env.unwrapped.vehicle
    parameters = LP.parameter_vector(WEIGHTS, float(options["control_period_s"]))
    state = np.zeros(LP.STATE_SIZE)
    out = np.zeros(OUT_SIZE)
    observations, wrenches = [], []
    done = False
    while not done:
        tick = vehicle.record("tick").copy()
        plugin_observation = np.empty(18)
        LP.env_observation(tick, plugin_observation)
        np.testing.assert_array_equal(plugin_observation, observation)
        action = LP.policy_action(WEIGHTS, observation)
        assert LP.policy_tick(parameters, state, tick, out) == 0
        observations.append(observation)
        observation, _, terminated, truncated, info = env.step(action)
        env_wrench = vehicle.parameters[:6].copy()
        np.testing.assert_allclose(out[OUT_TAU : OUT_TAU + 6], env_wrench, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out[OUT_SLIDING : OUT_SLIDING + 6], action, atol=1e-15)
        wrenches.append(env_wrench)
        done = terminated or truncated
    env.close()
    return overrides, np.array(observations), np.array(wrenches)


SENSED = {  # the realistic sensors at the 20 Hz agent rate (sensors sample on control ticks)
    "sensing": "realistic",
    "set": ["sensing.imu.rate_hz=20.0", "sensing.ahrs.rate_hz=20.0"],
}


@pytest.mark.parametrize("sensing", [{}, SENSED], ids=["ideal", "realistic"])
def test_plugin_equals_the_environment(sensing) -> None:
    """Step by step (kernel vs the env's wrench for the same tick record), and as a whole:
    ``run`` of the episode's scenario with the plug-in reproduces the episode."""
    options = {**WEIGHTS.training["env_options"], "duration_s": 4.0, **sensing}
    overrides, observations, wrenches = _episode(options, seed=7)
    scenario = load_scenario("station-keeping", overrides)
    s = run(scenario, SPEC).signals
    assert s.time_s.shape[0] == observations.shape[0]
    np.testing.assert_allclose(s.eta_measured[:, 3:], observations[:, 3:6], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.nu_measured, observations[:, 6:12], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.wrench_command, wrenches, rtol=1e-9, atol=1e-9)


def test_observation_clean_up_is_the_environments() -> None:
    """Out-of-box angles and non-finite entries: the plug-in's observation is what the
    environment hands the agent after a step (``OdinEnv._observation``, not unstable) for the
    same raw record."""
    from odin_sim.envs.kernels import observation_into

    env = gym.make("odin_sim/StationKeeping-v0")
    env.reset(seed=0)
    tick = np.zeros(23)
    tick[1] = 0.05
    tick[2:8] = [0.3, np.nan, -1.0, 4.0, -2.0, -3.5]  # roll 4 rad, pitch −2 rad, yaw −3.5 rad
    tick[8:14] = [np.inf, -np.inf, 0.1, 0.0, np.nan, 0.2]
    tick[14:17] = [0.0, 0.0, -1.0]
    observation_into(tick, np.empty((3, 3)), env.unwrapped.vehicle.io.observation)
    expected = env.unwrapped._observation()
    ours = np.empty(18)
    LP.env_observation(tick, ours)
    np.testing.assert_array_equal(ours, expected)
    assert ours[3] == np.pi and ours[4] == -np.pi / 2 and ours[5] == -np.pi
    assert np.isnan(ours[1]) and ours[6] == np.inf  # passed on, as the environment does
    env.close()


# --------------------------------------------------------------------------- bad weights files


def _copy_with_weights(tmp_path: Path, write) -> str:
    """The plug-in copied into ``tmp_path`` with a weights file of ``write``'s making."""
    shutil.copy(MODULE, tmp_path / "learned_policy.py")
    if write is not None:
        write(tmp_path / "learned_policy.npz")
    return f"{tmp_path / 'learned_policy.py'}:Policy"


def _arrays() -> dict:
    with np.load(LP.DEFAULT_WEIGHTS) as npz:
        return {key: npz[key] for key in npz.files}


def _wrong_layer(path: Path) -> None:
    arrays = _arrays()
    arrays["layer1_weight"] = arrays["layer1_weight"][:, :-1]
    np.savez(path, **arrays)


def _wrong_limit(path: Path) -> None:
    arrays = _arrays()
    arrays["wrench_limit"] = arrays["wrench_limit"][:5]
    np.savez(path, **arrays)


def _missing_array(path: Path) -> None:
    arrays = _arrays()
    del arrays["observation_scale"]
    np.savez(path, **arrays)


@pytest.mark.parametrize(
    ("write", "message"),
    [
        (None, "learned_policy.npz: no such file (expected the .npz"),
        (lambda p: p.write_text("not a zip"), "learned_policy.npz: expected an .npz file"),
        (_wrong_layer, "layer1: expected weight (64, 64) and bias (64,), got (64, 63)"),
        (_wrong_limit, "wrench_limit: expected 6 positive numbers"),
        (_missing_array, "expected an array 'observation_scale'"),
    ],
)
def test_bad_weights_file_is_one_line_exit_2(tmp_path, monkeypatch, capsys, write, message):
    from odin_sim.runs import cli as odin_cli

    spec = _copy_with_weights(tmp_path, write)
    monkeypatch.chdir(tmp_path)
    argv = ["run", "station-keeping", "--controller", spec, "-q", "--out", "out", *[
        f"--set={s}" for s in SHORT]]  # fmt: skip
    assert odin_cli.main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert str(tmp_path / "learned_policy.npz") in lines[0]
    assert not (tmp_path / "out").exists()


def test_weights_variable_names_another_file(tmp_path) -> None:
    """``ODIN_SIM_POLICY_WEIGHTS`` points the plug-in at another file (here: a missing one)."""
    import os

    env = {**os.environ, LP.WEIGHTS_VARIABLE: str(tmp_path / "other.npz")}
    done = subprocess.run(
        [sys.executable, "-m", "odin_sim.runs.cli", "run", "station-keeping", "--controller",
         SPEC, "-q", "--out", str(tmp_path / "out"), *[f"--set={s}" for s in SHORT]],
        capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "other.npz: no such file" in done.stderr


# --------------------------------------------------------------------------- committed results

RESULTS = REPO / "docs" / "results" / "learned_policy"


@pytest.mark.parametrize("case", ["station-keeping", "paper-constant-sensed"])
def test_committed_policy_results_reproduce(case) -> None:
    """tools/policy_report.py's figures for the policy rerun from the committed weights
    (tolerances of tests/test_paper_results.py)."""
    from odin_sim.runs.loop.closed_loop import run_streaming
    from tests.support.metric_differences import REL_TOL, committed_differences

    data = json.loads((RESULTS / case / "metrics.json").read_text())
    scenario = load_scenario(data["scenario"], list(data["meta"]["overrides"]))
    fresh = run_streaming(scenario, SPEC).metrics
    differences = committed_differences(data["runs"]["Policy"], fresh, "metrics")
    assert not differences, (
        f"docs/results/learned_policy/{case}: {len(differences)} figure(s) changed beyond "
        f"{REL_TOL} (regenerate with python tools/policy_report.py):\n  "
        + "\n  ".join(differences[:10])
    )
