"""What a run compiles, and the CLI's word while it does (``runs.loop.kernel_needs``).

- The loop's compiled form is chosen by the types of its slots: the argument types
  ``loop_argument_types`` predicts are those of a real run, for each of the four forms (ideal or
  realistic sensing, blind or fault-tolerant allocation).
- ``odin-sim list`` compiles nothing: a fresh cache folder holds no index afterwards.
- Completeness: in a fresh cache, compiling exactly the kernels ``run_needs`` names leaves a run
  nothing to compile (no numba compile event, the controller kernel and MuJoCo's zero timer
  loaded from the cache).
- Cold and warm, both ways, for ``run``, ``compare``, ``sweep`` and ``tune``: with a kernel's
  index entry removed the command prints one notice naming that kernel (and only what is
  missing) on stderr, then finishes; warm, it prints none. ``compare``'s loop is compiled by
  one of its worker processes, not by each.
- In a new process every loop form, and a plug-in controller by file, loads from numba's
  on-disk cache (hits, no misses).

The caches of the cold/warm tests are copies of one prepared in a temporary folder (never the
session's), so that the tests do not depend on each other's order.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from numba import typeof

from odin_sim.runs.config.campaign import load_campaign
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.loop import closed_loop, kernel_needs
from tests.support.paths import REPO

PID = f"{REPO / 'examples' / 'pid_controller.py'}:PID"
SHORT = [
    "duration_s=3", "current.window.start_s=1", "current.window.end_s=2.5",
    "current.window.ramp_s=0.2",
]  # fmt: skip
FORMS = [
    [],
    ["sensing.mode=realistic"],
    ["thrusters.allocator=box_qp"],
    ["sensing.mode=realistic", "thrusters.allocator=box_qp"],
]
NOTICE = "compiling the simulation kernels"
LOOP_INDEX = "driver.closed_loop_chunk_*-*.nbi"  # the stage list's loop (runs.loop.driver)

CHILD = r"""
import json, sys
from numba.core import event
compiled = []
class Count(event.Listener):
    def on_start(self, e):
        pass
    def on_end(self, e):
        compiled.append(getattr(e.data["dispatcher"].py_func, "__qualname__", "?"))
event.register("numba:compile", Count())
from odin_sim.runs.cli import main
status = main(sys.argv[2:])
report = {"status": status, "compiled": compiled}
if sys.argv[2] == "run":
    from odin_sim.control.registry import load_controller
    from odin_sim.common.mujoco_timers import zero_timer
    report["kernel_hits"] = load_controller(sys.argv[-1]).kernel.compiled.cache_hits
    report["timer_hits"] = zero_timer().cache_hits
open(sys.argv[1], "w").write(json.dumps(report))
"""


SITECUSTOMIZE = r"""
import os
from numba.core import event
class _Log(event.Listener):
    def on_start(self, e):
        pass
    def on_end(self, e):
        name = getattr(e.data["dispatcher"].py_func, "__qualname__", "?")
        with open(os.environ["ODIN_TEST_COMPILE_LOG"], "a") as log:
            log.write(f"{os.getpid()} {name}\n")
event.register("numba:compile", _Log())
"""
"""Installed in every process of a command (PYTHONPATH): each numba compile, by process."""


def _env(cache: Path, compile_log: Path | None = None) -> dict[str, str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    if compile_log is not None:
        site = compile_log.parent / "site"
        site.mkdir(exist_ok=True)
        (site / "sitecustomize.py").write_text(SITECUSTOMIZE)
        env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
        env["ODIN_TEST_COMPILE_LOG"] = str(compile_log)
    return env


def _odin_sim(
    cache: Path, tmp: Path, *argv: str, compile_log: Path | None = None
) -> tuple[dict, str]:
    """``odin-sim argv`` in a new process with numba's cache in ``cache``: (report, stderr);
    with ``compile_log``, every process of the command logs its compiles there."""
    report = tmp / "report.json"
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(report), *argv], cwd=tmp,
        env=_env(cache, compile_log), capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(report.read_text())
    assert result["status"] == 0, done.stderr
    return result, done.stderr


def _notices(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if NOTICE in line]


def _forget(cache: Path, pattern: str) -> None:
    """Remove the index files of the functions named by ``pattern`` (numba forgets them)."""
    found = list(cache.rglob(pattern))
    assert found, pattern
    for index in found:
        index.unlink()


@pytest.fixture(scope="module")
def prepared_cache(tmp_path_factory) -> Path:
    """A cache holding exactly the kernels ``run_needs`` names for smc and stsmc on a short
    station keeping (ideal sensing, blind allocation), compiled by ``compile_need`` alone."""
    cache = tmp_path_factory.mktemp("numba-prepared")
    code = (
        "from odin_sim.runs.loop import kernel_needs as k\n"
        "from odin_sim.runs.config.scenario import load_scenario\n"
        f"s = load_scenario('station-keeping', {SHORT!r})\n"
        "needs = k.run_needs(s, 'smc') | k.run_needs(s, 'stsmc')\n"
        "assert sorted(k.missing(needs)) == sorted(needs), k.missing(needs)\n"
        "for need in needs:\n"
        "    k.compile_need(need)\n"
        "assert k.missing(needs) == [], k.missing(needs)\n"
    )
    subprocess.run([sys.executable, "-c", code], env=_env(cache), check=True, timeout=900)
    return cache


@pytest.fixture
def cache(prepared_cache: Path, tmp_path: Path) -> Path:
    """A private copy of the prepared cache."""
    copy = tmp_path / "numba"
    shutil.copytree(prepared_cache, copy)
    return copy


@pytest.mark.parametrize("overrides", FORMS, ids=["ideal-blind", "sensed", "box_qp", "both"])
def test_the_predicted_loop_types_are_those_of_a_real_run(overrides: list[str]) -> None:
    scenario = load_scenario("station-keeping", [*SHORT, *overrides])
    simulator = closed_loop.make_simulator(scenario)
    prepared = closed_loop.prepare(scenario, "smc", simulator)
    schedule, slots = prepared.chunk_inputs(0, 10)
    arguments = closed_loop.loop_arguments(
        simulator, prepared, schedule, slots, 0, 10, closed_loop.allocate_scratch(),
        closed_loop.allocate_outputs(10),
    )  # fmt: skip
    real = tuple(typeof(value) for value in arguments)
    assert real == closed_loop.loop_argument_types(*closed_loop.loop_form(scenario))


def test_listing_compiles_nothing(tmp_path: Path) -> None:
    cache = tmp_path / "numba"
    done = subprocess.run(
        [sys.executable, "-m", "odin_sim.runs.cli", "list"], env=_env(cache), cwd=tmp_path,
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "region_stsmc" in done.stdout
    assert list(cache.rglob("*.nbi")) == []


def test_the_named_kernels_are_all_a_run_compiles(cache: Path, tmp_path: Path) -> None:
    argv = ["run", "station-keeping", *_sets(), "--out", str(tmp_path / "out"), "-c", "smc"]
    report, stderr = _odin_sim(cache, tmp_path, *argv)
    assert report["compiled"] == [], report
    assert report["kernel_hits"] == 1 and report["timer_hits"] == 1, report
    assert _notices(stderr) == [], stderr


def _sets() -> list[str]:
    return [item for pair in (("--set", s) for s in SHORT) for item in pair]


def test_run_says_so_once_when_cold_and_not_when_warm(cache: Path, tmp_path: Path) -> None:
    _forget(cache, "smc.smc_kernel-*.nbi")
    argv = ["run", "station-keeping", *_sets(), "--out", str(tmp_path / "out"), "-c", "smc"]
    report, stderr = _odin_sim(cache, tmp_path, *argv)
    notices = _notices(stderr)
    assert len(notices) == 1, stderr
    assert notices[0].startswith("odin-sim: ") and "the smc controller" in notices[0]
    assert "closed loop" not in notices[0] and "helpers" not in notices[0]
    assert f"cache: {cache}" in notices[0]
    assert report["kernel_hits"] == 0  # compiled, as announced
    report, stderr = _odin_sim(cache, tmp_path, *argv)
    assert _notices(stderr) == [] and report["kernel_hits"] == 1, stderr


def test_compare_compiles_in_its_workers_and_says_so_once(cache: Path, tmp_path: Path) -> None:
    _forget(cache, LOOP_INDEX)
    _forget(cache, "stsmc.stsmc_kernel-*.nbi")
    argv = [
        "compare", "station-keeping", *_sets(), "--out", str(tmp_path / "out"), "-j", "2",
        "-c", "smc", "-c", "stsmc",
    ]  # fmt: skip
    log = tmp_path / "compiles.txt"
    report, stderr = _odin_sim(cache, tmp_path, *argv, compile_log=log)
    notices = _notices(stderr)
    assert len(notices) == 1, stderr
    assert "the closed loop for ideal sensing" in notices[0]
    assert "the stsmc controller" in notices[0] and "the smc controller" not in notices[0]
    assert report["compiled"] == []  # the workers compiled, not this process
    compilers = {line.split()[0] for line in log.read_text().splitlines()
                 if line.split()[1].startswith("closed_loop_chunk")}  # fmt: skip
    assert len(compilers) == 1, log.read_text()  # by one worker, not by each
    assert (tmp_path / "out" / "comparison.rrd").is_file()
    _report, stderr = _odin_sim(cache, tmp_path, *argv)
    assert _notices(stderr) == [], stderr


CAMPAIGN = """
description = "two controllers, two allocators, 3 s"
scenario = "station-keeping"
controllers = ["smc", "stsmc"]
seeds = [0]
seed = 1
[set]
duration_s = 3.0
"current.window.start_s" = 1.0
"current.window.end_s" = 2.5
"current.window.ramp_s" = 0.2
[grid]
"thrusters.allocator" = ["pseudo_inverse", "box_qp"]
"""

TUNING = """
scenario = "station-keeping"
controller = "smc"
seeds = [1]
trials = 2
batch = 2
seed = 1
[set]
duration_s = 3.0
"current.window.start_s" = 1.0
"current.window.end_s" = 2.5
"current.window.ramp_s" = 0.2
[gains]
K = { low = 5.0, high = 50.0, scale = "log" }
[objectives]
force_rms_N = "minimize"
"""


def test_a_campaign_needs_each_controller_in_each_loop_form(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(CAMPAIGN)
    needs = kernel_needs.campaign_needs(load_campaign(path))
    loops = {(n.realistic, n.allocator) for n in needs if n.kind == kernel_needs.LOOP}
    assert loops == {(False, "pseudo_inverse"), (False, "box_qp")}
    assert {n.controller for n in needs if n.kind == kernel_needs.CONTROLLER} == {"smc", "stsmc"}
    faults = kernel_needs.campaign_needs(load_campaign("thruster-faults"))
    assert {(n.realistic, n.allocator) for n in faults if n.kind == kernel_needs.LOOP} == loops


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_sweep_and_tune_say_so_once_for_their_workers(
    cache: Path, tmp_path: Path, command: str
) -> None:
    path = tmp_path / f"{command}.toml"
    path.write_text(CAMPAIGN if command == "sweep" else TUNING)
    _forget(cache, "smc.smc_kernel-*.nbi")
    if command == "sweep":
        _forget(cache, LOOP_INDEX)  # and the box_qp form: never made
    argv = [command, str(path), "--out", str(tmp_path / "out"), "--workers", "2"]
    _report, stderr = _odin_sim(cache, tmp_path, *argv)
    notices = _notices(stderr)
    assert len(notices) == 1, stderr
    assert "the smc controller" in notices[0] and "stsmc" not in notices[0]
    if command == "sweep":
        assert "box_qp allocation" in notices[0] and "pseudo_inverse allocation" in notices[0]
    shutil.rmtree(tmp_path / "out")
    _report, stderr = _odin_sim(cache, tmp_path, *argv)
    assert _notices(stderr) == [], stderr


@pytest.mark.parametrize(
    ("overrides", "controller"),
    [*((form, "smc") for form in FORMS), ([], PID)],
    ids=["ideal-blind", "sensed", "box_qp", "both", "plug-in"],
)
def test_each_loop_form_and_a_plug_in_load_from_the_cache_in_a_new_process(
    overrides: list[str], controller: str
) -> None:
    code = (
        "from odin_sim.runs.loop.closed_loop import run, closed_loop_chunk as loop\n"
        "from odin_sim.runs.loop.kernel_needs import missing, run_needs\n"
        "from odin_sim.runs.config.scenario import load_scenario\n"
        "from odin_sim.control.registry import load_controller\n"
        f"s = load_scenario('station-keeping', {[*SHORT, *overrides]!r})\n"
        f"run(s, {controller!r})\n"
        f"kernel = load_controller({controller!r}).kernel.compiled\n"
        "print(sum(loop.stats.cache_hits.values()), sum(loop.stats.cache_misses.values()),\n"
        f"      kernel.cache_hits, len(missing(run_needs(s, {controller!r}))))\n"
    )
    for _process in ("first, which compiles if the session's cache is fresh", "second"):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, timeout=900).stdout  # fmt: skip
    hits, misses, kernel_hits, still_missing = (int(v) for v in out.split()[-4:])
    assert hits >= 1 and misses == 0 and kernel_hits == 1 and still_missing == 0, out


def test_the_expected_time_spreads_the_longest_first() -> None:
    loop = kernel_needs.KernelNeed(kernel_needs.LOOP, allocator="pseudo_inverse")
    names = ("smc", "fuzzy_smc", "stsmc", "region_stsmc")
    needs = [loop, *(kernel_needs.KernelNeed(kernel_needs.CONTROLLER, controller=n) for n in names)]
    each = [n.expected_s for n in needs]
    assert kernel_needs.expected_seconds(needs, 1) == pytest.approx(sum(each))
    two = kernel_needs.expected_seconds(needs, 2)
    assert max(each) <= two < sum(each) and two >= sum(each) / 2
