"""Throughput of ``odin-sim sweep`` on 1 and 2 Dask workers against the single-run loop.

Run by hand (not a timed test), from the repository root::

    python benchmarks/sweep.py [--runs 8] [--repeats 3] [--scenario paper-constant]
                               [--skip-defaults] [--skip-ceiling]

Each round, on the same machine and in this order:

1. the baseline: the single-run loop in this process (``run_task`` of each run one after the
   other: scenario load, model build, run, metrics) [s per run], with its minor page faults;
2. the same runs as a campaign on a ``LocalCluster`` of 1 and of 2 workers as ``odin-sim
   sweep`` starts it (``runs.sweep.cluster.start_local_cluster``: ``runs.sweep.workers``' settings),
   each cluster started and warmed up (one run per worker, so the numba kernels are loaded)
   before the clock starts; the clock covers submission to the last row stored
   (``runs.sweep.engine.execute``: scheduling, transfer, Parquet parts);
3. unless ``--skip-defaults``: the same on a LocalCluster with Dask's default settings (same
   arguments, no ``runs.sweep.workers``), which is what the settings are worth;
4. unless ``--skip-ceiling``, right after the 2-worker campaign of (2): the ceiling of any
   scheduler on this machine, without Dask: two plain processes started together, each
   running the same half of the runs (both controllers alike) one after the other, against
   one such process alone (``--plain-child``: this script as that process); and, at the end
   of the round, that one process again with Dask's ``MALLOC_TRIM_THRESHOLD_=65536`` in its
   environment (what the variable alone costs, no Dask involved).

Printed: medians over the rounds of throughput [runs/min] and efficiency = throughput /
(workers / loop time per run); the wall and CPU time a worker's task thread takes per run
against the loop's (the CPU ratio is the one other jobs on the machine disturb least); per run,
the workers' minor page faults, the CPU time of each worker's other threads (its event loop:
heartbeats, monitors, the profiler) and the CPU time of this process (client, scheduler and
nannies of a LocalCluster); the per-run split: scheduling and transfer (the campaign's wall
time × workers minus the workers' time in the task, per run), scenario load, model build (the
simulator's construction, timed apart), run (the closed loop without the build) and metrics;
and the plain two-process ceiling (and the 2-worker efficiency as a fraction of it, round by
round). The load average is printed at the start, after each round and at the end, with the
steal time the hypervisor reports: the machine may be shared, so compare ratios measured in
the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
TRIM_VARIABLE = "MALLOC_TRIM_THRESHOLD_"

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


def steal_s() -> float:
    """CPU time the hypervisor gave to others while this VM wanted it, all CPUs [s]."""
    with open("/proc/stat") as f:
        fields = f.readline().split()
    return int(fields[8]) / os.sysconf("SC_CLK_TCK") if len(fields) > 8 else 0.0


def minor_faults() -> int:
    """Minor page faults of this process so far [-]."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def loop_time(tasks) -> tuple[float, dict[str, float]]:
    """Median wall time of one run in this process [s], and the median split [s] / faults."""
    from odin_sim.runs.config.scenario import load_scenario
    from odin_sim.runs.loop.closed_loop import make_simulator
    from odin_sim.runs.sweep.task import run_task

    walls, split = [], {"load": [], "build": [], "run": [], "metrics": [], "faults": [], "cpu": []}
    for task in tasks:
        faults, cpu = minor_faults(), time.thread_time()
        start = time.perf_counter()
        row = run_task(task)
        walls.append(time.perf_counter() - start)
        split["cpu"].append(time.thread_time() - cpu)
        split["faults"].append(minor_faults() - faults)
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


def worker_counters() -> dict[str, float]:
    """In a worker: its minor page faults [-], its CPU time [s] and its task threads' [s]."""
    tick = os.sysconf("SC_CLK_TCK")
    task_threads = {t.native_id for t in threading.enumerate() if "Dask-Default-Threads" in t.name}
    task_cpu = 0.0
    for tid in task_threads:
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        task_cpu += (int(fields[11]) + int(fields[12])) / tick  # utime + stime
    times = os.times()
    return {
        "faults": float(minor_faults()),
        "cpu": times.user + times.system,
        "task_cpu": task_cpu,
        "trim": float(os.environ.get(TRIM_VARIABLE) or 0),
    }


def dask_defaults_cluster(workers: int) -> tuple[Any, Any]:
    """``runs.sweep.cluster.start_local_cluster``'s LocalCluster without ``runs.sweep.workers``."""
    from distributed import Client, LocalCluster

    from odin_sim.runs.sweep.workers import local_cluster_kwargs

    cluster = LocalCluster(**local_cluster_kwargs(workers))
    return cluster, Client(cluster)


def campaign_time(
    campaign, start_cluster: Callable[[int], tuple[Any, Any]], workers: int, folder: Path
) -> dict[str, float]:
    """One campaign on a fresh cluster: wall [s], busy [s] and per-run counters."""
    from odin_sim.runs.sweep.cluster import close_cluster
    from odin_sim.runs.sweep.engine import execute
    from odin_sim.runs.sweep.store import PartialStore
    from odin_sim.runs.sweep.task import run_task

    cluster, client = start_cluster(workers)
    try:
        warm = next(iter(campaign.tasks()))
        addresses = list(client.scheduler_info()["workers"])
        client.gather([client.submit(run_task, warm, workers=[a], pure=False) for a in addresses])
        store = PartialStore.open(folder, campaign, campaign.size(), resume=False)
        before, here = client.run(worker_counters), os.times()
        start = time.perf_counter()
        execute(campaign, store, client)
        wall = time.perf_counter() - start
        after, there = client.run(worker_counters), os.times()
        table = store.read_all([])
        busy = sum(table.column("wall_time_s").to_pylist())
        assert table.num_rows == campaign.size()
        assert set(table.column("status").to_pylist()) == {"ok"}
        runs = table.num_rows
        delta = {
            k: sum(after[a][k] - before[a][k] for a in after if a in before)
            for k in ("faults", "cpu", "task_cpu")
        }
        return {
            "wall": wall,
            "busy": busy,
            "faults": delta["faults"] / runs,
            "task_cpu": delta["task_cpu"] / runs,
            "loop_cpu": (delta["cpu"] - delta["task_cpu"]) / runs,
            "client_cpu": (there.user + there.system - here.user - here.system) / runs,
            "trim": max(a["trim"] for a in after.values()),
        }
    finally:
        close_cluster(client, cluster)


def plain_child(campaign_path: str, indices: str) -> int:
    """``--plain-child``: warm up, say ready, wait for a line on stdin, run, print times."""
    from odin_sim.runs.config.campaign import load_campaign
    from odin_sim.runs.sweep.task import run_task

    tasks = list(load_campaign(campaign_path).tasks())
    chosen = [tasks[int(i)] for i in indices.split(",")]
    run_task(chosen[0])  # numba kernels from the on-disk cache, scenario files
    print("ready", flush=True)
    sys.stdin.readline()
    faults, cpu = minor_faults(), time.process_time()
    start = time.monotonic()  # system-wide clock: comparable between processes
    for task in chosen:
        assert run_task(task)["status"] == "ok"
    end = time.monotonic()
    cpu, faults = time.process_time() - cpu, minor_faults() - faults
    print(json.dumps({"start": start, "end": end, "cpu": cpu, "faults": faults}), flush=True)
    return 0


def plain_processes(
    campaign_path: Path, groups: list[list[int]], extra_env: dict[str, str] | None = None
) -> dict[str, float]:
    """Plain processes running their groups of runs at the same moment: the wall time from
    the first start to the last end [s], their CPU time [s] and minor page faults [-]."""
    env = {k: v for k, v in os.environ.items() if k != TRIM_VARIABLE}  # as a shell would
    env.update(extra_env or {})
    children = [
        subprocess.Popen(
            [
                sys.executable,
                str(Path(__file__).resolve()),
                "--plain-child",
                str(campaign_path),
                ",".join(str(i) for i in group),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for group in groups
    ]
    try:
        for child in children:
            assert child.stdout.readline().strip() == "ready"
        for child in children:
            child.stdin.write("go\n")
            child.stdin.flush()
        times = [json.loads(child.stdout.readline()) for child in children]
        for child in children:
            child.wait(timeout=60)
    finally:
        for child in children:
            if child.poll() is None:
                child.kill()
    return {
        "wall": max(t["end"] for t in times) - min(t["start"] for t in times),
        "cpu": sum(t["cpu"] for t in times),
        "faults": sum(t["faults"] for t in times),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8, help="runs per campaign (even)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds (medians are over them)")
    parser.add_argument("--scenario", default="paper-constant")
    parser.add_argument("--duration", type=float, default=270.0, help="simulated time [s]")
    parser.add_argument("--skip-defaults", action="store_true", help="no Dask-defaults cluster")
    parser.add_argument("--skip-ceiling", action="store_true", help="no plain two-process run")
    parser.add_argument(
        "--plain-child", nargs=2, metavar=("CAMPAIGN", "INDICES"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.plain_child:
        return plain_child(*args.plain_child)

    from odin_sim.runs.config.campaign import load_campaign
    from odin_sim.runs.sweep.cluster import start_local_cluster

    settings: dict[str, Callable[[int], tuple[Any, Any]]] = {"odin": start_local_cluster}
    if not args.skip_defaults:
        settings["dask"] = dask_defaults_cluster
    label = {"odin": "odin-sim settings", "dask": "Dask defaults"}
    print(f"start: {load()}; python {sys.version.split()[0]}")
    steal_start = steal_s()
    results: dict[str, list[float]] = {}

    def note(key: str, value: float) -> None:
        results.setdefault(key, []).append(value)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(
            CAMPAIGN.format(
                scenario=args.scenario, seeds=max(1, args.runs // 2), duration=args.duration
            )
        )
        campaign = load_campaign(path)
        tasks = list(campaign.tasks())
        half = len(tasks) // 2
        # half the runs, both controllers alike (the campaign lists one controller's first)
        pairs = zip(range(half), range(half, 2 * half), strict=True)
        sample = [i for pair in pairs for i in pair][:half]
        loop_time(tasks[:1])  # warm-up: numba kernels from the on-disk cache
        splits = []
        for r in range(args.repeats):
            per_run, split = loop_time(tasks)
            splits.append(split)
            note("loop", per_run)
            line = [f"round {r + 1}: loop {per_run:.3f} s/run"]
            for name, start_cluster in settings.items():
                for workers in (1, 2):
                    c = campaign_time(
                        campaign, start_cluster, workers, Path(tmp) / f"r{r}{name}{workers}"
                    )
                    throughput = 60.0 * len(tasks) / c["wall"]  # [runs/min]
                    key = f"{name}{workers}"
                    note(f"tp_{key}", throughput)
                    note(f"eff_{key}", throughput / (60.0 * workers / per_run))
                    note(f"sched_{key}", (c["wall"] * workers - c["busy"]) / len(tasks))
                    note(f"task_{key}", c["busy"] / len(tasks) / per_run)
                    note(f"taskcpu_{key}", c["task_cpu"] / split["cpu"])
                    for k in ("faults", "loop_cpu", "client_cpu", "trim"):
                        note(f"{k}_{key}", c[k])
                    line.append(f"{key} eff {results[f'eff_{key}'][-1]:.2f}")
                if name == "odin" and not args.skip_ceiling:  # right after the 2 workers
                    together = plain_processes(path, [sample, sample])
                    alone = plain_processes(path, [sample])
                    note("ceiling", alone["wall"] / together["wall"])
                    note("of_ceiling", results["eff_odin2"][-1] / results["ceiling"][-1])
                    line.append(f"plain 2 processes eff {results['ceiling'][-1]:.2f}")
            if not args.skip_ceiling:
                trimmed = plain_processes(path, [sample], {TRIM_VARIABLE: "65536"})
                note("trimmed", trimmed["wall"] / alone["wall"])
                note("trimmed_cpu", trimmed["cpu"] / alone["cpu"])
                note("trimmed_faults", trimmed["faults"] / alone["faults"])
                line.append(f"plain with {TRIM_VARIABLE} {results['trimmed'][-1]:.2f} x")
            line.append(f"{load()}, steal {steal_s() - steal_start:.1f} s so far")
            print(", ".join(line), flush=True)
    med = {k: statistics.median(v) for k, v in results.items()}
    split = {k: statistics.median(s[k] for s in splits) for k in splits[0]}
    loop = med["loop"]
    print(
        f"\n{len(tasks)} runs of {args.scenario}, {args.duration:g} s simulated each "
        f"(stsmc and region_stsmc); medians of {args.repeats} rounds"
    )
    print("| item | throughput | efficiency | task time / loop's | task CPU / loop's |")
    print("| --- | --- | --- | --- | --- |")
    print(f"| single-run loop in this process (baseline) | {60 / loop:.1f} runs/min "
          f"({loop:.3f} s per run) | 1.00 | 1.00 | 1.00 |")  # fmt: skip
    for name in settings:
        for w in (1, 2):
            key = f"{name}{w}"
            print(
                f"| LocalCluster, {w} worker{'s' if w > 1 else ''}, {label[name]} | "
                f"{med[f'tp_{key}']:.1f} runs/min | {med[f'eff_{key}']:.3f} | "
                f"{med[f'task_{key}']:.3f} | {med[f'taskcpu_{key}']:.3f} |"
            )
    if "ceiling" in med:
        rounds = ", ".join(f"{v:.2f}" for v in results["ceiling"])
        print(
            f"| 2 plain processes, no Dask (the ceiling on this machine) | | "
            f"{med['ceiling']:.3f} (rounds: {rounds}) | | |"
        )
    if "of_ceiling" in med:
        rounds = ", ".join(f"{v:.2f}" for v in results["of_ceiling"])
        print(
            "| 2 workers, odin-sim settings, against the ceiling of the same round | | "
            f"{med['of_ceiling']:.3f} of it (rounds: {rounds}) | | |"
        )
    if "trimmed" in med:
        rounds = ", ".join(f"{v:.2f}" for v in results["trimmed"])
        cpu_rounds = ", ".join(f"{v:.2f}" for v in results["trimmed_cpu"])
        print(
            f"| 1 plain process with {TRIM_VARIABLE}=65536, no Dask, against one without | | | "
            f"{med['trimmed']:.3f} (rounds: {rounds}) | {med['trimmed_cpu']:.3f} (rounds: "
            f"{cpu_rounds}); page faults x {med['trimmed_faults']:.1f} |"
        )
    print("\nper run: minor page faults [-], CPU of the workers' other threads [s], CPU of "
          "this process (client, scheduler, nannies) [s]")  # fmt: skip
    print("| item | page faults | worker event loops | this process |")
    print("| --- | --- | --- | --- |")
    print(f"| single-run loop in this process | {split['faults']:.0f} | | |")
    for name in settings:
        for w in (1, 2):
            key = f"{name}{w}"
            trim = f", {TRIM_VARIABLE}={med[f'trim_{key}']:.0f}" if med[f"trim_{key}"] else ""
            print(
                f"| {w} worker{'s' if w > 1 else ''}, {label[name]}{trim} | "
                f"{med[f'faults_{key}']:.0f} | {med[f'loop_cpu_{key}']:.4f} | "
                f"{med[f'client_cpu_{key}']:.4f} |"
            )
    print("\nper-run split [s] (fraction of the loop time per run), odin-sim settings")
    print("| part | time [s] | fraction |")
    print("| --- | --- | --- |")
    rows = [
        ("scheduling and transfer, 1 worker", med["sched_odin1"]),
        ("scheduling and transfer, 2 workers", med["sched_odin2"]),
        ("scenario load", split["load"]),
        ("model build", split["build"]),
        ("run (closed loop without the build)", split["run"]),
        ("metrics", split["metrics"]),
    ]
    for name, value in rows:
        print(f"| {name} | {value:.4f} | {value / loop:.3f} |")
    overhead = max(med["sched_odin2"], 0.0) + split["load"] + split["build"]
    print(
        f"\noverhead per run (scheduling + scenario load + model build): {overhead:.4f} s = "
        f"{overhead / loop:.3f} of a run (target <= 0.10); with the metrics: "
        f"{(overhead + split['metrics']) / loop:.3f}"
    )
    print(f"efficiency target >= 0.85 on 2 workers: {med['eff_odin2']:.3f}")
    print(f"end: {load()}; steal time during the benchmark {steal_s() - steal_start:.1f} s")
    return 0


if __name__ == "__main__":
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    sys.exit(main())
