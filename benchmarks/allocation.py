"""Cost of the allocators: per call, and in the closed loop (blind vs fault-tolerant).

Run by hand (not a timed test), from the repository root::

    python benchmarks/allocation.py [--repeats 7] [--duration 40]

1. ns per call, from a numba loop over 20 000 wrenches (medians of ``--repeats`` interleaved
   rounds, the least disturbed round in brackets), for: the old ``allocate`` (scaled
   pseudo-inverse), the allocation stage as the closed loop calls it (``blind_allocation``,
   a lean kernel, in ``pseudo_inverse`` mode; ``fault_tolerant_allocation`` in ``box_qp`` mode)
   with no fault, with thruster 1 dead and known, and on demands large enough that the
   active set runs (τ ~ N(0, 100²) N: most calls saturate). Ratios are against the old allocate.
2. µs per simulated step of ``runs.loop.closed_loop.run`` on ``paper-constant-fault`` (region
   STSMC, ``--duration`` s, the fault at 150 s moved to 10 s so it is known for most of the
   run) with each allocator, and their ratio.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from numba import njit

from odin_sim.hydro.allocation import allocate
from odin_sim.hydro.fault_allocation import (
    REPORT_SIZE,
    AllocationSlot,
    allocation_slot,
    allocation_stage,
)
from odin_sim.hydro.simulator import Simulator
from odin_sim.hydro.thruster_faults import ThrusterFault, fault_table
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run

CALLS = 20_000


@njit(cache=True)
def _loop_allocate(taus: np.ndarray, pinv: np.ndarray, limit: np.ndarray) -> float:
    out = np.empty(8)
    total = 0.0
    for j in range(taus.shape[0]):
        allocate(taus[j], pinv, limit, out)
        total += out[0]
    return total


@njit(cache=True)
def _loop_stage(taus: np.ndarray, slot: AllocationSlot) -> float:
    out = np.empty(8)
    report = np.empty(REPORT_SIZE)
    total = 0.0
    for j in range(taus.shape[0]):  # the stage as the closed loop calls it (by the slot's type)
        allocation_stage(1.0, taus[j], slot, out, report)
        total += out[0]
    return total


def _per_call_items() -> dict[str, object]:
    sim = Simulator()
    B, pinv, limit = sim.vehicle.configuration_matrix, sim.allocation, sim.vehicle.max_thrust
    rng = np.random.default_rng(0)
    small = rng.normal(size=(CALLS, 6)) * 10.0
    large = rng.normal(size=(CALLS, 6)) * 100.0
    healthy = fault_table(())
    dead = fault_table((ThrusterFault(1, "dead", 0.0, 0.0),))

    def slot(name: str, table: np.ndarray) -> AllocationSlot:
        return allocation_slot(name, B, pinv, limit, table)

    return {
        "old allocate (scaled pseudo-inverse)": lambda: _loop_allocate(small, pinv, limit),
        "stage, pseudo_inverse": lambda: _loop_stage(small, slot("pseudo_inverse", healthy)),
        "stage, box_qp, no fault": lambda: _loop_stage(small, slot("box_qp", healthy)),
        "stage, box_qp, thruster 1 dead": lambda: _loop_stage(small, slot("box_qp", dead)),
        "stage, box_qp, τ ~ N(0, 100²) (active set)": lambda: _loop_stage(
            large, slot("box_qp", healthy)
        ),
        "old allocate, τ ~ N(0, 100²)": lambda: _loop_allocate(large, pinv, limit),
    }


def _interleaved(items: dict[str, object], repeats: int, per: float) -> dict[str, list[float]]:
    times: dict[str, list[float]] = {name: [] for name in items}
    names = list(items)
    for round_ in range(repeats):
        for i in range(len(names)):
            name = names[(i + round_) % len(names)]
            start = time.perf_counter()
            items[name]()  # type: ignore[operator]
            times[name].append((time.perf_counter() - start) / per)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=40.0)
    args = parser.parse_args()

    items = _per_call_items()
    for item in items.values():  # compile / load from the cache
        item()  # type: ignore[operator]
    times = _interleaved(items, args.repeats, CALLS / 1e9)
    base = statistics.median(times["old allocate (scaled pseudo-inverse)"])
    print("| allocation, per call | ns per call | × old allocate |")
    print("| --- | --- | --- |")
    for name, values in times.items():
        m = statistics.median(values)
        print(f"| {name} | {m:.0f} ({min(values):.0f}) | {m / base:.2f} |")

    loops = {}
    for allocator in ("pseudo_inverse", "box_qp"):
        scenario = load_scenario(
            "paper-constant-fault",
            [f"duration_s={args.duration}", "current.window.start_s=5",
             f"current.window.end_s={args.duration - 5}",
             f"thrusters.allocator={allocator}",
             'faults=[{thruster=1, kind="dead", at_s=10.0, detected_after_s=0.5}]'],
        )  # fmt: skip
        n_steps = round(args.duration / scenario.timestep_s)
        loops[allocator] = (lambda s=scenario: run(s, "region_stsmc"), n_steps)
    for f, _ in loops.values():
        f()
    steps = next(iter(loops.values()))[1]
    loop_times = _interleaved(
        {name: f for name, (f, _) in loops.items()}, max(3, args.repeats // 2), steps / 1e6
    )
    print("\n| closed loop, region STSMC, thruster 1 dead at 10 s | µs per step | × blind |")
    print("| --- | --- | --- |")
    blind = statistics.median(loop_times["pseudo_inverse"])
    for name, values in loop_times.items():
        m = statistics.median(values)
        print(f"| {name} | {m:.2f} ({min(values):.2f}) | {m / blind:.2f} |")


if __name__ == "__main__":
    main()
