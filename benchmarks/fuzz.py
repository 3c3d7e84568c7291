"""Every input fuzzed, at scale: 10 000 cases per kind, and the outcome counts.

Run by hand (not a test), from the repository root::

    PYTHONPATH=. python benchmarks/fuzz.py [--cases 10000] [--kinds scenario campaign ...]
                                           [--seed 0]

The kinds are ``scenario``, ``overrides``, ``campaign``, ``tuning`` and ``cli`` (the argv of
``run``, ``compare``, ``sweep``, ``tune`` and ``view``, their work stubbed where it would
start); the strategies and the property are ``tests/support/fuzz_inputs.py``'s, the same as the CI
profile of ``tests/runs/config/test_fuzz_inputs.py`` runs on a few hundred cases. Each case is
generated (no shrinking) and its outcome counted: accepted (loaded, and its dry run built
finite loop inputs), refused (one clean line), help, or a failure, counted by its exception
type and first line, with the first example of each printed.

For the refusals it prints the slowest one [s] and the largest Python/NumPy allocation peak
of one (``tracemalloc``) [MB], against the issue's bounds of 1 s and 200 MB, and the whole
process's peak RSS [MB]. The load average is printed at the start and at the end.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import os
import re
import resource
import shutil
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from tests.support import fuzz_inputs as fz

KINDS = ("scenario", "overrides", "campaign", "tuning", "cli")
REFUSAL_TIME_S = 1.0
REFUSAL_MEMORY_MB = 200.0


class _Capture:
    """capsys's ``readouterr`` for :func:`tests.support.fuzz_inputs.cli_outcome`."""

    def __init__(self) -> None:
        self.out, self.err = io.StringIO(), io.StringIO()

    def readouterr(self):
        result = collections.namedtuple("Captured", "out err")(
            self.out.getvalue(), self.err.getvalue()
        )
        for stream in (self.out, self.err):
            stream.seek(0)
            stream.truncate()
        return result


class Tally:
    def __init__(self) -> None:
        self.outcomes: collections.Counter[str] = collections.Counter()
        self.failures: collections.Counter[str] = collections.Counter()
        self.examples: dict[str, object] = {}
        self.slowest_refusal_s = 0.0
        self.slowest_example: object = None
        self.largest_refusal_mb = 0.0

    def case(self, run, example: object) -> None:
        """Run a case, timed; a refusal again under tracemalloc (refusals write nothing, so
        the second run is the first's twin) for its allocation peak."""
        start = time.perf_counter()
        try:
            result = run()
            outcome, defects = result.kind, [f"breach: {b}" for b in result.breaches]
        except Exception as exc:  # a defect: counted, the first example kept
            outcome, defects = "failure", [f"{type(exc).__name__}: {exc}"]
        elapsed = time.perf_counter() - start
        if defects:
            first = re.sub(r"\S*/case\.toml", "<case>", (defects[0].splitlines() or [""])[0])
            self.failures[first[:160]] += 1
            self.examples.setdefault(first[:160], example)
            outcome = "failure"
        self.outcomes[outcome] += 1
        if outcome == "refused":
            if elapsed > self.slowest_refusal_s:
                self.slowest_refusal_s, self.slowest_example = elapsed, example
            tracemalloc.start()
            try:
                run()
            finally:
                peak = tracemalloc.get_traced_memory()[1] / 1e6
                tracemalloc.stop()
            self.largest_refusal_mb = max(self.largest_refusal_mb, peak)


def _runner(kind: str, folder: Path, tally: Tally):
    counter = iter(range(10**9))

    def write(table: dict) -> Path:
        case = folder / str(next(counter))
        case.mkdir()
        path = case / "case.toml"
        path.write_text(fz.to_toml(table), encoding="utf-8")
        return path

    if kind == "scenario":
        return fz.scenarios(), lambda c: lambda: fz.scenario_outcome(write(c[0]), c[1])
    if kind == "overrides":
        names = sorted(fz.shipped_scenarios())

        def overrides_case(c):
            table, controller = c
            return lambda: fz.overrides_outcome(
                write(table), names[len(table) % len(names)], controller
            )

        return st.tuples(fz.overrides_tables(), st.sampled_from(("smc", "region_stsmc"))), (
            overrides_case
        )
    if kind == "campaign":
        return fz.campaigns(), lambda t: lambda: fz.campaign_outcome(write(t))
    if kind == "tuning":
        return fz.tunings(), lambda t: lambda: fz.tuning_outcome(write(t))
    files = fz.cli_files(folder / "cli")
    capture = _Capture()

    def cli_case(argv):
        def run():
            with contextlib.redirect_stdout(capture.out), contextlib.redirect_stderr(capture.err):
                try:
                    return fz.cli_outcome(argv, files["out"], capture)
                finally:
                    for out in (files["out"], files["out_sub"]):
                        shutil.rmtree(out, ignore_errors=True)

        return run

    return fz.cli_argvs(files), cli_case


def run_kind(kind: str, cases: int, seed_value: int, folder: Path) -> Tally:
    tally = Tally()
    strategy, make = _runner(kind, folder, tally)
    if kind == "cli":
        fz.cli_stubs(setattr)

    @seed(seed_value)
    @settings(
        max_examples=cases,
        database=None,
        deadline=None,
        phases=["generate"],
        suppress_health_check=list(HealthCheck),
    )
    @given(example=strategy)
    def fuzz(example) -> None:
        tally.case(make(example), example)

    fuzz()
    return tally


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000, help="cases per kind")
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed")
    args = parser.parse_args()
    print(f"load average at start: {os.getloadavg()}", flush=True)
    fz.warm_up()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    with tempfile.TemporaryDirectory(prefix="odin-fuzz-") as tmp:
        for kind in args.kinds:
            start = time.perf_counter()
            folder = Path(tmp) / kind
            folder.mkdir()
            tally = run_kind(kind, args.cases, args.seed, folder)
            wall = time.perf_counter() - start
            counts = ", ".join(f"{k} {v}" for k, v in sorted(tally.outcomes.items()))
            print(f"\n{kind}: {sum(tally.outcomes.values())} cases in {wall:.0f} s: {counts}")
            print(
                f"  slowest refusal {tally.slowest_refusal_s:.3f} s (bound {REFUSAL_TIME_S} s), "
                f"largest refusal peak {tally.largest_refusal_mb:.1f} MB traced "
                f"(bound {REFUSAL_MEMORY_MB:g} MB)"
            )
            if tally.slowest_refusal_s > REFUSAL_TIME_S:
                print(f"  slowest refusal: {tally.slowest_example!r}"[:1500])
            for label, count in tally.failures.most_common():
                print(f"  FAILURE x{count}: {label}")
                print(f"    first example: {tally.examples[label]!r}"[:1500])
            shutil.rmtree(folder, ignore_errors=True)
            sys.stdout.flush()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    print(f"\npeak RSS of the process {rss:.0f} MB (after the warm-up {rss0:.0f} MB)")
    print(f"load average at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
