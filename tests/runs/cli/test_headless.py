"""The command and its workers run MuJoCo without OpenGL (runs.headless), unless the user
chose a backend: ``MUJOCO_GL`` is set to ``disable`` only when unset, before MuJoCo is imported."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

CODE = (
    "import os, sys\n"
    "import odin_sim.runs.cli\n"
    "print(os.environ.get('MUJOCO_GL'), 'mujoco' in sys.modules, 'glfw' in sys.modules)\n"
)


@pytest.mark.parametrize(("preset", "expected"), [(None, "disable"), ("egl", "egl")])
def test_the_cli_disables_mujocos_opengl_unless_the_user_chose(
    tmp_path: Path, preset: str | None, expected: str
) -> None:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if preset is not None:
        env["MUJOCO_GL"] = preset
    done = subprocess.run([sys.executable, "-c", CODE], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    gl, mujoco_loaded, glfw_loaded = done.stdout.split()
    assert gl == expected
    assert mujoco_loaded == "True"  # the CLI's imports load MuJoCo: the variable came first
    if preset is None:
        assert glfw_loaded == "False"
