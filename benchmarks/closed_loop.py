"""Cost of a simulated step, from bare ``mj_step`` to the full closed loop with its recording.

Run by hand (not a timed test), from the repository root::

    PYTHONPATH=. python benchmarks/closed_loop.py [--repeats 7] [--skip-commands]

In one process, after warming numba up (first-call time reported apart), it measures the
median over ``--repeats`` rounds of µs per simulated step and its ratio to (1) for:

1. bare ``mj_step`` on the ODIN model, no callback, called from a numba loop (the floor),
   with MuJoCo's profiling timers off as in a run (``common.mujoco_timers``); and (1') the
   same with the Python bindings' default timer, what it costs;
2. the step with the hydrodynamics (``Simulator.step``, compiled path, timers off);
3. the full closed loop (``runs.loop.closed_loop.run``: hydrodynamics, controller, allocation),
   each of the four controllers at 1 kHz, end to end (model build and set-up included);
4. the same plus ``write_run_recording`` into a temporary folder.

The rounds are interleaved (one of each item per round, each round starting one item later)
so that load from other processes on the machine spreads over all items instead of biasing
one. Then: linearity (the same run 10 s and 100 s long), the whole commands ``odin-sim
compare paper-constant`` and ``odin-sim compare paper-sine-noise`` (wall time, and the max
RSS of the command and its worker processes), ``odin-sim run`` of one controller (the peak
RSS of a process doing one run), the peak RSS of one full-length run in this process, and a
per-call profile of the compiled loop's parts. Targets are the issue's; the last column says
whether each is met.

Scenarios come from ``runs.config.scenario.load_scenario`` when it exists; otherwise from namespaces
built here (marked "fallback" in the output). Without the ``odin-sim`` command the command
rows say "not available"; when it is not installed, ``python -m runs.cli`` (the same entry
point) is timed instead. Time and memory depend on what else the machine runs: the load
average is printed at the start and the end.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import dataclasses
import gc
import importlib.util
import json
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: make the repository importable
    sys.path.insert(0, str(REPO))

import mujoco  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from odin_sim.common.mujoco_c import addresses, mj_step  # noqa: E402
from odin_sim.common.mujoco_timers import timers_off  # noqa: E402
from odin_sim.control.interface import OUT_SIZE, TICK_SIZE  # noqa: E402
from odin_sim.control.registry import PAPER_CONTROLLERS, load_controller  # noqa: E402
from odin_sim.hydro.allocation import allocate  # noqa: E402
from odin_sim.hydro.forces import hydro_generalized_force  # noqa: E402
from odin_sim.hydro.sensing.stage import empty_noise  # noqa: E402
from odin_sim.runs.loop.closed_loop import (  # noqa: E402
    VELOCITY_WATER,
    ControllerSlot,
    IdealSensing,
    control_stage,
    make_simulator,
    measure_exact,
    prepare,
    reference,
    run,
    true_state,
)
from odin_sim.runs.outputs.recording import RecordingInfo, write_run_recording  # noqa: E402

# Targets of the issue.
RATIO_REGION_STSMC = 6.0  # (3) region STSMC: at most 6 × (1)
RATIO_ANY_CONTROLLER = 8.0  # (3) every controller: at most 8 × (1)
LINEARITY_RATIO = 11.0  # 10 × the simulated time costs at most 11 × the wall time
COMPARE_WALL_S = 20.0  # both paper comparisons (eight runs), recordings included
PEAK_MB = 500.0  # per run

PAPER_SCENARIOS = ("paper-constant", "paper-sine-noise")
STEP_COST_DURATION_S = 20.0  # simulated time of each closed-loop sample
LINEARITY_DURATIONS_S = (10.0, 100.0)
FULL_RUN_CONTROLLER = "region_stsmc"


# --------------------------------------------------------------------------- scenarios


def load(name: str) -> tuple[object, str]:
    """(scenario, where it came from): the shipped scenario file ``name``."""
    from odin_sim.runs.config.scenario import load_scenario

    return load_scenario(name), "runs.config.scenario.load_scenario"


def with_duration(scenario: object, duration_s: float) -> object:
    """A copy of the scenario (a frozen dataclass) lasting ``duration_s`` [s]."""
    return dataclasses.replace(scenario, duration_s=duration_s)


def steps_of(scenario: object) -> int:
    """Physics steps of a run of ``scenario``."""
    return round(scenario.duration_s / scenario.timestep_s)


def recording_info(scenario_name: str, controller: str, result: object, scenario: object):
    vehicle = result.vehicle
    region = load_controller(controller).tracks_region
    return RecordingInfo(
        scenario=scenario_name,
        controller=controller,
        gains=dataclasses.asdict(result.gains),
        seed=0,
        version="benchmark",
        thruster_positions_body=vehicle.thruster_positions,
        thruster_directions_body=vehicle.thruster_directions,
        region_shape="sphere" if region else "none",
        region_size_m=float(scenario.region.bounding_radius_m) if region else float("nan"),
    )


def run_and_record(scenario_name: str, scenario: object, controller: str, folder: Path):
    """One run and its recording; (wall time of both [s], run wall time [s])."""
    start = time.perf_counter()
    result = run(scenario, controller)
    info = recording_info(scenario_name, controller, result, scenario)
    write_run_recording(folder / f"{scenario_name}-{controller}.rrd", result.signals, info)
    return time.perf_counter() - start, result.wall_time_s


# --------------------------------------------------------------------------- memory


def trim_heap() -> None:
    """Give the C heap's free memory back to the system (glibc), so that a peak measured next
    is the run's, not the free memory the benchmark's earlier runs left in the heap."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass


def reset_peak_rss() -> bool:
    """Reset this process's VmHWM (peak RSS) to its current RSS (Linux >= 4.0)."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def peak_rss_mb() -> float:
    """VmHWM of this process [MB] (ru_maxrss if /proc is not there)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# --------------------------------------------------------------------------- kernels timed


@njit
def bare_steps(model_address: int, data_address: int, n: int) -> None:
    """(1): ``n`` calls of MuJoCo's C ``mj_step``, nothing else."""
    for _ in range(n):
        mj_step(model_address, data_address)


@njit
def time_measure(n, qpos, qvel, current_velocity, sensing):
    """Stages 1-2: the true state and the (water-relative) exact measurement into the tick
    record; ``current_velocity`` (1, 3) [m/s]."""
    R, truth, tick = np.empty((3, 3)), np.empty(12), np.empty(TICK_SIZE)
    total = 0.0
    for _ in range(n):
        true_state(qpos, qvel, R, truth)
        measure_exact(truth, R, current_velocity, 0, sensing, tick)
        total += tick[8]
    return total


@njit
def time_controller(n, kernel, controller, schedule, row, tick):
    """Stages 3-4: the reference and the controller's kernel, through its function pointer."""
    out = np.zeros(OUT_SIZE)
    total = 0.0
    for _ in range(n):
        reference(schedule, row, tick)
        control_stage(kernel, controller, tick, out)
        total += out[0]
    return total


@njit
def time_allocate(n, tau, pinv, max_thrust):
    u = np.empty(8)
    total = 0.0
    for _ in range(n):
        total += allocate(tau, pinv, max_thrust, u)
    return total


@njit
def time_hydro(n, qpos, qvel, current_velocity, current_acceleration, coefficients):
    force = np.empty(6)
    total = 0.0
    for _ in range(n):
        hydro_generalized_force(
            qpos, qvel, current_velocity, current_acceleration, coefficients, force
        )
        total += force[0]
    return total


# --------------------------------------------------------------------------- reporting


def median_seconds(fn: Callable[[], float], repeats: int) -> float:
    return statistics.median(fn() for _ in range(repeats))


def timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def print_machine() -> None:
    cores = os.cpu_count()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores
    print(f"machine: {cpu_model()}, {cores} cores ({usable} usable), {platform.platform()}")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__},"
        f" mujoco {mujoco.__version__}; load average {os.getloadavg()[0]:.2f}"
    )


class Table:
    """Rows of item, value, ratio to (1), target, met."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, str, str, str, str]] = []

    def add(self, item, value, ratio="", target="", met=None) -> None:
        verdict = "" if met is None else ("yes" if met else "NO")
        self.rows.append((item, value, ratio, target, verdict))

    def print(self) -> None:
        header = ("item", "µs/step median (min) | value", "× (1)", "target", "met")
        widths = [max(len(r[i]) for r in [header, *self.rows]) for i in range(5)]
        line = "  ".join(f"{{:{'<' if i == 0 else '>'}{w}}}" for i, w in enumerate(widths))
        print(line.format(*header))
        print("  ".join("-" * w for w in widths))
        for row in self.rows:
            print(line.format(*row))


# --------------------------------------------------------------------------- benchmark


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--repeats", type=int, default=7, help="rounds for step costs (>= 5)")
    parser.add_argument("--skip-commands", action="store_true", help="no odin-sim compare rows")
    args = parser.parse_args()
    started = time.perf_counter()
    print_machine()
    folder = Path(tempfile.mkdtemp(prefix="odin-bench-"))
    try:
        return benchmark(args, started, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def benchmark(args: argparse.Namespace, started: float, folder: Path) -> int:
    """Everything of ``main``, writing into ``folder``."""

    base, source = load("paper-constant")
    print(f"scenario paper-constant: {source}")
    short = with_duration(base, STEP_COST_DURATION_S)
    n_steps = steps_of(short)
    print(
        f"step costs: {n_steps} steps ({STEP_COST_DURATION_S:g} s simulated) per sample, "
        f"median of {args.repeats} interleaved rounds"
    )

    # -- warm-up: numba compiles or loads its cache on the first call ---------------------
    bare = make_simulator(short)
    hydro = make_simulator(short)
    model_address, data_address = addresses(bare.model, bare.data)
    first_call = {
        "bare mj_step loop (compile)": timed(lambda: bare_steps(model_address, data_address, 1)),
        "Simulator.step": timed(lambda: hydro.step(1)),
    }
    for controller in PAPER_CONTROLLERS:
        first_call[f"run {controller} 20 s"] = timed(lambda c=controller: run(short, c))
    first_call["write_run_recording"] = timed(
        lambda: run_and_record("paper-constant", short, FULL_RUN_CONTROLLER, folder)
    )
    print(
        "first calls (numba compile or cache load, not counted): "
        + ", ".join(f"{k} {v:.2f} s" for k, v in first_call.items())
    )
    hydro.step(n_steps)  # realizes the current for the whole sample once

    # -- (1)-(4), interleaved rounds ------------------------------------------------------
    # (1) and (2) with MuJoCo's profiling timers off, as a run steps (common.mujoco_timers);
    # (1') with the bindings' default timer, what they cost.
    def sample_bare(timers: bool = False) -> float:
        bare.reset(np.asarray(short.initial_eta, dtype=float))
        with contextlib.nullcontext() if timers else timers_off():
            return timed(lambda: bare_steps(model_address, data_address, n_steps))

    def sample_hydro() -> float:
        hydro.reset(np.asarray(short.initial_eta, dtype=float))
        with timers_off():
            return timed(lambda: hydro.step(n_steps))

    items: dict[str, Callable[[], float]] = {
        "bare": sample_bare,
        "bare+timers": lambda: sample_bare(timers=True),
        "hydro": sample_hydro,
    }
    for controller in PAPER_CONTROLLERS:
        items[controller] = lambda c=controller: timed(lambda: run(short, c))
    for controller in PAPER_CONTROLLERS:
        items[f"{controller}+rec"] = lambda c=controller: run_and_record(
            "paper-constant", short, c, folder
        )[0]
    samples: dict[str, list[float]] = {k: [] for k in items}
    keys = list(items)
    for round_ in range(max(5, args.repeats)):
        # Each round starts one item later, so that no item always follows the same one (a
        # recording's leftover work, say); garbage is collected outside the timed sections.
        for key in keys[round_ % len(keys) :] + keys[: round_ % len(keys)]:
            gc.collect()
            samples[key].append(items[key]())
    us = {k: statistics.median(v) / n_steps * 1e6 for k, v in samples.items()}

    def cost(key: str) -> str:  # the median, and the least disturbed sample beside it
        return f"{us[key]:.2f} (min {min(samples[key]) / n_steps * 1e6:.2f})"

    setup_ms = 1e3 * median_seconds(
        lambda: timed(lambda: prepare(short, FULL_RUN_CONTROLLER, make_simulator(short))), 5
    )

    table = Table()
    floor = us["bare"]
    table.add("(1) bare mj_step, numba loop (floor)", cost("bare"), "1.00")
    table.add(
        "(1') the same, MuJoCo's profiling timers on",
        cost("bare+timers"),
        f"{us['bare+timers'] / floor:.2f}",
    )
    table.add("(2) mj_step + hydrodynamics", cost("hydro"), f"{us['hydro'] / floor:.2f}")
    for controller in PAPER_CONTROLLERS:
        limit = RATIO_REGION_STSMC if controller == "region_stsmc" else RATIO_ANY_CONTROLLER
        ratio = us[controller] / floor
        table.add(
            f"(3) closed loop {controller} 1 kHz",
            cost(controller),
            f"{ratio:.2f}",
            f"<= {limit:g} x",
            ratio <= limit,
        )
    for controller in PAPER_CONTROLLERS:
        key = f"{controller}+rec"
        table.add(f"(4) closed loop + recording {controller}", cost(key), f"{us[key] / floor:.2f}")
    table.add("    set-up per run (model + prepare)", f"{setup_ms:.1f} ms")

    # -- linearity --------------------------------------------------------------------------
    short_run, long_run = (with_duration(base, d) for d in LINEARITY_DURATIONS_S)
    walls = {d: [] for d in LINEARITY_DURATIONS_S}
    for _ in range(5):
        for duration, scenario in zip(LINEARITY_DURATIONS_S, (short_run, long_run), strict=True):
            walls[duration].append(timed(lambda s=scenario: run(s, FULL_RUN_CONTROLLER)))
    t_short, t_long = (statistics.median(walls[d]) for d in LINEARITY_DURATIONS_S)
    table.add(
        f"linearity {FULL_RUN_CONTROLLER}: 100 s / 10 s wall",
        f"{t_long:.2f} s / {t_short:.3f} s",
        f"{t_long / t_short:.2f}",
        f"<= {LINEARITY_RATIO:g}",
        t_long / t_short <= LINEARITY_RATIO,
    )

    # -- one full run in this process -------------------------------------------------------
    trim_heap()
    reset_ok = reset_peak_rss()
    before = peak_rss_mb()
    wall, run_wall = run_and_record("paper-constant", base, FULL_RUN_CONTROLLER, folder)
    peak = peak_rss_mb()
    full_steps = steps_of(base)
    table.add(
        f"one {base.duration_s:g} s run {FULL_RUN_CONTROLLER} + recording",
        f"{wall:.2f} s",
        f"{run_wall / full_steps * 1e6 / floor:.2f}",
    )
    what = "peak RSS of this process in it" if reset_ok else "peak RSS of this process"
    table.add(
        f"    {what}",
        f"{peak:.0f} MB (+{peak - before:.0f})",
        "",
        f"< {PEAK_MB:g} MB",
        peak < PEAK_MB,
    )

    # -- whole commands ---------------------------------------------------------------------
    if not args.skip_commands:
        commands(table, folder, floor)

    agreement(table, base)
    table.print()
    print()
    profile(short)
    print(
        f"\nbenchmark wall time {time.perf_counter() - started:.0f} s; "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    return 0


def cli_command() -> tuple[list[str], str] | None:
    """The ``odin-sim`` command: the console script beside the interpreter, else the module."""
    script = Path(sys.executable).parent / "odin-sim"
    if script.exists():
        return [str(script)], "odin-sim"
    if importlib.util.find_spec("odin_sim.runs.cli") is not None:  # not installed: same entry point
        return [sys.executable, "-m", "odin_sim.runs.cli"], "python -m odin_sim.runs.cli"
    return None


def commands(table: Table, folder: Path, floor: float) -> None:
    """``odin-sim compare`` for both paper scenarios: wall time and max RSS."""
    command = cli_command()
    if command is None:
        for name in PAPER_SCENARIOS:
            table.add(f"odin-sim compare {name}", "not available")
        return
    argv0, label = command
    # A small parent runs the command: its RUSAGE_CHILDREN max RSS is that of the largest of
    # the command's process and the worker processes it waited for, nothing of this script.
    probe = (
        "import json, resource, subprocess, sys, time\n"
        "t = time.perf_counter()\n"
        "p = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "print(json.dumps({'rc': p.returncode, 'wall': time.perf_counter() - t,\n"
        "  'rss_kb': resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,\n"
        "  'err': p.stderr.strip().splitlines()[-1:]}))\n"
    )

    def measured(args: list[str]) -> dict:
        argv = [sys.executable, "-c", probe, *argv0, *args, "--quiet"]
        return json.loads(subprocess.run(argv, capture_output=True, text=True).stdout)

    def failed(item: str, report: dict) -> None:
        detail = " ".join(report["err"])[:60]
        table.add(item, f"failed rc={report['rc']}", target=detail, met=False)

    def rss_row(item: str, report: dict) -> None:
        mb = report["rss_kb"] / 1024
        table.add(item, f"{mb:.0f} MB", "", f"< {PEAK_MB:g} MB", mb < PEAK_MB)

    total, ok = 0.0, True
    for name in PAPER_SCENARIOS:
        scenario, _ = load(name)
        steps = len(PAPER_CONTROLLERS) * steps_of(scenario)
        report = measured(["compare", name, "--out", str(folder / f"compare-{name}")])
        item = f"{label} compare {name}"
        if report["rc"] != 0:
            ok = False
            failed(item, report)
            continue
        total += report["wall"]
        ratio = report["wall"] / steps * 1e6 / floor
        table.add(item, f"{report['wall']:.1f} s", f"{ratio:.2f}")
        rss_row("    max RSS, command or a worker", report)
    if ok:
        met = total < COMPARE_WALL_S
        table.add("both comparisons (8 runs)", f"{total:.1f} s", "", f"< {COMPARE_WALL_S:g} s", met)

    # One run as a whole command: its process's peak is the peak of one run, nothing else.
    name = PAPER_SCENARIOS[-1]
    args = ["run", name, "--controller", FULL_RUN_CONTROLLER, "--out", str(folder / "run")]
    report = measured(args)
    item = f"{label} run {name} --controller {FULL_RUN_CONTROLLER}"
    if report["rc"] != 0:
        failed(item, report)
        return
    table.add(item, f"{report['wall']:.1f} s")
    rss_row("    max RSS of the command", report)


AGREEMENT_DURATION_S = 5.0  # simulated time of the compiled-vs-interpreted comparison
AGREEMENT_TOLERANCE = 1e-9  # [m, rad, N]


def agreement(table: Table, scenario: object) -> None:
    """The compiled loop against the interpreted stages on the callback simulator."""
    short = with_duration(scenario, AGREEMENT_DURATION_S)
    for controller in PAPER_CONTROLLERS:
        fast = run(short, controller).signals
        slow = run(short, controller, compiled=False).signals
        worst = max(
            float(np.max(np.abs(getattr(fast, name) - getattr(slow, name))))
            for name in ("eta", "nu", "wrench_command", "thrust")
        )
        table.add(
            f"compiled vs interpreted {controller}, {AGREEMENT_DURATION_S:g} s",
            f"max |diff| {worst:.1e}",
            "",
            f"<= {AGREEMENT_TOLERANCE:g}",
            worst <= AGREEMENT_TOLERANCE,
        )


def profile(scenario: object) -> None:
    """ns per call of the compiled loop's parts, at a state taken from a run."""
    n = 200_000
    simulator = make_simulator(scenario)
    result = run(scenario, FULL_RUN_CONTROLLER)
    k = result.signals.n_samples // 2  # mid-run state: moving, thrusters working
    eta, nu = result.signals.eta[k].copy(), result.signals.nu[k].copy()
    data = simulator.data
    data.qvel[:3] = nu[:3]
    data.qvel[3:] = nu[3:]
    current = np.array([0.05, 0.05, 0.05])
    zero = np.zeros(3)
    water_sensing = IdealSensing(np.array([VELOCITY_WATER, 0.0]), np.zeros(0), empty_noise())
    parts: dict[str, Callable[[], object]] = {
        "measure": lambda: time_measure(
            n, data.qpos, data.qvel, current.reshape(1, 3), water_sensing
        ),
        "hydro force": lambda: time_hydro(
            n, data.qpos, data.qvel, current, zero, simulator.coefficients
        ),
        "allocate": lambda: time_allocate(
            n,
            result.signals.wrench_command[k].copy(),
            simulator.allocation,
            simulator.vehicle.max_thrust,
        ),
    }
    for controller in PAPER_CONTROLLERS:
        prepared = prepare(scenario, controller, simulator)
        sched, _ = prepared.inputs(0, k + 1)  # ticks 0 … k (one chunk)
        tick = np.concatenate(
            [[sched.time_s[k], sched.dt_control], eta, nu, sched.p_d[k], sched.v_d[k],
             sched.a_d[k]]
        )  # fmt: skip

        def call(p=prepared, tick=tick, sched=sched):
            slot = ControllerSlot(p.slot.parameters, np.zeros_like(p.slot.state))
            return time_controller(n, p.controller.kernel, slot, sched, k, tick)

        parts[f"controller {controller}"] = call
    for fn in parts.values():
        fn()  # compile
    costs = {k: 1e9 * median_seconds(lambda f=fn: timed(f), 5) / n for k, fn in parts.items()}
    print(
        "profile, ns per call (compiled, median of 5 × 200 000 calls): "
        + ", ".join(f"{k} {v:.0f}" for k, v in costs.items())
    )


if __name__ == "__main__":
    sys.exit(main())
