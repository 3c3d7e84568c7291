"""Peak memory of one run against its duration: 270 s, 1 h and 4 h, printed in one run.

Run by hand (not a test), from the repository root::

    PYTHONPATH=. python benchmarks/memory.py [--durations 270 3600 14400] [--controller stsmc]

Each duration is one ``odin-sim run station-keeping --controller C --set duration_s=D`` in a
child process of its own (metrics, the recording, everything a user gets), after one short
warm-up run that fills numba's cache. For each it prints the child's peak resident set size
(``ru_maxrss`` of that child, from ``os.wait4``: the whole process, Python, MuJoCo, numba,
the Rerun SDK and the run), its wall time, the run's own wall time per simulated physics step
(``meta.controllers.<C>.wall_time_s`` of its ``metrics.json``: set-up, loop, metrics, spool),
the recording's size and its size per recorded sample. The issue's bound is 500 MB whatever
the duration. Time depends on what else the machine runs: the load average is printed at the
start and at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LIMIT_MB = 500.0
"""The issue's bound on one run's peak memory [MB]."""


def _command() -> list[str]:
    found = shutil.which("odin-sim")
    return [found] if found else [sys.executable, "-m", "odin_sim.runs.cli"]


def measure(controller: str, duration_s: float, folder: Path) -> dict[str, float]:
    """One ``odin-sim run`` in a child process: its peak RSS [MB] and times [s]."""
    out = folder / f"run-{duration_s:g}"
    argv = [*_command(), "run", "station-keeping", "--controller", controller, "--out", str(out),
            "--set", f"duration_s={duration_s}", "-q"]  # fmt: skip
    start = time.perf_counter()
    child = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    stderr = child.stderr.read().decode() if child.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"odin-sim run failed for {duration_s:g} s:\n{stderr}")
    meta = json.loads((out / "metrics.json").read_text())["meta"]
    run_wall = float(meta["controllers"][controller]["wall_time_s"])
    steps = duration_s / float(meta["timestep_s"])
    rrd = (out / f"{controller}.rrd").stat().st_size
    samples = duration_s * 50.0  # station-keeping's record_rate_hz
    shutil.rmtree(out)
    return {
        "duration_s": duration_s,
        "peak_mb": usage.ru_maxrss / 1024.0,  # Linux: kB
        "wall_s": wall,
        "us_per_step": 1e6 * run_wall / steps,
        "rrd_mb": rrd / 1e6,
        "bytes_per_sample": rrd / samples,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[270.0, 3600.0, 14400.0])
    parser.add_argument("--controller", default="stsmc")
    args = parser.parse_args(argv)
    print(f"load average at start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory(prefix="odin-sim-memory-") as tmp:
        folder = Path(tmp)
        measure(args.controller, 100.0, folder)  # warm-up: numba's cache, imports
        rows = [measure(args.controller, d, folder) for d in args.durations]
    print(f"odin-sim run station-keeping --controller {args.controller} (1 kHz, recorded at 50 Hz)")
    header = ("duration", "peak RSS [MB]", "wall [s]", "run [µs/step]", ".rrd [MB]",
              ".rrd [B/sample]", f"≤ {LIMIT_MB:g} MB")  # fmt: skip
    print("  ".join(f"{h:>15}" for h in header))
    for r in rows:
        d = r["duration_s"]
        label = f"{d / 3600:g} h" if d >= 3600 else f"{d:g} s"
        cells = (label, f"{r['peak_mb']:.0f}", f"{r['wall_s']:.1f}", f"{r['us_per_step']:.2f}",
                 f"{r['rrd_mb']:.1f}", f"{r['bytes_per_sample']:.0f}",
                 "yes" if r["peak_mb"] <= LIMIT_MB else "NO")  # fmt: skip
        print("  ".join(f"{c:>15}" for c in cells))
    spread = max(r["peak_mb"] for r in rows) - min(r["peak_mb"] for r in rows)
    print(f"peak RSS spread over the durations: {spread:.0f} MB")
    print(f"load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0 if all(r["peak_mb"] <= LIMIT_MB for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
