"""Controllers as plug-ins: the example PID, a test controller, entry points, broken ones.

A user's controller must run through the Python API, ``odin-sim run`` and ``odin-sim compare``
without editing the project, from a file (``path/file.py:NAME``) or an installed package's
``odin_sim.controllers`` entry point; and the loop must refuse a controller whose declaration
does not match its kernel instead of running it on the wrong gains or state.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from odin_sim.control import registry
from odin_sim.control.interface import Controller, ControllerError
from odin_sim.control.kinematics import rotation_matrix
from odin_sim.control.smc import CONTROLLER as SMC
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from tests.support.paths import REPO

PID_SPEC = f"{REPO / 'examples' / 'pid_controller.py'}:PID"
PLUGINS = REPO / "tests" / "support" / "plugin_controllers.py"
HOLD_SPEC = f"{PLUGINS}:HOLD_WRENCH"
SHORT = [  # station keeping, 0.05 m/s on x, y and z from 10 s to 50 s, 1 s ramps
    "duration_s=60",
    "current.window.start_s=10",
    "current.window.end_s=50",
]
TINY = [  # 1 s, the current from 0.2 s to 0.8 s
    "duration_s=1",
    "current.window.start_s=0.2",
    "current.window.end_s=0.8",
    "current.window.ramp_s=0.1",
]


@pytest.fixture(autouse=True, scope="module")
def _plugins_stay_in_this_module():
    """The plug-ins this module loads (``registry.load_controller``, in-process CLI runs) are
    forgotten after it: else ``odin-sim list`` in a later test module lists them too."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(registry, "_LOADED", dict(registry._LOADED))
        yield


def station_keeping(*extra: str, timing: list[str] = SHORT):
    return load_scenario("station-keeping", [*timing, "velocity_feedback=ground", *extra])


def cli(*argv: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "odin_sim.runs.cli", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
    )


# --------------------------------------------------------------------------- the example PID


@pytest.fixture(scope="module")
def pid_signals():
    return run(station_keeping(), PID_SPEC).signals


def test_pid_keeps_station_over_ground(pid_signals) -> None:
    """Integral action: the position error under a constant 0.05 m/s current goes to zero."""
    s = pid_signals
    error = np.linalg.norm(s.position_error, axis=1)
    late_in_window = (s.time_s >= 40.0) & (s.time_s < 50.0)  # 30 s into the current
    assert error[late_in_window].max() < 0.01  # [m]
    assert error.max() < 0.2  # the current's onset moves it, not more


def test_pid_applies_its_law(pid_signals) -> None:
    """τ = −k_p e − k_i ∫e dt − k_d ė recomputed here from the signals, to 1e-9."""
    g = registry.load_controller(PID_SPEC).gains()  # the example's defaults
    s = pid_signals
    dt = s.time_s[1] - s.time_s[0]
    ticks = np.arange(0, s.n_samples, 997)
    integral = np.zeros((s.n_samples, 6))
    errors = np.zeros((s.n_samples, 6))
    for k in range(s.n_samples):
        R = rotation_matrix(*s.eta_measured[k, 3:6])
        errors[k, :3] = R.T @ (s.eta_measured[k, :3] - s.position_desired[k])
        errors[k, 3:] = s.eta_measured[k, 3:6]
    integral[1:] = np.cumsum(errors[:-1] * dt, axis=0)
    for k in ticks:
        R = rotation_matrix(*s.eta_measured[k, 3:6])
        v_d = np.zeros(3)  # station keeping: the set point does not move
        rate = s.nu_measured[k].copy()
        rate[:3] -= R.T @ v_d
        gains_p = np.array([g.kp] * 3 + [g.kp_att] * 3)
        gains_i = np.array([g.ki] * 3 + [g.ki_att] * 3)
        gains_d = np.array([g.kd] * 3 + [g.kd_att] * 3)
        expected = -gains_p * errors[k] - gains_i * integral[k] - gains_d * rate
        np.testing.assert_allclose(s.wrench_command[k], expected, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- a different plug-in


def test_test_controller_gets_its_context_and_scenario_gains() -> None:
    """HOLD_WRENCH: no state, parameters from the nominal model, gains from the scenario."""
    controller = registry.load_controller(HOLD_SPEC)
    assert controller.name == "hold_wrench" and controller.state_size == 0
    default = run(station_keeping(), HOLD_SPEC)
    doubled = run(station_keeping("controllers.hold_wrench.accel_x=0.1"), HOLD_SPEC)
    vehicle = default.vehicle
    mass = vehicle.rigid_body_mass_matrix()[0, 0] + vehicle.added_mass_matrix()[0, 0]
    np.testing.assert_array_equal(default.signals.wrench_command[:, 1:], 0.0)
    np.testing.assert_allclose(default.signals.wrench_command[:, 0], 0.05 * mass, rtol=1e-12)
    np.testing.assert_allclose(doubled.signals.wrench_command[:, 0], 0.1 * mass, rtol=1e-12)
    # it pushes the vehicle forward (body x is world x: level, heading 0)
    assert doubled.signals.nu[-1, 0] > default.signals.nu[-1, 0] > 0.1


def test_builtins_are_entry_points_like_any_plugin() -> None:
    from importlib import metadata

    eps = {ep.name: ep.value for ep in metadata.entry_points(group=registry.ENTRY_POINT_GROUP)}
    for name in registry.PAPER_CONTROLLERS:
        assert eps[name] == f"odin_sim.control.{name}:CONTROLLER"
        assert registry.load_controller(name).name == name
    assert registry.load_controller("smc") is SMC


# --------------------------------------------------------------------------- refusing mismatches


@pytest.mark.parametrize(
    ("attribute", "what"),
    [
        ("WRONG_STATE", "state vector (length 5)"),
        ("WRONG_PARAMETERS", "parameter vector (length 1)"),
    ],
)
def test_loop_refuses_a_declaration_that_does_not_match_its_kernel(attribute, what) -> None:
    with pytest.raises(ControllerError, match=rf"kernel rejected its {re_escape(what)} at tick 0"):
        run(station_keeping(timing=TINY), f"{PLUGINS}:{attribute}")


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_controller_declaration_is_checked() -> None:
    with pytest.raises(ControllerError, match="kernel must be built with"):
        Controller("x", "", SMC.gains, 6, kernel=SMC.tick, tick=SMC.tick)
    with pytest.raises(ControllerError, match="name must be a Python identifier"):
        Controller("no spaces", "", SMC.gains, 6, kernel=SMC.kernel, tick=SMC.tick)
    with pytest.raises(ControllerError, match="gains must be a dataclass type"):
        Controller("x", "", dict, 6, kernel=SMC.kernel, tick=SMC.tick)
    with pytest.raises(ControllerError, match="state_size must be >= 0"):
        Controller("x", "", SMC.gains, -1, kernel=SMC.kernel, tick=SMC.tick)


# --------------------------------------------------------------------------- the CLI


def test_cli_run_and_compare_with_plugins(tmp_path) -> None:
    sets = [f"--set={s}" for s in [*TINY, "velocity_feedback=ground"]]
    done = cli("run", "station-keeping", "--controller", PID_SPEC, "--out", "one", "-q", *sets,
               cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (tmp_path / "one").iterdir()) == ["PID.rrd", "metrics.json"]
    done = cli(
        "compare", "station-keeping", "--controller", "smc", "--controller", PID_SPEC,
        "--controller", HOLD_SPEC, "--out", "two", "-q", *sets, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "two" / "metrics.json").read_text())
    assert list(data["runs"]) == ["smc", "PID", "hold_wrench"]
    for name in ("smc", "PID", "hold_wrench", "comparison"):
        assert (tmp_path / "two" / f"{name}.rrd").is_file()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nosuch", "unknown controller 'nosuch' (expected one of: smc, fuzzy_smc, stsmc"),
        ("missing.py:PID", "no such file missing.py"),
        (f"{REPO / 'examples' / 'pid_controller.py'}:NOPE", "pid_controller.py defines no 'NOPE'"),
        (f"{PLUGINS}:NOT_A_CONTROLLER", "expected an odin_sim.control.interface.Controller"),
        (f"{PLUGINS}:WRONG_STATE", "kernel rejected its state vector (length 5)"),
    ],
)
def test_cli_bad_controller_is_one_line_exit_2(tmp_path, monkeypatch, user_error, spec, message):
    monkeypatch.chdir(tmp_path)
    sets = [f"--set={s}" for s in TINY]
    argv = ["run", "station-keeping", "--controller", spec, "-q", "--out", "out", *sets]
    line = user_error(argv, tmp_path / "out")
    assert message in line, line


def test_installed_package_entry_point(tmp_path) -> None:
    """A package that declares ``odin_sim.controllers`` is found without touching the project."""
    site = tmp_path / "site"
    package = site / "odin_test_plugin"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text(PLUGINS.read_text())
    info = site / "odin_test_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: odin-test-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        textwrap.dedent(
            """\
            [odin_sim.controllers]
            hold_wrench = odin_test_plugin:HOLD_WRENCH
            """
        )
    )
    env = {**_environment(), "PYTHONPATH": str(site)}
    listed = cli("list", cwd=tmp_path, env=env)
    assert listed.returncode == 0, listed.stderr
    assert any(line.split()[:1] == ["hold_wrench"] for line in listed.stdout.splitlines())
    sets = [f"--set={s}" for s in TINY]
    done = cli("run", "station-keeping", "--controller", "hold_wrench", "-q", "--out", "o",
               *sets, cwd=tmp_path, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "o" / "hold_wrench.rrd").is_file()


def _environment() -> dict:
    import os

    return dict(os.environ)
