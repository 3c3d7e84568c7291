"""What a new user waits for: the first (cold) and later (warm) ``odin-sim`` commands.

Run by hand (not a timed test), from the repository root, optionally against another install
(the ``odin-sim`` executable of another virtual environment, e.g. of an older commit)::

    python benchmarks/first_run.py [--against OTHER/bin/odin-sim] [--repeats 3] [--ab 8] [--json F]

``--json PATH`` also writes the figures as data (:func:`figures`); README's expected times
beside the main job and the Performance page's table are rendered from
``docs/results/benchmarks/first_run.json`` (``tools/benchmark_report.py``, ``tools/pages.py``).

1. **Cold and warm**, for ``odin-sim run station-keeping -c region_stsmc``, ``odin-sim
   compare paper-constant`` and README's main job (the one command where the executable's
   ``compare`` takes several scenarios, else the two): each cold command in a fresh, empty
   ``NUMBA_CACHE_DIR`` (every kernel compiled), each warm one right after it in the same
   folder. Medians over ``--cold-repeats`` rounds (least and most in brackets).
2. **The main job, warm**, in both forms: README's two commands ``odin-sim compare
   paper-constant --figures`` and ``odin-sim compare paper-sine-noise --figures`` one after the
   other (their sum), and the one command ``odin-sim compare paper-constant paper-sine-noise
   --figures`` (one start-up, one pool: the same files), for an executable whose ``compare``
   takes several scenarios.
3. **The breakdown** of a warm compare's fixed costs: ``odin-sim --version`` (Python and the
   CLI's imports), ``odin-sim list``, one 270 s ``run`` of region STSMC, ``compare`` without and
   with ``--figures``; each with its CPU time (user + system of the command and its
   processes), which other jobs on the machine disturb less than the wall time.

4. **The fixed costs per process**, each a new Python of the executable's environment: the
   interpreter alone, the CLI's imports, a worker's (the simulation's modules and numba's
   compiler state), Rerun's (the recordings) and matplotlib's (the figures); CPU time.
5. **The physics floor** of the main job, measured in the same rounds: the bare
   ``mujoco.mj_step`` of the ODIN model (no hydrodynamics, no controller, MuJoCo's sensors off
   as in a run: less than a run can cost) in µs per step, times the main job's physics steps
   (its runs × duration_s / timestep_s, read from the scenarios), divided by the CPUs. The
   main job's ratio to it says how far above the physics its fixed costs are, whatever the
   machine's speed that day.

Every command writes into a temporary folder; rounds alternate which executable goes first.
CPU time counts every process a command starts, also those it does not wait for (a fork
server's workers, which the server reaps, and the server, which ends after the command): this
script makes itself the subreaper of its descendants (Linux ``PR_SET_CHILD_SUBREAPER``) and
reaps them all before it reads its children's CPU time. The wall time is the command's own,
until it exits (what a user waits for). The main job's wall time is its two commands run one
after the other as README's line runs them (the second starts as the first exits).
The machine's load (``os.getloadavg``) is printed before and after.

``--ab PAIRS`` then runs README's main job as one command ``PAIRS`` times for each install,
back to back in pairs (alternating which goes first), and gives each pair's wall-time ratio:
two runs a few seconds apart, which the machine's changes of speed disturb less than the
rounds' medians above.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(sys.executable).parent / "odin-sim"
RUN = ["run", "station-keeping", "-c", "region_stsmc", "-q"]
COMPARE = ["compare", "paper-constant", "-q"]
MAIN_JOB = (["compare", "paper-constant", "--figures", "-q"],
            ["compare", "paper-sine-noise", "--figures", "-q"])  # fmt: skip
MAIN_JOB_ONE = (["compare", "paper-constant", "paper-sine-noise", "--figures", "-q"],)
"""The main job as one command (each scenario's files in ``--out``/<scenario>)."""
BREAKDOWN = {
    "--version (start-up, imports)": ["--version"],
    "list": ["list"],
    "run region_stsmc, 270 s": ["run", "paper-constant", "-c", "region_stsmc", "-q"],
    "compare, no figures": ["compare", "paper-constant", "-q"],
    "compare --figures": ["compare", "paper-constant", "--figures", "-q"],
}


FIXED_COSTS = {
    "Python alone": "pass",
    "the CLI's imports": "import odin_sim.runs.cli",
    "a worker's imports and numba's compiler": "import odin_sim.runs.cli, "
    "odin_sim.runs.loop.closed_loop, odin_sim.runs.metrics.stream; "
    "from numba.core.registry import cpu_target; cpu_target.target_context.refresh()",
    "Rerun (recordings)": "import rerun",
    "matplotlib (figures)": "import matplotlib.figure, mpl_toolkits.mplot3d, "
    "matplotlib.backends.backend_agg",
}
"""The fixed costs of a process, as ``python -c`` programs (each after a warm command)."""
FLOOR_PROGRAM = """
import statistics, sys, time
import mujoco
from odin_sim.control.registry import PAPER_CONTROLLERS
from odin_sim.hydro.model import build_model
from odin_sim.runs.config.scenario import load_scenario
model = build_model().model
model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR  # as a run steps it
data = mujoco.MjData(model)
per_step = []
for _ in range(7):
    mujoco.mj_resetData(model, data)
    data.ctrl[:] = [4.0, -3.0, 2.0, 5.0, 1.0, -2.0, 3.0, 0.5]
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=20_000)
    per_step.append((time.perf_counter() - start) / 20_000)
scenarios = [load_scenario(name) for name in sys.argv[1:]]
steps = sum(len(PAPER_CONTROLLERS) * round(s.duration_s / s.timestep_s) for s in scenarios)
print(statistics.median(per_step), steps, len(scenarios) * len(PAPER_CONTROLLERS))
"""
"""Prints the bare ``mj_step``'s median time per step [s] (7 × 20 000 steps of the ODIN model,
MuJoCo's sensors off as in a run, moderate thrusts), the physics steps of the main job's runs
(its scenarios, given as arguments, each run by the paper's four controllers) and the number
of runs."""
PR_SET_CHILD_SUBREAPER = 36


def become_subreaper() -> bool:
    """Make this process the reaper of its orphaned descendants (Linux; False elsewhere)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def reap_descendants() -> None:
    """Wait for every descendant still running (their CPU time then counts as our children's)."""
    while True:
        try:
            os.waitpid(-1, 0)
        except ChildProcessError:
            return


def cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(
    executable: Path, commands: list[list[str]], cache: Path, work: Path
) -> tuple[float, float]:
    """(wall [s], CPU [s] of the commands and every process they started) of ``executable``
    running ``commands`` one after the other."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    before = cpu_of_children()
    start = time.perf_counter()
    for argv in commands:
        out = ["--out", str(work / "out")] if argv[0] in ("run", "compare") else []
        if argv[0] == "-c":  # a Python program in the executable's environment
            command = [str(executable.parent / "python"), *argv]
        else:
            command = [str(executable), *argv, *out]
        done = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True,
                              check=False)  # fmt: skip
        if done.returncode != 0:
            sys.exit(f"{' '.join(command)} failed:\n{done.stderr[-2000:]}")
    wall = time.perf_counter() - start
    reap_descendants()
    return wall, cpu_of_children() - before


def takes_several_scenarios(executable: Path) -> bool:
    """Whether ``executable``'s ``compare`` takes several scenarios (its ``--help``)."""
    done = subprocess.run([str(executable), "compare", "--help"], capture_output=True, text=True,
                          check=False)  # fmt: skip
    return "SCENARIO [SCENARIO ...]" in done.stdout


def physics_floor(executable: Path, work: Path) -> tuple[float, int, int]:
    """(bare mj_step [s per step], physics steps, runs) of the main job, measured with
    ``executable``'s Python (:data:`FLOOR_PROGRAM`)."""
    scenarios = [argv[1] for argv in MAIN_JOB]
    done = subprocess.run([str(executable.parent / "python"), "-c", FLOOR_PROGRAM, *scenarios],
                          cwd=work, capture_output=True, text=True, check=False)  # fmt: skip
    if done.returncode != 0:
        sys.exit(f"the physics floor's program failed:\n{done.stderr[-2000:]}")
    per_step, steps, runs = done.stdout.split()
    return float(per_step), int(steps), int(runs)


def _spread(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _summary(samples: list[tuple[float, float]]) -> dict[str, dict[str, float]]:
    """The median and range of (wall [s], CPU [s]) samples."""
    return {"wall_s": _spread([w for w, _ in samples]), "cpu_s": _spread([c for _, c in samples])}


def figures(
    executables: dict[str, Path],
    tables: dict[str, dict[tuple[str, str], list[tuple[float, float]]]],
    main_forms: dict[str, dict[str, list[tuple[float, float]]]],
    floor: dict[str, list[tuple[float, int, int]]],
) -> dict:
    """The run's figures as data (what ``--json`` writes, ``tools/benchmark_report.py`` renders).

    Parameters
    ----------
    executables : dict[str, Path]
        ``this`` and, with ``--against``, ``other``.
    tables : dict
        Table name -> (executable, item) -> (wall [s], CPU [s]) samples.
    main_forms : dict
        The main job's form -> executable -> (wall [s], CPU [s]) samples.
    floor : dict
        Executable -> (bare mj_step [s/step], physics steps, runs) samples.

    Returns
    -------
    dict
        Per executable: each table's items, the main job's forms (median, least, most wall and
        CPU time [s]) and the physics floor (bare ``mj_step`` [µs/step], steps, runs, floor
        wall and CPU time [s] on the CPUs).
    """
    cpus = os.cpu_count() or 1
    data: dict = {"benchmark": "benchmarks/first_run.py", "cpus": cpus,
                  "executables": {n: str(e) for n, e in executables.items()}}  # fmt: skip
    for name in executables:
        item: dict = {t: {part: _summary(v) for (n, part), v in rows.items() if n == name}
                      for t, rows in tables.items()}  # fmt: skip
        item["main_job"] = {f: _summary(v[name]) for f, v in main_forms.items() if name in v}
        per_step = statistics.median(p for p, _, _ in floor[name])
        steps, runs = floor[name][0][1], floor[name][0][2]
        cpu_floor = per_step * steps
        item["floor"] = {"mj_step_us": per_step * 1e6, "steps": steps, "runs": runs,
                         "cpu_s": cpu_floor, "wall_s": cpu_floor / min(cpus, runs)}  # fmt: skip
        data[name] = item
    return data


def _cell(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def _ratio(new: list[float], old: list[float] | None) -> str:
    return f"{statistics.median(new) / statistics.median(old):.2f}" if old else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="another install's odin-sim executable")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--json", type=Path, default=None, help="also write the figures here (JSON)"
    )
    parser.add_argument(
        "--ab",
        type=int,
        default=0,
        metavar="PAIRS",
        help="then PAIRS back-to-back pairs of the main job as one command, this and other "
        "(alternating which goes first), and each pair's wall-time ratio",
    )
    parser.add_argument(
        "--cold-repeats",
        type=int,
        help="rounds with the cold commands "
        "(default: all; each compiles every kernel, minutes on a busy machine)",
    )
    args = parser.parse_args()
    cold_rounds = args.repeats if args.cold_repeats is None else args.cold_repeats
    executables = {"this": HERE} | ({"other": args.against} if args.against else {})
    subreaper = become_subreaper()
    load = os.getloadavg()
    started = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"load before: {load}; {os.cpu_count()} CPUs; executables: "
          + ", ".join(f"{k} = {v}" for k, v in executables.items())
          + ("" if subreaper else "; NOT a subreaper: CPU misses unreaped processes"),
          flush=True)  # fmt: skip
    cold: dict[tuple[str, str], list[tuple[float, float]]] = {}
    warm: dict[tuple[str, str], list[tuple[float, float]]] = {}
    main_job: dict[str, list[tuple[float, float]]] = {}
    main_one: dict[str, list[tuple[float, float]]] = {}
    several = {name: takes_several_scenarios(e) for name, e in executables.items()}
    parts: dict[tuple[str, str], list[tuple[float, float]]] = {}
    fixed: dict[tuple[str, str], list[tuple[float, float]]] = {}
    floor: dict[str, list[tuple[float, int, int]]] = {}
    with tempfile.TemporaryDirectory(prefix="odin-first-run-") as scratch:
        root = Path(scratch)
        for round_ in range(args.repeats):
            names = list(executables) if round_ % 2 == 0 else list(executables)[::-1]
            for name in names:
                executable = executables[name]
                main_form = list(MAIN_JOB_ONE if several[name] else MAIN_JOB)
                cold_commands = (
                    (("run", [RUN]), ("compare", [COMPARE]), ("main job", main_form))
                    if round_ < cold_rounds
                    else ()
                )
                for label, argvs in cold_commands:  # later rounds: round 1's warm cache serves
                    cache = root / f"cache-{name}-{label.replace(' ', '-')}-{round_}"
                    work = root / f"work-{name}"
                    work.mkdir(exist_ok=True)
                    cold.setdefault((name, label), []).append(timed(executable, argvs, cache, work))
                    warm.setdefault((name, label), []).append(timed(executable, argvs, cache, work))
                    first, later = cold[name, label][-1], warm[name, label][-1]
                    print(f"round {round_ + 1}, {name}, {label}: wall, CPU cold {first} s, "
                          f"warm {later} s", flush=True)  # fmt: skip
                    if label == "compare":  # a warm cache for what follows
                        shutil.rmtree(root / f"warm-{name}", ignore_errors=True)
                        cache.rename(root / f"warm-{name}")
                    else:
                        shutil.rmtree(cache)
                cache, work = root / f"warm-{name}", root / f"work-{name}"
                timed(executable, [MAIN_JOB[1]], cache, work)  # paper-sine-noise's kernels too
                main_job.setdefault(name, []).append(timed(executable, list(MAIN_JOB), cache, work))
                if several[name]:
                    main_one.setdefault(name, []).append(
                        timed(executable, list(MAIN_JOB_ONE), cache, work)
                    )
                for part, argv in BREAKDOWN.items():
                    parts.setdefault((name, part), []).append(
                        timed(executable, [argv], cache, work)
                    )
                    print(f"round {round_ + 1}, {name}, {part}: wall, CPU "
                          f"{parts[name, part][-1]} s", flush=True)  # fmt: skip
                for part, program in FIXED_COSTS.items():
                    fixed.setdefault((name, part), []).append(
                        timed(executable, [["-c", program]], cache, work)
                    )
                    print(f"round {round_ + 1}, {name}, {part}: wall, CPU "
                          f"{fixed[name, part][-1]} s", flush=True)  # fmt: skip
                floor.setdefault(name, []).append(physics_floor(executable, work))
                wall, cpu = main_job[name][-1]
                one = (f"; as one command {main_one[name][-1][0]:.2f} s "
                       f"(CPU {main_one[name][-1][1]:.2f} s)" if several[name] else "")  # fmt: skip
                print(f"round {round_ + 1}, {name}: main job {wall:.2f} s (CPU {cpu:.2f} s)"
                      f"{one}", flush=True)  # fmt: skip
        pairs = ab_pairs(executables, args.ab, root) if args.ab and several.get("other") else []
    load_after = os.getloadavg()
    print(f"\nload after: {load_after}")
    _table("command", "cold", {(n, label): cold[n, label] for n, label in cold}, executables)
    _table("command", "warm", {(n, label): warm[n, label] for n, label in warm}, executables)
    _table("main job: both README compares with --figures, warm", "",
           {(n, "main job"): v for n, v in main_job.items()}, executables)  # fmt: skip
    _table("main job as one command: compare paper-constant paper-sine-noise --figures, warm",
           "", {(n, "one command"): v for n, v in main_one.items()},
           {n: e for n, e in executables.items() if n in main_one})  # fmt: skip
    _table("breakdown, warm", "", parts, executables)
    _table("fixed cost of a process", "", fixed, executables)
    _floor_lines(floor, {"two commands": main_job, "one command": main_one})
    for name in main_one:
        for other in main_job:
            wall = statistics.median(w for w, _ in main_one[name])
            cpu = statistics.median(c for _, c in main_one[name])
            print(f"main job as one command ({name}) / as two commands ({other}): wall "
                  f"{wall / statistics.median(w for w, _ in main_job[other]):.2f}, CPU "
                  f"{cpu / statistics.median(c for _, c in main_job[other]):.2f}")  # fmt: skip
    if args.json is not None:
        data = figures(
            executables, {"cold": cold, "warm": warm, "breakdown": parts, "fixed": fixed},
            {"two commands": main_job, "one command": main_one}, floor,
        )  # fmt: skip
        data.update(repeats=args.repeats, cold_repeats=cold_rounds, load_before=list(load),
                    load_after=list(load_after), date_utc=started)  # fmt: skip
        if pairs:
            data["ab"] = _ab_summary(pairs)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")


def ab_pairs(executables: dict[str, Path], count: int, root: Path) -> list[tuple[float, float]]:
    """``count`` pairs of README's main job as one command, ``this`` and ``other`` back to back
    (alternating which goes first), warm: [(this wall [s], other wall [s])]. Each pair's ratio
    compares two runs a few seconds apart, which the machine's changes of speed disturb less
    than the medians of the rounds above, a minute apart."""
    pairs = []
    for index in range(count):
        order = ["this", "other"] if index % 2 == 0 else ["other", "this"]
        walls = {}
        for name in order:
            cache, work = root / f"warm-{name}", root / f"work-{name}"
            walls[name] = timed(executables[name], list(MAIN_JOB_ONE), cache, work)[0]
        pairs.append((walls["this"], walls["other"]))
        print(f"pair {index + 1}: this {walls['this']:.2f} s, other {walls['other']:.2f} s, "
              f"ratio {walls['this'] / walls['other']:.3f}", flush=True)  # fmt: skip
    summary = _ab_summary(pairs)
    print(f"pairs: ratio this / other {summary['ratio']['median']:.3f} "
          f"({summary['ratio']['min']:.3f}-{summary['ratio']['max']:.3f}), this faster in "
          f"{summary['this_faster']} of {len(pairs)}")  # fmt: skip
    return pairs


def _ab_summary(pairs: list[tuple[float, float]]) -> dict:
    """The pairs' walls [s] and ratios [-], their medians and ranges."""
    ratios = [this / other for this, other in pairs]
    return {
        "this_wall_s": _spread([p[0] for p in pairs]),
        "other_wall_s": _spread([p[1] for p in pairs]),
        "ratio": _spread(ratios),
        "this_faster": sum(r < 1.0 for r in ratios),
        "pairs": [list(p) for p in pairs],
    }


def _floor_lines(
    floor: dict[str, list[tuple[float, int, int]]],
    forms: dict[str, dict[str, list[tuple[float, float]]]],
) -> None:
    """The physics floor of the main job per executable, and the ratio of each form of the main
    job (``forms``: form -> executable -> (wall, CPU) samples) to it."""
    cpus = os.cpu_count() or 1
    print(f"\n| physics floor of the main job ({cpus} CPUs) | bare mj_step [µs/step] | steps "
          "| floor, wall [s] | floor, CPU [s] | main job / floor, wall | CPU |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, samples in floor.items():
        per_step = statistics.median(p for p, _, _ in samples)
        steps, runs = samples[0][1], samples[0][2]
        cpu_floor = per_step * steps
        wall_floor = cpu_floor / min(cpus, runs)
        for form, main_job in forms.items():
            if name not in main_job:
                continue
            wall = statistics.median(w for w, _ in main_job[name])
            cpu = statistics.median(c for _, c in main_job[name])
            print(f"| {name}, {form}: {runs} runs | {per_step * 1e6:.2f} | {steps} "
                  f"| {wall_floor:.2f} | {cpu_floor:.2f} | {wall / wall_floor:.2f} "
                  f"| {cpu / cpu_floor:.2f} |")  # fmt: skip


def _table(
    heading: str,
    kind: str,
    rows: dict[tuple[str, str], list[tuple[float, float]]],
    executables: dict[str, Path],
) -> None:
    """Median (least-most) wall and CPU time per row, and the ratios to the other executable."""
    label = f"{heading} ({kind})" if kind else heading
    print(f"\n| {label} | wall [s] | CPU [s] | wall / other | CPU / other |")
    print("| --- | --- | --- | --- | --- |")
    parts = list(dict.fromkeys(part for _, part in rows))
    for name in executables:
        for part in parts:
            walls = [w for w, _ in rows[name, part]]
            cpus = [c for _, c in rows[name, part]]
            other = rows.get(("other", part), [])
            old_walls = [w for w, _ in other] if name != "other" else None
            old_cpus = [c for _, c in other] if name != "other" else None
            print(f"| {name}: {part} | {_cell(walls)} | {_cell(cpus)} "
                  f"| {_ratio(walls, old_walls)} | {_ratio(cpus, old_cpus)} |")  # fmt: skip


if __name__ == "__main__":
    main()
