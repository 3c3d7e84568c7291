"""Controllers in plain Python (issue 21, part 1): a ``Controller`` without a kernel runs
wherever a compiled one does, and the loop around it stays compiled.

- The numpy twin of the example PID (``examples/pid_controller_python.py``) gives the compiled
  PID's signals to 1e-12, by file and through the Python API with the object, on a moving
  reference (v_d ≠ 0), and loads nothing but the cached loop in a new process.
- ``compare`` (in its worker processes), a small local-Dask ``sweep`` and ``tune`` (workers
  rebuild the controller from its file), an installed entry point, and a pickled controller
  run in a spawned process.
- An exception inside the tick ends ``run`` and ``compare`` with exit 1 and one line naming
  the file, the line and the exception, and leaves no output (a fresh ``--out`` is not
  created, an existing one is unchanged); the API raises ``ControllerRaisedError``.
- A tick of the wrong signature, or one that returns no int status, is a clear error (exit
  2); a status the tick returns itself is reported as a compiled kernel's.
- Ctrl-C during a Python tick's run stops it (exit 130, no output), although the signal is
  handled where ctypes cannot hand the exception back.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from odin_sim.control import registry
from odin_sim.control.interface import (
    KERNEL_BAD_STATE,
    KERNEL_OK,
    KERNEL_PYTHON_FAILED,
    OUT_SIZE,
    TICK_SIZE,
    Controller,
    ControllerError,
    ControllerRaisedError,
)
from odin_sim.control.python_tick import PythonKernel, failure_error
from odin_sim.runs import cli as odin_cli
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run, run_streaming
from tests.support.paths import REPO
from tests.support.python_plugin_controllers import HOLD_PY, HoldGains

PID_SPEC = f"{REPO / 'examples' / 'pid_controller.py'}:PID"
PID_PY_SPEC = f"{REPO / 'examples' / 'pid_controller_python.py'}:PID_PY"
PLUGINS = REPO / "tests" / "support" / "python_plugin_controllers.py"
TINY = [  # 1 s, the current from 0.2 s to 0.8 s
    "duration_s=1",
    "current.window.start_s=0.2",
    "current.window.end_s=0.8",
    "current.window.ramp_s=0.1",
]
SETS = [f"--set={s}" for s in TINY]
SIGNALS = (
    "eta", "nu", "eta_measured", "nu_measured", "wrench_command", "wrench_realized",
    "thrust_command", "thrust", "sliding", "wrench_allocated", "allocation_attainable",
)  # fmt: skip


def line_of(marker: str, path: Path = PLUGINS) -> int:
    """The line number of the line of ``path`` that holds ``marker``."""
    lines = path.read_text().splitlines()
    return next(i for i, line in enumerate(lines, 1) if marker in line)


def odin_sim(*argv: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "odin_sim.runs.cli", *argv],
        capture_output=True, text=True, cwd=cwd, env=env, timeout=600,
    )  # fmt: skip


# --------------------------------------------------------------------------- the numpy twin


@pytest.fixture(scope="module")
def helix():
    """10 s of the helix: a moving reference (v_d ≠ 0) under the scenario's current."""
    return load_scenario(
        "helix", ["duration_s=10", "current.window.start_s=2", "current.window.end_s=8"]
    )


def test_the_twin_gives_the_compiled_pids_signals(helix) -> None:
    compiled = run(helix, PID_SPEC).signals
    twin = registry.load_controller(PID_PY_SPEC)
    assert twin.is_python and twin.kernel is None
    by_object = run(helix, twin).signals  # the Python API, with the Controller itself
    by_file = run(helix, PID_PY_SPEC).signals
    speed = np.linalg.norm(np.diff(compiled.position_desired, axis=0), axis=1)
    assert speed.max() > 1e-5  # the reference moves: the v_d term of the law is exercised
    assert np.abs(compiled.wrench_command).max() > 1.0  # and the PID works for its living
    for name in SIGNALS:
        for python in (by_object, by_file):
            np.testing.assert_allclose(
                getattr(python, name), getattr(compiled, name), rtol=0, atol=1e-12, err_msg=name
            )


def test_the_twin_streams_the_compiled_pids_metrics(helix) -> None:
    compiled = run_streaming(helix, PID_SPEC).metrics
    twin = run_streaming(helix, PID_PY_SPEC)
    assert twin.controller == "PID_py"
    assert json.dumps(twin.metrics, sort_keys=True) == json.dumps(compiled, sort_keys=True)


def test_the_twin_has_the_compiled_pids_gains() -> None:
    import dataclasses

    compiled, twin = registry.load_controller(PID_SPEC), registry.load_controller(PID_PY_SPEC)
    assert dataclasses.asdict(compiled.gains()) == dataclasses.asdict(twin.gains())
    assert twin.state_size == compiled.state_size
    with pytest.raises(ValueError, match="kp"):
        twin.make_gains({"kp": -1.0})


def test_a_python_controller_loads_only_the_cached_loop_in_a_new_process() -> None:
    """Nothing is compiled for a Python tick: the loop's cached code serves it (its kernel
    argument has the compiled kernels' type), in a second new process from the cache."""
    code = textwrap.dedent(
        f"""
        from numba.core import event
        compiled = []
        class Count(event.Listener):
            def on_start(self, e):
                pass
            def on_end(self, e):
                compiled.append(e.data["dispatcher"].py_func.__qualname__)
        event.register("numba:compile", Count())
        from odin_sim.runs.loop.closed_loop import run, closed_loop_chunk as loop
        from odin_sim.runs.loop.kernel_needs import missing, run_needs
        from odin_sim.runs.config.scenario import load_scenario
        s = load_scenario("station-keeping", {TINY!r})
        run(s, {PID_PY_SPEC!r})
        print(sum(loop.stats.cache_hits.values()), sum(loop.stats.cache_misses.values()),
              len(compiled), len(missing(run_needs(s, {PID_PY_SPEC!r}))))
        """
    )
    for _process in ("first, which compiles if the session's cache is fresh", "second"):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, timeout=900).stdout  # fmt: skip
    hits, misses, compiled, still_missing = (int(v) for v in out.split()[-4:])
    assert (hits, misses, compiled, still_missing) == (1, 0, 0, 0), out


# --------------------------------------------------------------------------- everywhere


def test_compare_runs_python_and_compiled_controllers_in_its_workers(tmp_path) -> None:
    """``compare --jobs 2``: each spawn worker loads the controllers from their files."""
    done = odin_sim(
        "compare", "station-keeping", "--controller", PID_SPEC, "--controller", PID_PY_SPEC,
        "--controller", f"{PLUGINS}:HOLD_PY", "--jobs", "2", "--out", "out", "-q", *SETS,
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    runs = json.loads((tmp_path / "out" / "metrics.json").read_text())["runs"]
    assert list(runs) == ["PID", "PID_py", "hold_py"]
    assert runs["PID_py"] == runs["PID"]
    for name in ("PID", "PID_py", "hold_py", "comparison"):
        assert (tmp_path / "out" / f"{name}.rrd").is_file()


def test_a_python_controller_gets_its_context_and_scenario_gains() -> None:
    """HOLD_PY: parameters from the nominal model, gains from the scenario's table."""
    default = run(load_scenario("station-keeping", TINY), f"{PLUGINS}:HOLD_PY")
    doubled = run(
        load_scenario("station-keeping", [*TINY, "controllers.hold_py.accel_x=0.1"]),
        f"{PLUGINS}:HOLD_PY",
    )
    vehicle = default.vehicle
    mass = vehicle.rigid_body_mass_matrix()[0, 0] + vehicle.added_mass_matrix()[0, 0]
    np.testing.assert_array_equal(default.signals.wrench_command[:, 1:], 0.0)
    np.testing.assert_allclose(default.signals.wrench_command[:, 0], 0.05 * mass, rtol=1e-12)
    np.testing.assert_allclose(doubled.signals.wrench_command[:, 0], 0.1 * mass, rtol=1e-12)


CAMPAIGN = """
description = "a Python and a compiled PID, and a Python tick that raises, on 2 seeds"
scenario = "station-keeping"
controllers = [{controllers}]
seeds = {{ start = 0, count = 2 }}
seed = 3
[set]
duration_s = 2.0
"current.window.start_s" = 0.5
"current.window.end_s" = 1.5
"current.window.ramp_s" = 0.2
[sample]
n = 1
"current.velocity_mps" = {{ direction = 0.0866 }}
"""

TUNING = """
scenario = "station-keeping"
controller = "{controller}"
seeds = [1]
trials = 2
batch = 2
sampler = "tpe"
seed = 4
[set]
duration_s = 2.0
"current.window.start_s" = 0.5
"current.window.end_s" = 1.5
"current.window.ramp_s" = 0.2
[gains]
kp = {{ low = 10.0, high = 100.0 }}
[objectives]
max_error_m = "minimize"
"""


@pytest.fixture(scope="module")
def dask_scheduler():
    """A LocalCluster of two worker processes on 127.0.0.1 (stopped here)."""
    from tests.support.dask_cluster import local_client

    with local_client(2) as client:
        yield client


def test_a_local_dask_sweep_runs_python_controllers_on_its_workers(
    dask_scheduler, tmp_path
) -> None:
    from odin_sim.runs.config.campaign import load_campaign
    from odin_sim.runs.sweep.engine import run_campaign

    specs = [PID_SPEC, PID_PY_SPEC, f"{PLUGINS}:RAISES"]
    path = tmp_path / "campaign.toml"
    path.write_text(CAMPAIGN.format(controllers=", ".join(json.dumps(s) for s in specs)))
    run_campaign(load_campaign(path), tmp_path / "out", dask_scheduler, figures=False)
    rows = pq.read_table(tmp_path / "out" / "runs.parquet").to_pylist()
    assert len(rows) == 6
    by = {(r["controller"], r["seed"]): r for r in rows}
    workers = {r["worker"] for r in rows}
    assert "client" not in workers  # every run on a Dask worker process
    for seed in (0, 1):
        compiled, python = by[PID_SPEC, seed], by[PID_PY_SPEC, seed]
        assert compiled["status"] == python["status"] == "ok", (compiled, python)
        metrics = [k for k in compiled if k.startswith("metrics.")]
        assert metrics and all(compiled[k] == python[k] for k in metrics)
        failed = by[f"{PLUGINS}:RAISES", seed]
        assert failed["status"] == "error"
        assert failed["message"].startswith(
            "ControllerRaisedError: controller 'raises_py': its tick raised ZeroDivisionError"
        )
        assert f"{PLUGINS}, line {line_of('RAISES HERE')}" in failed["message"]


def test_tune_gives_a_python_controller_the_compiled_ones_trials(dask_scheduler, tmp_path) -> None:
    """The same tuning of the compiled PID and of its twin: the same gains, the same values."""
    address = dask_scheduler.scheduler.address
    values = {}
    for name, spec in (("compiled", PID_SPEC), ("python", PID_PY_SPEC)):
        path = tmp_path / f"{name}.toml"
        path.write_text(TUNING.format(controller=spec))
        out = tmp_path / name
        argv = ["tune", str(path), "--out", str(out), "--scheduler", address, "-q"]
        assert odin_cli.main(argv) == 0
        import optuna

        study = optuna.load_study(study_name=None, storage=f"sqlite:///{out / 'study.sqlite3'}")
        values[name] = [(t.params, t.values, t.state.name) for t in study.trials]
    assert len(values["python"]) == 2
    assert all(state == "COMPLETE" for _, _, state in values["python"])
    assert values["python"] == values["compiled"]


def test_an_installed_entry_point_with_a_python_tick(tmp_path) -> None:
    site = tmp_path / "site"
    package = site / "odin_test_python_plugin"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text(PLUGINS.read_text())
    info = site / "odin_test_python_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: odin-test-python-plugin\nVersion: 0.1\n"
    )
    (info / "entry_points.txt").write_text(
        "[odin_sim.controllers]\nhold_py = odin_test_python_plugin:HOLD_PY\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = odin_sim("run", "station-keeping", "--controller", "hold_py", "-q", "--out", "o",
                    *SETS, cwd=tmp_path, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert list(metrics["runs"]) == ["hold_py"]


def _streamed_metrics(scenario, controller) -> dict:
    return run_streaming(scenario, controller).metrics


def test_a_pickled_python_controller_runs_in_a_spawned_process() -> None:
    """The Controller object itself (importable module) to a fresh process and back."""
    assert pickle.loads(pickle.dumps(HOLD_PY)) == HOLD_PY
    kernel = pickle.loads(pickle.dumps(PythonKernel(HOLD_PY)))  # a new callback, same tick
    assert isinstance(kernel, PythonKernel) and kernel.controller == HOLD_PY
    scenario = load_scenario("station-keeping", TINY)
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        there = pool.apply(_streamed_metrics, (scenario, HOLD_PY))
    assert there == _streamed_metrics(scenario, HOLD_PY)


# --------------------------------------------------------------------------- failures


RAISED = (
    f"odin-sim: error: controller 'raises_py': its tick raised ZeroDivisionError: no time left "
    f"at t = 0.500 s ({PLUGINS}, line {line_of('RAISES HERE')}, in _inverse_of_remaining) at "
    "tick 500 (t = 0.5 s); no output was written"
)


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_exception_in_the_tick_is_exit_1_one_line_and_no_output(tmp_path, command) -> None:
    extra = ["--controller", PID_PY_SPEC, "--jobs", "2"] if command == "compare" else []
    argv = [command, "station-keeping", "--controller", f"{PLUGINS}:RAISES", *extra, "-q", *SETS]
    done = odin_sim(*argv, "--out", "fresh", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert done.stderr.splitlines() == [RAISED], done.stderr
    assert not (tmp_path / "fresh").exists()


def test_an_exception_in_the_tick_leaves_earlier_results_as_they_were(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert odin_cli.main(["run", "station-keeping", "-c", PID_PY_SPEC, "-q", "--out", str(out),
                          *SETS]) == 0  # fmt: skip
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == ["PID_py.rrd", "metrics.json"]
    capsys.readouterr()
    argv = ["run", "station-keeping", "-c", f"{PLUGINS}:RAISES", "-q", "--out", str(out), *SETS]
    assert odin_cli.main(argv) == 1
    assert capsys.readouterr().err.splitlines() == [RAISED]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no staging left either


def test_the_api_raises_the_tick_exception_as_one_line() -> None:
    with pytest.raises(ControllerRaisedError) as caught:
        run(load_scenario("station-keeping", TINY), f"{PLUGINS}:RAISES")
    message = str(caught.value)
    assert "\n" not in message
    assert message == RAISED.removeprefix("odin-sim: error: ").removesuffix(
        "; no output was written"
    )
    with pytest.raises(ControllerRaisedError, match="ZeroDivisionError"):  # reference loop too
        run(load_scenario("station-keeping", TINY), f"{PLUGINS}:RAISES", compiled=False)


def test_an_exception_from_a_library_names_the_line_of_the_tick_and_where_it_rose() -> None:
    def tick(parameters, state, tick_record, out):
        out[:] = np.linalg.inv(np.zeros((2, 2)))[0, 0]  # SINGULAR
        return KERNEL_OK

    kernel = PythonKernel(Controller("inverts", "", HoldGains, 0, tick=tick))
    assert kernel.call(np.zeros(1), np.zeros(0), np.zeros(TICK_SIZE), np.zeros(OUT_SIZE)) == (
        KERNEL_PYTHON_FAILED
    )
    message = str(failure_error(kernel, 7, 0.001))
    here = Path(__file__)
    assert message.startswith("controller 'inverts': its tick raised LinAlgError: Singular matrix")
    assert f"({here}, line {line_of('# SINGULAR', here)}, in tick; raised in " in message
    assert "numpy" in message.split("raised in ")[1] and message.endswith("at tick 7 (t = 0.007 s)")


def test_a_tick_of_the_wrong_signature_is_refused_when_declared(tmp_path) -> None:
    with pytest.raises(
        ControllerError, match=r"tick must take four arguments .*<lambda>\(a, b, c\)"
    ):
        Controller("three", "", HoldGains, 0, tick=lambda a, b, c: 0)
    with pytest.raises(ControllerError, match="tick and parameters must be callable"):
        Controller("none", "", HoldGains, 0)
    plugin = tmp_path / "three.py"
    plugin.write_text(
        textwrap.dedent(
            """
            from dataclasses import dataclass
            from odin_sim.control.interface import Controller
            def tick(parameters, state, out):
                return 0
            @dataclass(frozen=True)
            class NoGains:
                pass
            THREE = Controller("three", "", NoGains, 0, tick=tick)
            """
        )
    )
    done = odin_sim("run", "station-keeping", "-c", f"{plugin}:THREE", "-q", "--out", "o", *SETS,
                    cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("odin-sim: error: controller "), lines
    assert "tick must take four arguments (parameters, state, tick_record, out)" in lines[0]
    assert f"tick(parameters, state, out) ({plugin}, line 4)" in lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("returned", "shown"),
    [(None, "None"), (0.0, "0.0"), (True, "True"), ("ok", "'ok'"), (2**70, str(2**70))],
)
def test_a_tick_that_returns_no_int_status_is_named(returned, shown) -> None:
    def tick(parameters, state, tick_record, out):
        return returned

    kernel = PythonKernel(Controller("bad_return", "", HoldGains, 0, tick=tick))
    record = (np.zeros(1), np.zeros(0), np.zeros(TICK_SIZE), np.zeros(OUT_SIZE))
    assert kernel.call(*record) == KERNEL_PYTHON_FAILED
    error = failure_error(kernel, 3, 0.01)
    assert isinstance(error, ControllerError)
    assert f"returned {shown} at tick 3 (t = 0.03 s); expected an int status" in str(error)


def test_int_statuses_pass_through() -> None:
    for status in (KERNEL_OK, np.int64(KERNEL_OK), KERNEL_BAD_STATE, np.int32(7)):
        kernel = PythonKernel(
            Controller("s", "", HoldGains, 0, tick=lambda p, s, t, o, status=status: status)
        )
        record = (np.zeros(1), np.zeros(0), np.zeros(TICK_SIZE), np.zeros(OUT_SIZE))
        assert kernel.call(*record) == int(status) and kernel.failure is None
        assert failure_error(kernel, 0, 0.001) is None


def test_a_tick_that_returns_none_from_a_file_is_exit_2_naming_it(tmp_path) -> None:
    done = odin_sim("run", "station-keeping", "-c", f"{PLUGINS}:RETURNS_NONE", "-q", "--out",
                    "o", *SETS, cwd=tmp_path)  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        f"odin-sim: error: controller 'returns_none': its tick ({PLUGINS}, line "
        f"{line_of('def none_tick')}) returned None at tick 0 (t = 0 s); expected an int status "
        "(KERNEL_OK, 0, once τ is written to out)"
    ]
    assert not (tmp_path / "o").exists()


def test_a_status_of_the_tick_is_reported_as_a_kernels() -> None:
    with pytest.raises(ControllerError, match=r"its tick rejected its state vector \(length 2\)"):
        run(load_scenario("station-keeping", TINY), f"{PLUGINS}:WRONG_STATE_PY")


def test_ctrl_c_stops_a_python_ticks_run_with_no_output(tmp_path) -> None:
    """SIGINT once the tick runs: exit 130 and no output, not a run that goes on (the
    signal's exception is raised at the callback's entry, where ctypes would drop it)."""
    mark = tmp_path / "started"
    process = subprocess.Popen(
        [sys.executable, "-m", "odin_sim.runs.cli", "run", "station-keeping", "-c",
         f"{PLUGINS}:MARKS", "--set", "duration_s=3000", "-q", "--out", "o"],
        cwd=tmp_path, env={**os.environ, "ODIN_TEST_MARK": str(mark)},
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not mark.exists() and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert mark.exists(), process.stderr.read() if process.poll() is not None else "no mark"
        time.sleep(0.5)  # well inside the run (a full run takes minutes)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, stderr
    assert stderr.splitlines() == ["odin-sim: interrupted (SIGINT); no output was written"]
    assert not (tmp_path / "o").exists()


def test_an_exception_ctypes_drops_is_kept_while_the_loop_runs() -> None:
    """What ctypes reports to ``sys.unraisablehook`` from the callback (a signal handled at
    its entry) becomes the kernel's failure inside ``guarded``; a loop call that then ran to
    its end still returns the failure; anything else goes to the previous hook, which is
    back after the block."""
    from types import SimpleNamespace

    from odin_sim.control.python_tick import guarded, settled

    kernel, other = PythonKernel(HOLD_PY), PythonKernel(HOLD_PY)
    seen = []
    previous, hook = sys.unraisablehook, seen.append
    sys.unraisablehook = hook
    try:
        stop = KeyboardInterrupt()
        unrelated = SimpleNamespace(object=print, exc_value=ValueError("not ours"))
        with guarded(kernel), guarded(other):  # nested: one hook, put back once
            sys.unraisablehook(SimpleNamespace(object=kernel._from_c, exc_value=stop))
            sys.unraisablehook(unrelated)
        assert sys.unraisablehook is hook
        assert kernel.failure is stop and other.failure is None
        assert seen == [unrelated]
        assert settled(kernel, 0, -1, 9) == (KERNEL_PYTHON_FAILED, 9)
        assert settled(other, 0, -1, 9) == (0, -1)
        assert settled(kernel, KERNEL_BAD_STATE, 3, 9) == (KERNEL_BAD_STATE, 3)
        assert failure_error(kernel, 9, 0.001) is stop  # a stop signal is raised as it is
    finally:
        sys.unraisablehook = previous
