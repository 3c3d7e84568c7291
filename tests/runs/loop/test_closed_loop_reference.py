"""The compiled closed loop equals the straightforward Python loop kept as the reference.

Two comparisons:

- in this process, ``run(..., compiled=False)``: the same stages run by the interpreter over the
  callback simulator; the kernels those stages call are still compiled, so this checks the
  loop's plumbing (records, order of stages, chunking);
- in a subprocess with ``NUMBA_DISABLE_JIT=1``, the same reference run with every kernel
  interpreted (controllers, kinematics, regions, the fuzzy table, hydro forces, allocation):
  numba compiles nothing there, so a bug in how a kernel is compiled or in what the compiled
  loop hands it (a swapped argument, a wrong record offset, a stale cache) shows up as a
  difference. This is the independent check of the compiled path.

``run(..., compiled=True)`` is ``runs.loop.closed_loop.closed_loop_chunk``: one numba loop that
measures, runs the controller, allocates and calls MuJoCo's C ``mj_step`` with the hydro
forces in ``qfrc_applied``. ``run(..., compiled=False)`` is a plain Python loop over the same
kernels' ``.py_func`` and the reference simulator (a Python ``mjcb_passive`` callback adding
the forces to ``qfrc_passive``). Every RunSignals array must agree within 1e-9 (the issue's
bound).

Observed (mujoco 4.0.1, numba 0.68.1, no ``fastmath`` anywhere): every array is bit-identical
except ``wrench_realized``, which differs by ~1e-14 N: the compiled loop sums B·u in a
plain loop, the reference with NumPy's ``configuration @ act`` (BLAS, another summation
order). That is the only change in the order of floating-point operations; 1e-9 covers it.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from odin_sim.runs.loop.closed_loop import run
from tests.support.paths import REPO
from tests.support.reference_cases import CASES, DURATION_S

TOLERANCE = 1e-9


def _max_abs_difference(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    finite = ~np.isnan(a)
    return float(np.max(np.abs(a[finite] - b[finite]), initial=0.0))


@pytest.mark.parametrize("controller", list(CASES))
def test_compiled_loop_equals_reference(controller: str) -> None:
    scenario = CASES[controller]
    compiled = run(scenario, controller, compiled=True).signals
    reference = run(scenario, controller, compiled=False).signals
    assert compiled.n_samples == round(DURATION_S * scenario.control_rate_hz)
    # the run must exercise the controller: the vehicle moves and the thrusters work
    assert np.ptp(reference.eta[:, :3], axis=0).max() > 1e-3
    assert np.abs(reference.thrust).max() > 0.1

    differences = {}
    for field in dataclasses.fields(compiled):
        a, b = getattr(compiled, field.name), getattr(reference, field.name)
        if isinstance(a, np.ndarray):
            differences[field.name] = _max_abs_difference(a, b)
        elif isinstance(a, float):
            assert (math.isnan(a) and math.isnan(b)) or a == b, field.name
        elif field.name == "region":  # the scenario's region object (None: point controller)
            assert a is b, field.name
        elif field.name == "diagnostics":  # the stages' diagnostic outputs (none shipped)
            assert a == {} and b == {}, field.name
        else:
            assert np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True), field.name
    worst = max(differences, key=differences.get)
    assert differences[worst] <= TOLERANCE, f"{worst}: {differences[worst]:.3g} > {TOLERANCE}"


@pytest.fixture(scope="module")
def interpreted_signals(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("interpreted")
    code = (
        "from tests.support.reference_cases import write_reference_signals\n"
        f"write_reference_signals({str(folder)!r})\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
        timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return folder


@pytest.mark.parametrize("controller", list(CASES))
def test_compiled_loop_equals_fully_interpreted_reference(controller, interpreted_signals) -> None:
    compiled = run(CASES[controller], controller, compiled=True).signals
    reference = np.load(interpreted_signals / f"{controller}.npz")
    assert set(reference.files) >= {"eta", "nu", "wrench_command", "thrust", "sliding"}
    assert np.abs(reference["thrust"]).max() > 0.1  # the controller worked
    differences = {
        name: _max_abs_difference(getattr(compiled, name), reference[name])
        for name in reference.files
    }
    worst = max(differences, key=differences.get)
    assert differences[worst] <= TOLERANCE, f"{worst}: {differences[worst]:.3g} > {TOLERANCE}"
