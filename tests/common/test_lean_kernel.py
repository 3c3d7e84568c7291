"""Every compiled kernel states whether it counts references, so that no caller decides it.

numba (0.68) compiles a callee with the flags it inherits from its first caller unless the
callee sets them itself, keeps one build per signature, and stores that build in its on-disk
cache under a key without the flags. A helper that a ``@lean_kernel`` (``_nrt=False``) caller
compiled first was then the lean build for every later caller too, in that process and in
every process that loaded the cache. ``frames.rotation_matrix_into`` returns its ``out``
array: its lean build hands the array back without a reference, which an ordinary caller (the
region controller) later releases, and the heap breaks ("double free", "malloc(): unaligned
tcache chunk"): a Gymnasium episode followed by ``odin-sim compare paper-constant --figures``
crashed 4 times in 6 from a fresh cache. Hence the rule: every kernel of the package says
``_nrt=True`` or ``_nrt=False`` (``common/lean_kernel.py``).
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest
from numba.core.registry import CPUDispatcher

PACKAGES = ("common", "hydro", "control", "runs", "envs")
SKIPPED = ("odin_sim.runs.cli",)  # parses and prints; compiles nothing


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        module = importlib.import_module(f"odin_sim.{package}")
        names.append(module.__name__)
        for info in pkgutil.walk_packages(module.__path__, prefix=f"odin_sim.{package}."):
            if not info.name.startswith(SKIPPED):
                names.append(info.name)
    return names


def test_every_kernel_states_its_reference_counting() -> None:
    """Each numba dispatcher defined in the package sets ``_nrt`` itself."""
    unstated = []
    found = 0
    for name in _modules():
        module = importlib.import_module(name)
        for attribute, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == name:
                found += 1
                if "_nrt" not in value.targetoptions:
                    unstated.append(f"{name}.{attribute}")
    assert found > 50, f"only {found} kernels found: the walk missed modules"
    assert not unstated, "kernels without an explicit _nrt (see common/lean_kernel.py):\n  " + (
        "\n  ".join(unstated)
    )


_BUILD_OF_HELPER = """
import sys
import numpy as np
from odin_sim.common.frames import rotation_matrix_into
if sys.argv[1] == "lean-caller-first":
    from odin_sim.envs.kernels import OBSERVATION_SIZE, observation_into
    from odin_sim.control.interface import TICK_SIZE
    observation_into(np.zeros(TICK_SIZE), np.zeros((3, 3)), np.zeros(OBSERVATION_SIZE))
rotation_matrix_into(0.1, 0.2, 0.3, np.zeros((3, 3)))
(overload,) = [c for s, c in rotation_matrix_into.overloads.items()
               if s[3].layout == "C"]
print(overload.fndesc.mangled_name)
"""


def _helper_build(order: str, cache: Path) -> str:
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    done = subprocess.run(
        [sys.executable, "-c", _BUILD_OF_HELPER, order],
        capture_output=True,
        text=True,
        env=environment,
        check=True,
        timeout=600,
    )
    name = done.stdout.strip().splitlines()[-1]
    return re.sub(r"B\d+v\d+", "", name, count=1)  # numba's per-process build counter


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="nothing is compiled")
def test_a_lean_caller_does_not_decide_a_helpers_build(tmp_path: Path) -> None:
    """``rotation_matrix_into`` compiled first under the envs' lean ``observation_into`` is
    the same build (its mangled name carries numba's flags) as compiled on its own."""
    alone = _helper_build("alone", tmp_path / "alone")
    after_lean = _helper_build("lean-caller-first", tmp_path / "lean")
    assert after_lean == alone
