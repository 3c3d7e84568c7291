"""What a controller in plain Python costs: per control tick beyond its own time, and per run.

Run by hand (not a timed test), from the repository root::

    PYTHONPATH=. python benchmarks/python_controller.py [--repeats 7] [--calls 20000]

In one process, after a warm-up call of each item, it measures the median (and the min) over
``--repeats`` rounds of:

1. **per call** [µs], ``--calls`` calls each, with the same records as a run's tick:
   (a) the compiled example PID's kernel called through its function pointer by a compiled
   loop (the compiled controller's cost); (b) a Python tick that does nothing, through the
   callback of ``control.python_tick`` (the adapter's own cost); (c) the numpy twin of the PID
   (``examples/pid_controller_python.py``) through the callback; (d) the same function called
   directly from a Python loop (its own time). The cost per tick on top of the function's own
   time is (c) − (d) (target ≤ 20 µs, issue 21).
2. **runs** [s], end to end (``runs.loop.closed_loop.run``: set-up included) of 60 s of station
   keeping (the current from 20 % to 80 % of the run), the compiled PID and its twin, at
   100 Hz control (10 physics steps a tick) and at 1 kHz: the ratio Python / compiled (target
   ≤ 3× at 100 Hz), and the cost per tick on top of the function's own time seen in a whole
   run: (run_py − run_compiled) / ticks − ((d) − (a)).

Every figure is this process's CPU time (``time.process_time``), not the wall clock: on a
shared machine (the 2-core machine with other jobs running) the wall clock counts the time
spent waiting for a core, which says nothing of the controller; the wall-clock medians are
printed beside the runs. Rounds are interleaved (one of each item per round, each round
starting one item later), so that load from other processes (cache and memory contention,
which CPU time does not remove) spreads over all items. The load average is printed at the
start and at the end.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: make the repository importable
    sys.path.insert(0, str(REPO))

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from odin_sim.control.interface import (  # noqa: E402
    KERNEL_OK,
    OUT_SIZE,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_SIZE,
    TICK_V_D,
    Controller,
)
from odin_sim.control.python_tick import PythonKernel  # noqa: E402
from odin_sim.control.registry import load_controller  # noqa: E402
from odin_sim.runs.config.scenario import load_scenario  # noqa: E402
from odin_sim.runs.loop.closed_loop import ControllerSlot, control_stage, run  # noqa: E402

PID_SPEC = f"{REPO / 'examples' / 'pid_controller.py'}:PID"
PID_PY_SPEC = f"{REPO / 'examples' / 'pid_controller_python.py'}:PID_PY"
TARGET_TICK_US = 20.0
TARGET_RATIO_100HZ = 3.0


@njit(cache=True)
def call_kernel(n: int, kernel, controller: ControllerSlot, tick, out) -> float:
    """``n`` calls of ``kernel`` through the loop's own controller stage (its function
    pointer), as the closed loop calls it at each tick."""
    total = 0.0
    for _ in range(n):
        control_stage(kernel, controller, tick, out)
        total += out[0]
    return total


def nothing(parameters, state, tick, out) -> int:
    """A Python tick that does nothing: what is left is the adapter's cost."""
    return KERNEL_OK


def tick_record() -> np.ndarray:
    """A tick record like a run's: a pose off the set point, a velocity, a moving reference."""
    tick = np.zeros(TICK_SIZE)
    tick[TICK_DT] = 1e-3
    tick[TICK_ETA : TICK_ETA + 6] = [0.1, -0.05, -0.98, 0.01, -0.02, 0.3]
    tick[TICK_NU : TICK_NU + 6] = [0.02, 0.01, -0.01, 0.001, 0.002, -0.003]
    tick[TICK_P_D : TICK_P_D + 3] = [0.0, 0.0, -1.0]
    tick[TICK_V_D : TICK_V_D + 3] = [0.01, 0.02, 0.0]
    return tick


def per_call_items(calls: int) -> dict[str, Callable[[], float]]:
    """Each item: CPU µs per call of ``calls`` calls."""
    compiled, twin = load_controller(PID_SPEC), load_controller(PID_PY_SPEC)
    gains = np.array([40.0, 4.0, 80.0, 20.0, 1.0, 10.0])
    tick, out = tick_record(), np.zeros(OUT_SIZE)

    def slot() -> ControllerSlot:
        return ControllerSlot(gains.copy(), np.zeros(6))

    idle = Controller("nothing", "", compiled.gains, 6, tick=nothing)
    kernels = {
        "a": compiled.kernel,
        "b": PythonKernel(idle),
        "c": PythonKernel(twin),
    }

    def through(key: str) -> Callable[[], float]:
        def measure() -> float:
            controller = slot()
            start = time.process_time()
            call_kernel(calls, kernels[key], controller, tick, out)
            return (time.process_time() - start) / calls * 1e6

        return measure

    def direct() -> float:
        parameters, state = gains.copy(), np.zeros(6)
        function = twin.tick
        start = time.process_time()
        for _ in range(calls):
            function(parameters, state, tick, out)
        return (time.process_time() - start) / calls * 1e6

    return {
        "(a) compiled PID kernel": through("a"),
        "(b) Python tick doing nothing, by callback": through("b"),
        "(c) numpy PID twin, by callback": through("c"),
        "(d) numpy PID twin, called directly": direct,
    }


WALL: dict[str, list[float]] = {}
"""The runs' wall times [s], by item (printed beside their CPU times)."""


def timed_run(name: str, scenario: object, spec: str) -> float:
    """CPU seconds of one run (its wall time kept in :data:`WALL`)."""
    start = time.process_time()
    wall = run(scenario, spec).wall_time_s
    WALL.setdefault(name, []).append(wall)
    return time.process_time() - start


def run_items(duration_s: float) -> tuple[dict[str, Callable[[], float]], dict[str, int]]:
    """Each item: a run's CPU time [s]; and each rate's number of ticks."""
    items: dict[str, Callable[[], float]] = {}
    ticks: dict[str, int] = {}
    for rate in (100, 1000):
        scenario = load_scenario(
            "station-keeping",
            [
                f"duration_s={duration_s}",
                f"control_rate_hz={rate}",
                f"current.window.start_s={0.2 * duration_s}",
                f"current.window.end_s={0.8 * duration_s}",
                "velocity_feedback=ground",
            ],
        )
        ticks[f"{rate} Hz"] = round(duration_s * rate)
        for label, spec in (("compiled PID", PID_SPEC), ("numpy PID twin", PID_PY_SPEC)):
            name = f"run {rate} Hz, {label}"
            items[name] = lambda n=name, s=scenario, c=spec: timed_run(n, s, c)
    return items, ticks


def interleaved(items: dict[str, Callable[[], float]], repeats: int) -> dict[str, list[float]]:
    """``repeats`` rounds of every item, round r starting at item r (mod the count)."""
    names = list(items)
    for name in names:  # warm-up: kernels loaded, the loop's machine code in memory
        items[name]()
    samples: dict[str, list[float]] = {name: [] for name in names}
    for r in range(repeats):
        for i in range(len(names)):
            name = names[(r + i) % len(names)]
            samples[name].append(items[name]())
    return samples


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeats", type=int, default=7, help="rounds (>= 3)")
    parser.add_argument("--calls", type=int, default=20_000, help="calls per per-call sample")
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s per run")
    args = parser.parse_args()
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__};"
        f" {load()}"
    )
    calls = per_call_items(args.calls)
    runs, ticks = run_items(args.duration)
    samples = interleaved({**calls, **runs}, max(3, args.repeats))
    median = {name: statistics.median(values) for name, values in samples.items()}

    rounds = len(samples[next(iter(calls))])
    print(f"\nper call, {args.calls} calls, CPU time, median (min) over {rounds} rounds:")
    for name in calls:
        print(f"  {name:<46} {median[name]:8.3f} µs  ({min(samples[name]):.3f})")
    overhead = (
        median["(c) numpy PID twin, by callback"] - median["(d) numpy PID twin, called directly"]
    )
    met = "met" if overhead <= TARGET_TICK_US else "NOT met"
    print(f"  per tick on top of the function's own time (c) − (d): {overhead:.3f} µs "
          f"(target ≤ {TARGET_TICK_US:g} µs: {met})")  # fmt: skip
    own_extra = median["(d) numpy PID twin, called directly"] - median["(a) compiled PID kernel"]

    print(f"\nruns of {args.duration:g} s of station keeping, end to end, CPU time, median (min):")
    labels = ("compiled PID", "numpy PID twin")
    for rate in ("100 Hz", "1000 Hz"):
        compiled = median[f"run {rate}, compiled PID"]
        python = median[f"run {rate}, numpy PID twin"]
        ratio = python / compiled
        per_tick = (python - compiled) / ticks[rate] * 1e6 - own_extra
        target = ""
        if rate == "100 Hz":
            verdict = "met" if ratio <= TARGET_RATIO_100HZ else "NOT met"
            target = f" (target ≤ {TARGET_RATIO_100HZ:g}×: {verdict})"
        fastest_compiled = min(samples[f"run {rate}, compiled PID"])
        fastest_python = min(samples[f"run {rate}, numpy PID twin"])
        print(
            f"  {rate:>7}: compiled {compiled:.3f} s ({fastest_compiled:.3f}),"
            f" Python {python:.3f} s ({fastest_python:.3f}):"
            f" {ratio:.2f}×{target}; beyond the function's own time {per_tick:.2f} µs per tick"
        )
        walls = [statistics.median(WALL[f"run {rate}, {k}"][1:]) for k in labels]
        print(f"           wall clock, median: compiled {walls[0]:.3f} s, Python {walls[1]:.3f} s")
    print(f"\n{load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
