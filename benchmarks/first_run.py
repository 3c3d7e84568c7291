"""What a new user waits for: the first (cold) and later (warm) ``odin-sim`` commands.

Run by hand (not a timed test), from the repository root, optionally against another install
(the ``odin-sim`` executable of another virtual environment, e.g. of an older commit)::

    python benchmarks/first_run.py [--against OTHER/bin/odin-sim] [--repeats 3]

1. **Cold and warm**, for ``odin-sim run station-keeping -c region_stsmc`` and ``odin-sim
   compare paper-constant``: each cold command in a fresh, empty ``NUMBA_CACHE_DIR`` (every
   kernel compiled), each warm one right after it in the same folder. Medians over
   ``--repeats`` (least and most in brackets).
2. **The main job, warm**: README's two commands ``odin-sim compare paper-constant --figures``
   and ``odin-sim compare paper-sine-noise --figures``, and their sum.
3. **The breakdown** of a warm compare's fixed costs: ``odin-sim --version`` (Python and the
   CLI's imports), ``odin-sim list``, one 270 s ``run`` of region STSMC, ``compare`` without and
   with ``--figures``; each with its CPU time (user + system of the command and its
   processes), which other jobs on the machine disturb less than the wall time.

Every command writes into a temporary folder; rounds alternate which executable goes first.
The machine's load (``os.getloadavg``) is printed before and after.
"""

from __future__ import annotations

import argparse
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
BREAKDOWN = {
    "--version (start-up, imports)": ["--version"],
    "list": ["list"],
    "run region_stsmc, 270 s": ["run", "paper-constant", "-c", "region_stsmc", "-q"],
    "compare, no figures": ["compare", "paper-constant", "-q"],
    "compare --figures": ["compare", "paper-constant", "--figures", "-q"],
}


def timed(executable: Path, argv: list[str], cache: Path, work: Path) -> tuple[float, float]:
    """(wall [s], CPU [s] of the command and its children) of ``executable argv``."""
    out = ["--out", str(work / "out")] if argv[0] in ("run", "compare") else []
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run([str(executable), *argv, *out], cwd=work, env=env,
                          capture_output=True, text=True, check=False)  # fmt: skip
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{executable} {' '.join(argv)} failed:\n{done.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _cell(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def _ratio(new: list[float], old: list[float] | None) -> str:
    return f"{statistics.median(new) / statistics.median(old):.2f}" if old else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="another install's odin-sim executable")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    executables = {"this": HERE} | ({"other": args.against} if args.against else {})
    print(f"load before: {os.getloadavg()}; {os.cpu_count()} CPUs; executables: "
          + ", ".join(f"{k} = {v}" for k, v in executables.items()), flush=True)  # fmt: skip
    cold: dict[tuple[str, str], list[float]] = {}
    warm: dict[tuple[str, str], list[float]] = {}
    main_job: dict[str, list[float]] = {}
    parts: dict[tuple[str, str], list[tuple[float, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="odin-first-run-") as scratch:
        root = Path(scratch)
        for round_ in range(args.repeats):
            names = list(executables) if round_ % 2 == 0 else list(executables)[::-1]
            for name in names:
                executable = executables[name]
                for label, argv in (("run", RUN), ("compare", COMPARE)):
                    cache = root / f"cache-{name}-{label}-{round_}"
                    work = root / f"work-{name}"
                    work.mkdir(exist_ok=True)
                    wall, _ = timed(executable, argv, cache, work)
                    cold.setdefault((name, label), []).append(wall)
                    wall, _ = timed(executable, argv, cache, work)
                    warm.setdefault((name, label), []).append(wall)
                    print(f"round {round_ + 1}, {name}, {label}: cold {cold[name, label][-1]:.2f}"
                          f" s, warm {warm[name, label][-1]:.2f} s", flush=True)  # fmt: skip
                    if label == "compare":  # a warm cache for what follows
                        shutil.rmtree(root / f"warm-{name}", ignore_errors=True)
                        cache.rename(root / f"warm-{name}")
                    else:
                        shutil.rmtree(cache)
                cache, work = root / f"warm-{name}", root / f"work-{name}"
                timed(executable, MAIN_JOB[1], cache, work)  # paper-sine-noise's kernels too
                total = sum(timed(executable, argv, cache, work)[0] for argv in MAIN_JOB)
                main_job.setdefault(name, []).append(total)
                for part, argv in BREAKDOWN.items():
                    parts.setdefault((name, part), []).append(timed(executable, argv, cache, work))
                print(f"round {round_ + 1}, {name}: main job {total:.2f} s", flush=True)
    print(f"\nload after: {os.getloadavg()}")
    print("\n| command | cold [s] | warm [s] | cold / other | warm / other |")
    print("| --- | --- | --- | --- | --- |")
    for name in executables:
        for label in ("run", "compare"):
            new_cold, new_warm = cold[name, label], warm[name, label]
            old_cold, old_warm = cold.get(("other", label)), warm.get(("other", label))
            print(f"| {name}: {label} | {_cell(new_cold)} | {_cell(new_warm)} "
                  f"| {_ratio(new_cold, old_cold)} | {_ratio(new_warm, old_warm)} |")  # fmt: skip
    print("\n| main job: both README compares with --figures, warm | wall [s] | / other |")
    print("| --- | --- | --- |")
    for name in executables:
        ratio = _ratio(main_job[name], main_job.get("other"))
        print(f"| {name} | {_cell(main_job[name])} | {ratio} |")
    print("\n| breakdown, warm | wall [s] | CPU [s] | wall / other |")
    print("| --- | --- | --- | --- |")
    for name in executables:
        for part in BREAKDOWN:
            walls = [w for w, _ in parts[name, part]]
            cpus = [c for _, c in parts[name, part]]
            old = [w for w, _ in parts.get(("other", part), [])]
            print(f"| {name}: {part} | {_cell(walls)} | {_cell(cpus)} | {_ratio(walls, old)} |")


if __name__ == "__main__":
    main()
