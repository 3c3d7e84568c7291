"""A control tick of the paper's controllers allocates at most two arrays: the region STSMC's
twenty temporaries a tick (ten in its reference, seven in its wrench, three in the model terms)
and the point controllers' four were 19 ns each on this project's machine, about 8 % of a
region STSMC step. Counted with numba's allocation statistics, in a subprocess (they are
switched on by ``NUMBA_NRT_STATS`` before numba is imported); no time is measured."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from odin_sim.control.registry import PAPER_CONTROLLERS

PROGRAM = """
import json, sys, tempfile
from pathlib import Path
from numba.core.runtime import rtsys
from odin_sim.runs import comparison
def scenario(duration_s):
    return comparison._scenario("paper-sine-noise", [f"duration_s={duration_s}",
        "current.window.start_s=1", "current.window.end_s=3", "current.window.ramp_s=0.2"])
short, long = scenario(4), scenario(8)
spool = Path(tempfile.mkdtemp()) / "run.f64"
def allocations(run_scenario, controller):
    before = rtsys.get_allocation_stats().alloc
    comparison.execute_run(run_scenario, controller, spool)
    return rtsys.get_allocation_stats().alloc - before
per_tick = {}
for controller in sys.argv[1:]:
    comparison.execute_run(short, controller, spool)  # kernels loaded (and numba's runtime)
    # the 4 s more of the long run: its ticks' allocations, not the run's set-up
    per_tick[controller] = (allocations(long, controller) - allocations(short, controller)) / 4000
print(json.dumps(per_tick))
"""


@pytest.fixture(scope="module")
def allocations_per_tick() -> dict[str, float]:
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    done = subprocess.run([sys.executable, "-c", PROGRAM, *PAPER_CONTROLLERS], env=env,
                          capture_output=True, text=True, timeout=600, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("controller", PAPER_CONTROLLERS)
def test_a_tick_allocates_at_most_two_arrays(controller: str, allocations_per_tick) -> None:
    # the 4000 ticks between a 4 s and an 8 s run; their chunks' arrays add a little
    assert allocations_per_tick[controller] <= 2.2
