"""Throughput of ``odin-sim sweep`` on 1 and 2 Dask workers against the single-run loop.

Run by hand (not a timed test), from the repository root::

    python benchmarks/sweep.py [--runs 8] [--repeats 3] [--scenario paper-constant]

Each round, on the same machine and in this order: (1) the baseline, the single-run loop in
this process (``run_task`` of each run one after the other: scenario load, model build, run,
metrics) [s per run]; (2) the same runs as a campaign on a ``LocalCluster`` of 1 worker and
(3) of 2 workers, each cluster started and warmed up (one run per worker, so the numba
kernels are loaded) before the clock starts; the clock covers submission to the last row
stored (``runs.sweep.execute``: scheduling, transfer, Parquet parts). Printed: medians over
the rounds of throughput [runs/min] and efficiency = throughput / (workers / loop time per
run), and the per-run split: scheduling and transfer (the campaign's wall time × workers
minus the workers' time in the task, per run), scenario load, model build (the simulator's
construction, timed apart), run (the closed loop without the build) and metrics. The load
average is printed at the start and the end: the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CAMPAIGN = """
scenario = "{scenario}"
controllers = ["stsmc", "region_stsmc"]
seeds = {{ start = 0, count = {seeds} }}
seed = 1
[set]
duration_s = {duration}
"""


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} CPUs"


def loop_time(tasks) -> tuple[float, dict[str, float]]:
    """Median wall time of one run in this process [s], and the median split [s]."""
    from odin_sim.runs.closed_loop import make_simulator
    from odin_sim.runs.scenario import load_scenario
    from odin_sim.runs.sweep_task import run_task

    walls, split = [], {"load": [], "build": [], "run": [], "metrics": []}
    for task in tasks:
        start = time.perf_counter()
        row = run_task(task)
        walls.append(time.perf_counter() - start)
        assert row["status"] == "ok", row["message"]
        scenario = load_scenario(task.scenario, list(task.overrides))
        t0 = time.perf_counter()
        make_simulator(scenario)
        build = time.perf_counter() - t0
        split["load"].append(row["load_time_s"])
        split["build"].append(build)
        split["run"].append(row["run_time_s"] - build)
        split["metrics"].append(row["metrics_time_s"])
    return statistics.median(walls), {k: statistics.median(v) for k, v in split.items()}


def campaign_time(campaign, workers: int, folder: Path) -> tuple[float, float]:
    """(wall time of the campaign [s], total time the workers spent in tasks [s])."""
    from odin_sim.runs.sweep import execute
    from odin_sim.runs.sweep_cli import _close, _start_cluster
    from odin_sim.runs.sweep_store import PartialStore
    from odin_sim.runs.sweep_task import run_task

    cluster, client = _start_cluster(workers)
    try:
        warm = next(iter(campaign.tasks()))
        addresses = list(client.scheduler_info()["workers"])
        client.gather([client.submit(run_task, warm, workers=[a], pure=False) for a in addresses])
        store = PartialStore.open(folder, campaign, campaign.size(), resume=False)
        start = time.perf_counter()
        execute(campaign, store, client)
        wall = time.perf_counter() - start
        table = store.read_all([])
        busy = sum(table.column("wall_time_s").to_pylist())
        assert table.num_rows == campaign.size()
        assert set(table.column("status").to_pylist()) == {"ok"}
        return wall, busy
    finally:
        _close(client, cluster)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8, help="runs per campaign (even)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds (medians are over them)")
    parser.add_argument("--scenario", default="paper-constant")
    parser.add_argument("--duration", type=float, default=270.0, help="simulated time [s]")
    args = parser.parse_args()

    from odin_sim.runs.campaign import load_campaign

    print(f"start: {load()}; python {sys.version.split()[0]}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(
            CAMPAIGN.format(
                scenario=args.scenario, seeds=max(1, args.runs // 2), duration=args.duration
            )
        )
        campaign = load_campaign(path)
        tasks = list(campaign.tasks())
        loop_time(tasks[:1])  # warm-up: numba kernels from the on-disk cache
        results: dict[str, list[float]] = {
            "loop": [],
            "tp1": [],
            "tp2": [],
            "eff1": [],
            "eff2": [],
            "sched1": [],
            "sched2": [],
        }
        splits = []
        for r in range(args.repeats):
            per_run, split = loop_time(tasks)
            splits.append(split)
            results["loop"].append(per_run)
            for workers in (1, 2):
                wall, busy = campaign_time(campaign, workers, Path(tmp) / f"r{r}w{workers}")
                throughput = 60.0 * len(tasks) / wall  # [runs/min]
                results[f"tp{workers}"].append(throughput)
                results[f"eff{workers}"].append(throughput / (60.0 * workers / per_run))
                results[f"sched{workers}"].append((wall * workers - busy) / len(tasks))
            print(
                f"round {r + 1}: loop {per_run:.3f} s/run, 1 worker "
                f"{results['tp1'][-1]:.1f} runs/min (eff {results['eff1'][-1]:.2f}), 2 workers "
                f"{results['tp2'][-1]:.1f} runs/min (eff {results['eff2'][-1]:.2f})"
            )
    med = {k: statistics.median(v) for k, v in results.items()}
    split = {k: statistics.median(s[k] for s in splits) for k in splits[0]}
    loop = med["loop"]
    print(
        f"\n{len(tasks)} runs of {args.scenario}, {args.duration:g} s simulated each "
        f"(stsmc and region_stsmc); medians of {args.repeats} rounds"
    )
    print("| item | value | ratio |")
    print("| --- | --- | --- |")
    print(f"| single-run loop (baseline) | {loop:.3f} s per run, {60 / loop:.1f} runs/min | 1.00 |")
    for w in (1, 2):
        print(
            f"| campaign, {w} worker{'s' if w > 1 else ''} | {med[f'tp{w}']:.1f} runs/min | "
            f"efficiency {med[f'eff{w}']:.3f} (target >= 0.85 on 2) |"
        )
    print("\nper-run split [s] (fraction of the loop time per run)")
    rows = [
        ("scheduling and transfer, 1 worker", med["sched1"]),
        ("scheduling and transfer, 2 workers", med["sched2"]),
        ("scenario load", split["load"]),
        ("model build", split["build"]),
        ("run (closed loop without the build)", split["run"]),
        ("metrics", split["metrics"]),
    ]
    for name, value in rows:
        print(f"| {name} | {value:.4f} | {value / loop:.3f} |")
    overhead = max(med["sched2"], 0.0) + split["load"] + split["build"]
    print(
        f"\noverhead per run (scheduling + scenario load + model build): {overhead:.4f} s = "
        f"{overhead / loop:.3f} of a run (target <= 0.10); with the metrics: "
        f"{(overhead + split['metrics']) / loop:.3f}"
    )
    print(f"end: {load()}")
    return 0


if __name__ == "__main__":
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    sys.exit(main())
