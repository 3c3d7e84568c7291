"""Cost of realistic sensing: the closed-loop step with sensors + EKF against the ideal step.

Run by hand (not a timed test), from the repository root::

    python benchmarks/sensing.py [--repeats 7] [--duration 60]

For each controller, in one process after a warm-up run of each mode (which compiles or loads
the kernels), ``--repeats`` interleaved rounds of ``runs.loop.closed_loop.run`` on paper-constant
(velocity relative to the water; the window moved into the shortened run), ideal and
realistic, same controller, same scenario otherwise. Prints the median µs per simulated step
(1 ms) of each, the least disturbed round in brackets, and the ratio of the medians (target
≤ 2×). Whole-run wall time, set-up included (the noise is drawn in ``prepare``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s per run")
    args = parser.parse_args()
    window = [f"duration_s={args.duration}", f"current.window.start_s={args.duration / 3}",
              f"current.window.end_s={2 * args.duration / 3}"]  # fmt: skip
    scenarios = {
        mode: load_scenario("paper-constant", [*window, f"sensing.mode={mode}"])
        for mode in ("ideal", "realistic")
    }
    steps = round(args.duration / scenarios["ideal"].timestep_s)
    print(f"load average {os.getloadavg()[0]:.2f}; {args.repeats} rounds of {args.duration:g} s")
    print("| controller | ideal µs/step | realistic µs/step | ratio | target |")
    print("| --- | --- | --- | --- | --- |")
    for controller in PAPER_CONTROLLERS:
        samples: dict[str, list[float]] = {"ideal": [], "realistic": []}
        for scenario in scenarios.values():
            run(scenario, controller)  # warm-up
        for r in range(args.repeats):
            order = list(scenarios) if r % 2 == 0 else list(reversed(scenarios))
            for mode in order:
                start = time.perf_counter()
                run(scenarios[mode], controller)
                samples[mode].append((time.perf_counter() - start) / steps * 1e6)
        ideal, real = (statistics.median(samples[m]) for m in ("ideal", "realistic"))
        ratio = real / ideal
        print(f"| {controller} | {ideal:.2f} ({min(samples['ideal']):.2f}) | {real:.2f} "
              f"({min(samples['realistic']):.2f}) | {ratio:.2f} | ≤ 2 × {'met' if ratio <= 2 else 'NOT met'} |")  # fmt: skip # noqa: E501
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
