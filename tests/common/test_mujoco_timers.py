"""MuJoCo's profiling timers are off while a run steps, and restored afterwards.

``common.mujoco_timers.timers_off`` swaps MuJoCo's timer callback for one that measures 0 s.
The step timer's count goes on (MuJoCo still calls it) while its accumulated duration stays
put; outside the block a plain ``mj_step`` accumulates time again. That tells an active
switch from an inactive one, and a restored callback from one left off.
"""

from __future__ import annotations

import contextlib
import ctypes
import threading

import mujoco
import numpy as np
import pytest

from odin_sim.common.mujoco_timers import timers_off
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop import driver
from odin_sim.runs.loop.closed_loop import drive, make_simulator, prepare
from odin_sim.runs.signals import SignalCollector

STEP = mujoco.mjtTimer.mjTIMER_STEP


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("station-keeping", ["duration_s=100.0"])


def _step_time(data: mujoco.MjData) -> tuple[float, int]:
    """The step timer's accumulated duration [s] and its count [-]."""
    return float(data.timer[STEP].duration), int(data.timer[STEP].number)


def _timed_steps(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> float:
    """Duration [s] the step timer accumulates over ``n`` plain steps."""
    before, _ = _step_time(data)
    for _ in range(n):
        mujoco.mj_step(model, data)
    return _step_time(data)[0] - before


def test_a_run_steps_with_the_timers_off_and_restores_them(scenario) -> None:
    simulator = make_simulator(scenario)
    prepared = prepare(scenario, "stsmc", simulator)
    before = mujoco.get_mjcb_time()
    duration, count = _step_time(simulator.data)
    collector = SignalCollector(prepared.grid)
    drive(scenario, simulator, prepared, [collector], None, True, 7_000)
    after_duration, after_count = _step_time(simulator.data)
    assert after_count - count == prepared.grid.n_samples * prepared.steps_per_tick
    assert after_duration == duration  # 100 000 steps, not a second timed
    assert mujoco.get_mjcb_time() is before
    assert _timed_steps(simulator.model, simulator.data, 200) > 0.0  # the default is back


def test_the_signals_are_the_same_with_mujocos_timers_on(scenario, monkeypatch) -> None:
    def signals():
        simulator = make_simulator(scenario)
        prepared = prepare(scenario, "region_stsmc", simulator)
        collector = SignalCollector(prepared.grid)
        drive(scenario, simulator, prepared, [collector], None, True, 100_000)
        return collector.signals(), _step_time(simulator.data)[0]

    switched, switched_duration = signals()
    monkeypatch.setattr(driver, "timers_off", contextlib.nullcontext)  # the default timer
    timed, timed_duration = signals()
    assert switched_duration == 0.0 and timed_duration > 0.0  # the two runs differ in that
    np.testing.assert_array_equal(switched.eta, timed.eta)
    np.testing.assert_array_equal(switched.thrust, timed.thrust)


def test_a_users_timer_callback_is_put_back() -> None:
    calls = []
    user_timer = ctypes.CFUNCTYPE(ctypes.c_double)(lambda: calls.append(1) or 0.0)
    mujoco.set_mjcb_time(user_timer)
    try:
        with timers_off():
            assert mujoco.get_mjcb_time() is not user_timer
        assert mujoco.get_mjcb_time() is user_timer
    finally:
        mujoco.set_mjcb_time(None)


def test_nested_threaded_and_failing_blocks_restore_once(scenario) -> None:
    simulator = make_simulator(scenario)
    model, data = simulator.model, simulator.data
    inside, leave = threading.Event(), threading.Event()

    def other_thread() -> None:
        with timers_off():
            inside.set()
            leave.wait(10.0)

    worker = threading.Thread(target=other_thread)
    with pytest.raises(RuntimeError), timers_off():
        worker.start()
        assert inside.wait(10.0)
        with timers_off():
            pass
        assert _timed_steps(model, data, 200) == 0.0  # still off after the inner block
        raise RuntimeError("a failing run")
    assert _timed_steps(model, data, 200) == 0.0  # the other thread's block still runs
    leave.set()
    worker.join(10.0)
    assert _timed_steps(model, data, 200) > 0.0  # the last to leave restored them
    assert mujoco.get_mjcb_time() is None
