"""The sensed paper comparison over noise seeds, with 95 % confidence intervals.

Run from the repository root (about 3 s per run; 2 cases × 4 controllers × ``--seeds``)::

    python tools/sensing_seeds.py [--seeds 8] [--out docs/results/sensed-seeds.json]

For each sensed paper scenario (velocity relative to the water) and each seed 1 … n, runs
the four controllers and keeps the window metrics; prints, per controller, the mean and the
95 % interval of the mean, mean ± t₀.₉₇₅(n − 1) · s / √n (Student t), of force and moment
two-norms, max error, chattering, effort and the inside fraction. In paper-constant the seed
changes only the sensor noise; in paper-sine-noise it also changes the current's noise.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.stats import t as student_t

from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop.closed_loop import run
from odin_sim.runs.metrics.run_metrics import compute_metrics

CASES = ("paper-constant-sensed", "paper-sine-noise-sensed")
KEYS = ("force_norm_N", "moment_norm_Nm", "max_error_m", "chattering", "thruster_effort",
        "inside_region_fraction", "estimation_error_rms_m")  # fmt: skip


def interval(values: list[float]) -> tuple[float, float]:
    """(mean, half-width of its 95 % Student-t interval)."""
    x = np.asarray(values, dtype=float)
    half = student_t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size)
    return float(x.mean()), float(half)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--out", type=Path, default=Path("docs/results/sensed-seeds.json"))
    args = parser.parse_args()
    results: dict[str, dict[str, dict[str, list[float]]]] = {}
    for case in CASES:
        results[case] = {c: {k: [] for k in KEYS} for c in PAPER_CONTROLLERS}
        for seed in range(1, args.seeds + 1):
            scenario = load_scenario(case, [f"seed={seed}"])
            for controller in PAPER_CONTROLLERS:
                metrics = compute_metrics(run(scenario, controller).signals, scenario.metrics)
                for k in KEYS:
                    results[case][controller][k].append(metrics[k])
        print(f"\n{case}, {args.seeds} seeds: mean ± 95 % half-width")
        for controller, values in results[case].items():
            cells = [f"{k}={m:.4g}±{h:.2g}" for k in KEYS for m, h in [interval(values[k])]]
            print(controller, " ".join(cells))
    args.out.write_text(json.dumps({"seeds": args.seeds, "runs": results}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
