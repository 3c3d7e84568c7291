"""The installed package: one ``odin_sim`` namespace, beside python-control in one environment.

python-control's import name is ``control``; ``runs`` and ``hydro`` are PyPI packages too. The
project installs only ``odin_sim`` at the top of site-packages, so both import side by side.
The checks run in a fresh interpreter outside the repository, so the repository's own folders
(``control/`` among them) are not on its path: it sees what a user's environment sees.
"""

from __future__ import annotations

import subprocess
import sys

import pytest


def _run_outside_repo(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-I", "-c", code],  # -I: no cwd, no PYTHONPATH on sys.path
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_only_odin_sim_at_the_top_of_site_packages(tmp_path) -> None:
    code = (
        "from importlib import metadata\n"
        "from pathlib import PurePosixPath\n"
        "files = metadata.distribution('odin-sim').files or []\n"
        "parts = [PurePosixPath(str(f)).parts for f in files]\n"
        "print(' '.join(sorted({p[1] if p[0] == '__pycache__' else p[0] for p in parts})))\n"
    )
    done = _run_outside_repo(code, tmp_path)
    assert done.returncode == 0, done.stderr
    tops = set(done.stdout.split())
    allowed = {"odin_sim", ".."}  # "..": the console script in bin/
    unexpected = {
        t for t in tops if t not in allowed and not t.startswith(("odin_sim-", "__editable__"))
    }
    assert not unexpected, f"installed at the top of site-packages: {sorted(unexpected)}"
    assert tops & {"odin_sim", "__editable__.odin_sim-0.1.0.pth"}


def test_python_control_and_odin_sim_import_side_by_side(tmp_path) -> None:
    pytest.importorskip("control", reason="python-control is in the [test] extra")
    code = (
        "import control\n"
        "import odin_sim.control.smc, odin_sim.runs.loop.closed_loop as loop\n"
        "from odin_sim.runs.config.scenario import load_scenario\n"
        "g = control.tf([1], [1, 1])\n"
        "assert abs(control.dcgain(g) - 1.0) < 1e-12\n"
        "assert 'odin_sim' not in control.__file__\n"
        "sets = ['duration_s=1', 'current.window.start_s=0.2', 'current.window.end_s=0.8']\n"
        "sc = load_scenario('station-keeping', [*sets, 'current.window.ramp_s=0.1'])\n"
        "r = loop.run(sc, 'stsmc')\n"
        "print(control.__name__, control.__version__, r.signals.time_s.shape[0])\n"
    )
    done = _run_outside_repo(code, tmp_path)
    assert done.returncode == 0, done.stderr
    name, _version, samples = done.stdout.split()
    assert name == "control"
    assert int(samples) == 1000  # 1 s at 1 kHz
