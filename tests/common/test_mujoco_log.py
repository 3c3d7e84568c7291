"""An unstable run reports MuJoCo's warning in its one error line: nothing on stdout, no
``MUJOCO_LOG.TXT`` in the working folder, exit status 1 (run in a fresh process, where
MuJoCo's C handler would otherwise print and write)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

UNSTABLE = [
    "--set", "duration_s=3", "--set", "current.window.start_s=1",
    "--set", "current.window.end_s=2.5", "--set", "current.window.ramp_s=0.2",
    "--set", "controllers.smc.K=1e11", "--set", "thrusters.max_thrust_N=1e12",
]  # fmt: skip


@pytest.mark.parametrize("command", ["run", "compare"])
def test_an_unstable_run_prints_one_line_and_writes_no_log(tmp_path: Path, command: str) -> None:
    out = tmp_path / "out"
    argv = [command, "station-keeping", "--out", str(out), "-q", *UNSTABLE]
    if command == "run":
        argv += ["-c", "smc"]
    else:
        argv += ["--jobs", "2"]
    done = subprocess.run(
        [sys.executable, "-c", "from odin_sim.runs.cli import main; raise SystemExit(main())",
         *argv],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env=dict(os.environ),
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("odin-sim: error: smc: the simulation became unstable")
    assert "MuJoCo: Nan, Inf or huge value in CTRL" in lines[0]  # MuJoCo's own words
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert not out.exists()
