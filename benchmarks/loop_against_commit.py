"""Per-step CPU time of whole paper-length runs: this checkout against an older one.

Run by hand (not a timed test), from the repository root, with an old checkout beside it::

    git worktree add --detach ../odin-old d19debe
    python benchmarks/loop_against_commit.py ../odin-old [--rounds 6]

An old checkout of the ``odin_sim`` layout is imported as ``odin_sim`` by the Python of its
own installation, ``--old-python OLD_VENV/bin/python`` (``pip install -e ../odin-old`` into
another virtual environment).

Each round starts one process per checkout (old first in even rounds, new first in odd ones,
so that load spreads over both); a process warms every controller up with one full run
(numba's cache, the fuzzy surface), then times one 270 s ``paper-constant`` run per
controller with ``time.process_time`` (CPU time of the process [s], less sensitive to other
jobs than wall time) divided by its physics steps. Printed: every round, then per controller
the least and the median µs per step of each checkout and their change [%]. The old checkout
is imported from its top-level packages (``runs``, ``hydro``, ``control``: the layout before
``odin_sim``); this one from the installed ``odin_sim``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONTROLLERS = ("smc", "fuzzy_smc", "stsmc", "region_stsmc")

CHILD = r"""
import json, sys, time
which, tree = sys.argv[1], sys.argv[2]
if which == "old" and sys.argv[4] == "top-level":
    sys.path.insert(0, tree)
    from runs.loop.closed_loop import run
    from runs.config.scenario import load_scenario
else:
    from odin_sim.runs.loop.closed_loop import run
    from odin_sim.runs.config.scenario import load_scenario
scenario = load_scenario(tree + "/runs/scenarios/paper-constant.toml")
steps = round(scenario.duration_s / scenario.timestep_s)
names = json.loads(sys.argv[3])
for name in names:  # warm-up: caches loaded, pages touched
    run(scenario, name)
cost = {}
for name in names:
    start = time.process_time()
    run(scenario, name)
    cost[name] = (time.process_time() - start) / steps * 1e6
print(json.dumps(cost))
"""


def _one(which: str, tree: Path, python: str | None = None) -> dict[str, float]:
    layout = "top-level" if python is None else "odin_sim"
    done = subprocess.run(
        [python or sys.executable, "-c", CHILD, which, str(tree), json.dumps(CONTROLLERS),
         layout],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        sys.exit(f"{which} checkout {tree}: the run failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old_tree", type=Path, help="checkout of the older commit")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument(
        "--old-python", help="the Python of an install of the old checkout (odin_sim layout)"
    )
    args = parser.parse_args()
    costs: dict[str, list[dict[str, float]]] = {"old": [], "new": []}
    for round_ in range(args.rounds):
        for which in ("old", "new") if round_ % 2 == 0 else ("new", "old"):
            tree = args.old_tree.resolve() if which == "old" else REPO
            costs[which].append(_one(which, tree, args.old_python if which == "old" else None))
            row = ", ".join(f"{c} {v:.2f}" for c, v in costs[which][-1].items())
            print(f"round {round_ + 1}, {which}: {row} µs/step", flush=True)
    print("\n| controller | old least [µs/step] | new least | change | old median | new median "
          "| change |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in CONTROLLERS:
        old = [c[name] for c in costs["old"]]
        new = [c[name] for c in costs["new"]]
        least = 100 * (min(new) / min(old) - 1)
        median = 100 * (statistics.median(new) / statistics.median(old) - 1)
        print(
            f"| {name} | {min(old):.2f} | {min(new):.2f} | {least:+.0f} % | "
            f"{statistics.median(old):.2f} | {statistics.median(new):.2f} | {median:+.0f} % |"
        )


if __name__ == "__main__":
    main()
