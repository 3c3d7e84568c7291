"""The ``odin-sim`` command line: user mistakes (one line, status 2, no files), list, run,
compare and view end to end on shortened scenarios, determinism under a seed."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from rerun.chunk import RrdReader

from odin_sim.control.registry import PAPER_CONTROLLERS, load_controller
from odin_sim.runs import cli, comparison
from odin_sim.runs.config.scenario import SCENARIO_DIR, load_scenario, scenario_names
from odin_sim.runs.outputs import viewer
from odin_sim.runs.outputs.figures import FIGURE_NAMES
from odin_sim.runs.outputs.recording import PLOT_SIGNALS
from odin_sim.runs.version import package_version
from tests.support.paths import REPO

CONTRACT_KEYS = (
    "max_error_m",
    "convergence_time_s",
    "force_norm_N",
    "moment_norm_Nm",
    "force_rms_N",
    "moment_rms_Nm",
    "chattering",
    "thruster_effort",
    "inside_region_fraction",
    "norm_sample_rate_hz",
)
# Every shipped scenario has a [current.window]: 3 s runs with the window moved inside them.
SHORT = [
    "--set", "duration_s=3",
    "--set", "current.window.start_s=1",
    "--set", "current.window.end_s=2.5",
    "--set", "current.window.ramp_s=0.2",
]  # fmt: skip
WORLD = ("vehicle", "vehicle/hull", "vehicle/pods", "vehicle/thrust", "desired_path", "trajectory")


def entity_paths(path: Path) -> set[str]:
    return set(RrdReader(str(path)).store().schema().entity_paths())


def check_metrics(metrics: dict) -> None:
    """Every contract key present, each a finite number or null."""
    for key in CONTRACT_KEYS:
        assert key in metrics, key
        value = metrics[key]
        assert value is None or (isinstance(value, float | int) and math.isfinite(value)), key
    assert metrics["norm_sample_rate_hz"] is not None


def read_json(path: Path) -> dict:
    return json.loads(path.read_text())


def subprocess_env(tmp_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    for var in ("XDG_CONFIG_HOME", "XDG_DATA_HOME", "XDG_CACHE_HOME", "XDG_STATE_HOME"):
        (tmp_path / var).mkdir(exist_ok=True)
        env[var] = str(tmp_path / var)
    return env


@pytest.fixture
def no_runner(monkeypatch):
    """Fail the test if a run starts: user mistakes must be caught before."""

    def forbidden(*_args, **_kwargs):
        raise AssertionError("a run started although the input was invalid")

    monkeypatch.setattr(comparison, "_run_closed_loop", forbidden)


@pytest.fixture(scope="module")
def station_run(tmp_path_factory) -> Path:
    """One real, short region_stsmc run of station-keeping (its output folder)."""
    out = tmp_path_factory.mktemp("station") / "out"
    argv = ["run", "station-keeping", "-c", "region_stsmc", "--out", str(out), "-q", *SHORT]
    assert cli.main(argv) == 0
    return out


# --------------------------------------------------------------------------- user mistakes


def bad_toml(tmp_path: Path) -> Path:
    text = (SCENARIO_DIR / "station-keeping.toml").read_text()
    path = tmp_path / "mine.toml"
    path.write_text(text.replace("radius_m = 0.2", "radius_m = -0.2"))
    return path


# (argv after the program name, with {tmp} for tmp_path; words the message must contain)
MISTAKES = [
    (["run", "paper-constant", "-c", "nope"], ["unknown controller 'nope'", "region_stsmc"]),
    (["run", "no-such", "-c", "smc"], ["no-such: unknown scenario", "paper-constant"]),
    (["run", "{tmp}/missing.toml", "-c", "smc"], ["missing.toml: no such file"]),
    (["run", "{bad}", "-c", "smc"], ["mine.toml: region.radius_m: expected a finite number > 0"]),
    (["run", "paper-constant", "-c", "smc", "--set", "duration_s"], ["paper-constant.toml",
     "--set 'duration_s': expected dotted.key=value"]),
    (["run", "paper-constant", "-c", "smc", "--set", "x=[1,"], ["paper-constant.toml", "x"]),
    (["run", "paper-constant", "-c", "smc", "--set", "region.radius_m=-1"],
     ["paper-constant.toml: region.radius_m: expected a finite number > 0", "(from --set)"]),
    (["run", "paper-constant", "-c", "smc", "--set", "bogus.key=1"],
     ["paper-constant.toml: bogus: unknown key"]),
    (["compare", "paper-constant", "--set", "duration_s=nan"],
     ["paper-constant.toml: duration_s: expected a finite number"]),
    (["compare", "paper-constant", "--set", "current.window.end_s=999"],
     ["paper-constant.toml: current.window.end_s: expected a time inside the run"]),
    (["compare", "station-keeping", "--set", "control_rate_hz=300"],
     ["station-keeping.toml: control_rate_hz: expected a rate whose period is a whole number"]),
    (["compare", "paper-sine-noise", "--set", "current.kind=tsunami"],
     ["paper-sine-noise.toml: current.kind: expected one of"]),
    (["compare", "paper-constant", "--set", "controllers.smc.K=-3"],
     ["paper-constant.toml: controllers.smc.K: expected a finite number > 0"]),
    (["compare", "helix", "--set", "region.shape=torus"], ["helix.toml: region.shape"]),
    (["run", "paper-constant", "-c", "smc", "--seed", "-2"],
     ["paper-constant.toml: seed: expected an integer >= 0"]),
    (["run", "paper-constant", "-c", "smc", "--seed", "abc"], ["--seed", "invalid int value"]),
    (["run", "paper-constant"], ["-c/--controller"]),
    (["compare", "paper-constant", "--jobs", "0"], ["--jobs: expected an integer >= 1"]),
    (["run", "paper-constant", "-c", "smc", "--out", "{tmp}/afile"], ["exists and is not a dir"]),
    (["frobnicate"], ["invalid choice"]),
    ([], ["required"]),
    (["view", "{tmp}/none.rrd"], ["none.rrd: no such file or directory"]),
    (["view", "{tmp}/empty"], ["empty: no .rrd recordings"]),
    (["view", "{tmp}/afile"], ["afile: expected a .rrd recording"]),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "words"), MISTAKES, ids=[" ".join(m[0]) for m in MISTAKES])
def test_user_mistakes_are_one_line_status_2_and_write_nothing(
    argv, words, tmp_path: Path, user_error, no_runner
):
    (tmp_path / "afile").write_text("not a recording\n")
    (tmp_path / "empty").mkdir()
    bad = bad_toml(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{bad}", str(bad)) for a in argv]
    out = tmp_path / "out"
    if argv and argv[0] in ("run", "compare") and "--out" not in argv:
        argv += ["--out", str(out)]
    before = sorted(p.name for p in tmp_path.iterdir())

    line = user_error(argv, out)
    for word in words:
        assert word in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "afile").read_text() == "not a recording\n"


def test_user_mistakes_through_a_subprocess(tmp_path: Path):
    out = tmp_path / "out"
    cases = [
        (["run", "paper-constant", "--controller", "nope"], "unknown controller 'nope'"),
        (
            ["compare", "paper-constant", "--set", "region.radius_m=0"],
            f"{SCENARIO_DIR / 'paper-constant.toml'}: region.radius_m: expected a finite number",
        ),
    ]
    for argv, expected in cases:
        result = subprocess.run(
            [sys.executable, "-m", "odin_sim.runs.cli", *argv, "--out", str(out)],
            capture_output=True,
            text=True,
            env=subprocess_env(tmp_path),
            timeout=120,
        )
        assert result.returncode == 2, result.stderr
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("odin-sim: error: "), result.stderr
        assert expected in result.stderr and "Traceback" not in result.stderr
        assert result.stdout == "" and not out.exists()


def test_help_everywhere(capsys):
    for argv in (["--help"], ["list", "--help"], ["run", "--help"], ["compare", "--help"],
                 ["view", "--help"]):  # fmt: skip
        assert cli.main(argv) == 0
        assert "usage: odin-sim" in capsys.readouterr().out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("odin-sim 0.")


def test_list_names_every_shipped_file_and_controller_under_its_heading(capsys):
    from odin_sim.runs.config.campaign import campaign_names, load_campaign
    from odin_sim.runs.config.tuning import load_tuning, tuning_names

    assert cli.main(["list"]) == 0
    sections: dict[str, dict[str, str]] = {}
    for line in capsys.readouterr().out.splitlines():
        if not line.startswith(" "):
            heading = line.removesuffix(":")
            sections[heading] = {}
        else:
            name, description = line.split(maxsplit=1)
            sections[heading][name] = description
    assert list(sections) == ["scenarios", "campaigns", "tunings", "controllers"]
    expected = {
        "scenarios": {n: load_scenario(n).description for n in scenario_names()},
        "campaigns": {n: load_campaign(n).description for n in campaign_names()},
        "tunings": {n: load_tuning(n).description for n in tuning_names()},
        "controllers": {n: load_controller(n).description for n in PAPER_CONTROLLERS},
    }
    for heading, rows in expected.items():
        assert sections[heading] == rows, heading
        assert all(description for description in rows.values()), heading
    # Every shipped file of the checkout is listed (the files themselves, not the loaders' view).
    import odin_sim.runs

    shipped = Path(odin_sim.runs.__file__).parent
    for heading, folder in (("scenarios", "scenarios"), ("campaigns", "campaigns"),
                            ("tunings", "tuning")):  # fmt: skip
        assert set(sections[heading]) == {p.stem for p in (shipped / folder).glob("*.toml")}
    assert len(scenario_names()) == 9 and len(PAPER_CONTROLLERS) == 4


# --------------------------------------------------------------------------- failures at run time


def test_a_failing_run_leaves_no_output(tmp_path: Path, monkeypatch, capsys):
    calls = []

    def failing(scenario, controller, progress, sinks):
        calls.append(controller)
        progress(0.5)
        if controller == "stsmc":
            raise RuntimeError("diverged")
        from odin_sim.runs.loop import closed_loop

        return closed_loop.run_streaming(scenario, controller, sinks, progress)

    monkeypatch.setattr(comparison, "_run_closed_loop", failing)
    out = tmp_path / "out"
    assert cli.main(["compare", "station-keeping", "--jobs", "1", "--out", str(out), *SHORT]) == 1
    err = capsys.readouterr().err
    assert "RuntimeError: diverged" in err and "the stsmc run failed" in err
    assert calls == ["smc", "fuzzy_smc", "stsmc"]
    assert not out.exists()  # nothing from smc and fuzzy_smc either
    # an existing folder keeps what it had and gains nothing
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    argv = ["run", "station-keeping", "-c", "stsmc", "--out", str(out), "-q", *SHORT]
    assert cli.main(argv) == 1
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


# --------------------------------------------------------------------------- end to end


RUNS = [
    ("paper-constant", "region_stsmc"),
    ("paper-sine-noise", "fuzzy_smc"),
    ("station-keeping", "smc"),
    ("helix", "stsmc"),
]


@pytest.mark.parametrize(("scenario", "controller"), RUNS)
def test_run_end_to_end(scenario: str, controller: str, tmp_path: Path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", scenario, "-c", controller, "--out", str(out), *SHORT]) == 0
    captured = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == sorted([f"{controller}.rrd", "metrics.json"])
    # summary with units, progress on stderr
    for text in (" m", " s", " N", " N m", " N/s", " N s", "%"):
        assert text in captured.out
    assert "100%" in captured.err

    data = read_json(out / "metrics.json")
    assert data["scenario"] == scenario and list(data["runs"]) == [controller]
    check_metrics(data["runs"][controller])
    meta = data["meta"]
    assert meta["scenario_file"] == f"runs/scenarios/{scenario}.toml"  # not a machine path
    assert meta["velocity_feedback"] == "water" and meta["seed"] == load_scenario(scenario).seed
    assert meta["version"] == package_version() and meta["duration_s"] == 3.0
    assert meta["perturbation_window_s"] == [1.0, 2.5]
    assert data["runs"][controller]["perturbation_window_s"] == [1.0, 2.5]

    paths = entity_paths(out / f"{controller}.rrd")
    expected = {f"/world/{w}" for w in WORLD} | {f"/plots/{s}" for s in PLOT_SIGNALS} | {"/info"}
    if controller == "region_stsmc":
        expected.add("/world/region")
    assert expected <= paths


def test_quiet_prints_nothing(station_run: Path, capsys):
    # the module fixture ran with -q; run again here to capture the streams
    out = station_run.parent / "quiet"
    argv = ["run", "station-keeping", "-c", "smc", "--out", str(out), "--quiet", *SHORT]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""
    assert (out / "smc.rrd").is_file()


@pytest.mark.parametrize(
    ("scenario", "jobs"),
    [("paper-constant", "1"), ("paper-sine-noise", "2"), ("station-keeping", "1"), ("helix", "1")],
)
def test_compare_end_to_end(scenario: str, jobs: str, tmp_path: Path, capsys):
    out = tmp_path / "out"
    assert cli.main(["compare", scenario, "--jobs", jobs, "--out", str(out), *SHORT]) == 0
    captured = capsys.readouterr()
    names = [f"{c}.rrd" for c in PAPER_CONTROLLERS] + ["comparison.rrd", "metrics.json"]
    assert sorted(p.name for p in out.iterdir()) == sorted(names)  # no staging left behind
    assert "paper [N]" in captured.out and "sim [N m]" in captured.out
    assert "100%" in captured.err

    data = read_json(out / "metrics.json")
    assert data["scenario"] == scenario and list(data["runs"]) == list(PAPER_CONTROLLERS)
    for metrics in data["runs"].values():
        check_metrics(metrics)
    assert set(data["meta"]["controllers"]) == set(PAPER_CONTROLLERS)

    paths = entity_paths(out / "comparison.rrd")
    for c in PAPER_CONTROLLERS:
        assert {f"/world/{c}/{w}" for w in WORLD} <= paths
        assert {f"/plots/{s}/{c}" for s in PLOT_SIGNALS} <= paths
    assert "/world/region_stsmc/region" in paths and "/world/smc/region" not in paths
    if jobs != "1":  # a worker process gives what this process gives, bit for bit
        single = tmp_path / "single"
        argv = ["run", scenario, "-c", "fuzzy_smc", "--out", str(single), "-q", *SHORT]
        assert cli.main(argv) == 0
        assert read_json(single / "metrics.json")["runs"]["fuzzy_smc"] == data["runs"]["fuzzy_smc"]


def test_same_seed_same_metrics_bit_for_bit(tmp_path: Path):
    results = []
    for i, seed in enumerate(("5", "5", "6")):
        out = tmp_path / f"out{i}"
        argv = ["run", "paper-sine-noise", "-c", "stsmc", "--seed", seed, "--out", str(out)]
        assert cli.main([*argv, "-q", *SHORT]) == 0
        results.append(read_json(out / "metrics.json"))
    assert results[0]["runs"] == results[1]["runs"]  # JSON floats round-trip exactly
    assert results[0]["meta"]["seed"] == 5 and results[2]["meta"]["seed"] == 6
    assert results[0]["runs"] != results[2]["runs"]


def test_a_different_seed_changes_the_noise_current():
    from odin_sim.runs.loop import closed_loop

    overrides = SHORT[1::2]
    a = closed_loop.run(load_scenario("paper-sine-noise", [*overrides, "seed=5"]), "smc")
    b = closed_loop.run(load_scenario("paper-sine-noise", [*overrides, "seed=5"]), "smc")
    c = closed_loop.run(load_scenario("paper-sine-noise", [*overrides, "seed=6"]), "smc")
    for name in ("eta", "nu", "thrust", "wrench_realized", "current", "sliding"):
        np.testing.assert_array_equal(getattr(a.signals, name), getattr(b.signals, name))
    t = a.signals.time_s
    window = (t > 1.3) & (t < 2.5)
    assert not np.array_equal(a.signals.current[window], c.signals.current[window])
    assert np.all(a.signals.current[t < 1.0] == 0) and np.all(c.signals.current[t < 1.0] == 0)


# --------------------------------------------------------------------------- view


def test_view_opens_the_recordings_of_a_folder(station_run: Path, monkeypatch):
    seen = []
    monkeypatch.setattr(viewer.subprocess, "call", lambda command: seen.append(command) or 0)
    assert cli.main(["view", str(station_run)]) == 0
    assert cli.main(["view", str(station_run / "region_stsmc.rrd")]) == 0
    assert Path(seen[0][0]).name == "rerun"
    assert seen[0][1:] == [str(station_run / "region_stsmc.rrd")] == seen[1][1:]


def test_view_web_serves_on_localhost_until_interrupted(station_run: Path, tmp_path: Path):
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "odin_sim.runs.cli",
            "view",
            str(station_run),
            "--web",
            "--port",
            "0",
            "--web-viewer-port",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=subprocess_env(tmp_path),
    )
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = process.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            if line.startswith("Rerun web viewer: "):
                url = line.split(": ", 1)[1].strip()
        assert url is not None and url.startswith("http://127.0.0.1:")
        assert "?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in url and url.endswith("%2Fproxy")
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        web_port = int(url.split(":")[2].split("/")[0])
    finally:
        process.send_signal(signal.SIGINT)
        code = process.wait(timeout=30)
    assert code == 0
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # the viewer (a child of the rerun wrapper) goes too
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", web_port)) != 0:
                break
        time.sleep(0.2)
    else:
        pytest.fail(f"the Rerun web viewer still listens on 127.0.0.1:{web_port}")


def test_scenario_file_path_runs_like_a_name(tmp_path: Path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(
        textwrap.dedent(
            """\
            description = "tiny"
            duration_s = 1.0
            velocity_feedback = "ground"
            [path]
            kind = "point"
            position_m = [0.0, 0.0, -1.0]
            [region]
            shape = "box"
            half_sizes_m = [0.2, 0.2, 0.1]
            [current]
            kind = "constant"
            velocity_mps = [0.05, 0.0, 0.0]
            """
        )
    )
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "-c", "region_stsmc", "--out", str(out), "-q"]) == 0
    data = read_json(out / "metrics.json")
    assert (
        data["scenario"] == "tiny" and data["runs"]["region_stsmc"]["perturbation_window_s"] is None
    )
    check_metrics(data["runs"]["region_stsmc"])


def test_compare_figures_are_written_as_png(tmp_path: Path):
    out = tmp_path / "out"
    argv = ["compare", "station-keeping", "--jobs", "1", "--out", str(out), "-q", "--figures"]
    assert cli.main([*argv, *SHORT]) == 0
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert figures == ["error.png", "paths_3d.png", "thrusters.png"]  # no partial files left
    for name in figures:
        data = (out / "figures" / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000


def test_figures_drawn_by_the_workers_are_those_drawn_here(tmp_path: Path):
    """compare with a pool draws each figure in a worker; the bytes are those of --jobs 1."""
    base = ["compare", "station-keeping", "-q", "--figures", *SHORT, "-c", "smc", "-c", "stsmc"]
    here, pool = tmp_path / "here", tmp_path / "pool"
    assert cli.main([*base, "--jobs", "1", "--out", str(here)]) == 0
    assert cli.main([*base, "--jobs", "2", "--out", str(pool)]) == 0
    names = sorted(p.name for p in (pool / "figures").iterdir())
    assert names == sorted(p.name for p in (here / "figures").iterdir()) and len(names) == 3
    for name in names:
        assert (pool / "figures" / name).read_bytes() == (here / "figures" / name).read_bytes()
    runs = [json.loads((d / "metrics.json").read_text())["runs"] for d in (here, pool)]
    assert runs[0] == runs[1]
    assert sorted(p.name for p in pool.iterdir()) == sorted(p.name for p in here.iterdir())
    for recording in ("smc.rrd", "stsmc.rrd", "comparison.rrd"):  # each run's written early
        assert entity_paths(pool / recording) == entity_paths(here / recording)


def test_the_pool_is_handed_the_longest_runs_first():
    """The paper's controllers by the cost of their runs (LPT on the workers); a controller of
    unknown cost, a plug-in, first."""
    assert set(comparison.RUNS_BY_COST) == set(PAPER_CONTROLLERS)
    order = sorted([*PAPER_CONTROLLERS, "plugin"], key=comparison._cost_rank)
    assert order == ["plugin", *comparison.RUNS_BY_COST]


def test_figures_wait_for_a_free_worker_and_go_longest_first_across_scenarios(
    tmp_path: Path,
) -> None:
    """``_hand_out_figures``: nothing while every worker has a task (runs still queued), then
    one figure per free worker, the longest of every scenario whose runs are back first."""

    class Pool:  # what _hand_out_figures uses of RunPool: workers and submit
        workers = 2

        def __init__(self) -> None:
            self.handed: list[tuple[str, str]] = []

        def submit(self, _function, directory, name, _overviews, _title):
            self.handed.append((directory.parent.name, name))
            return cf.Future()

    folders = []
    for scenario in ("first", "second"):
        folder = SimpleNamespace(drawn={})
        for name in FIGURE_NAMES:
            folder.drawn[name] = comparison._Drawing(tmp_path / scenario / "figures", name, {}, "")
        folders.append(folder)
    pool, busy = Pool(), {cf.Future(), cf.Future()}
    comparison._hand_out_figures(pool, folders, busy)
    assert pool.handed == [] and len(busy) == 2
    pending = {cf.Future()}  # one worker free
    comparison._hand_out_figures(pool, folders, pending)
    assert pool.handed == [("first", "thrusters.png")] and len(pending) == 2
    comparison._hand_out_figures(pool, folders, set())
    comparison._hand_out_figures(pool, folders, set())
    comparison._hand_out_figures(pool, folders, set())
    assert pool.handed == [
        ("first", "thrusters.png"), ("second", "thrusters.png"), ("first", "paths_3d.png"),
        ("second", "paths_3d.png"), ("first", "error.png"), ("second", "error.png"),
    ]  # fmt: skip
    assert all(isinstance(f, cf.Future) for folder in folders for f in folder.drawn.values())


@pytest.mark.parametrize(("argv", "workers"), [
    (["run", "station-keeping", "-c", "smc"], min(2, os.cpu_count() or 1)),
    (["compare", "station-keeping", "-c", "smc", "-c", "stsmc", "--jobs", "1"], None),
])  # fmt: skip
def test_a_first_run_compiles_its_kernels_in_worker_processes(
    argv: list[str], workers: int | None, tmp_path: Path, monkeypatch
) -> None:
    """``odin-sim run`` with kernels missing from numba's cache has them compiled by up to two
    worker processes at once (the longest alone on a core), then runs; ``compare --jobs 1``
    keeps to one process."""
    missing = ["loop", "controller", "helpers"]  # what a fresh cache lacks (stand-ins)
    monkeypatch.setattr(comparison, "_kernels_to_compile", lambda *_args: list(missing))
    compiled = []
    monkeypatch.setattr(comparison, "_compile_in_workers", lambda n, w: compiled.append((n, w)))
    assert cli.main([*argv, "-q", *SHORT, "--out", str(tmp_path / "out")]) == 0
    assert compiled == ([] if workers is None or workers < 2 else [(missing, workers)])


def test_an_unstable_simulation_is_an_error_not_a_result(tmp_path: Path, capsys, monkeypatch):
    """Absurd gains make MuJoCo flag huge controls and reset; that must not look like a run."""
    monkeypatch.chdir(
        tmp_path
    )  # would catch a MUJOCO_LOG.TXT (tests/common/test_mujoco_log.py checks)
    out = tmp_path / "out"
    argv = [
        "run", "station-keeping", "-c", "smc", "--out", str(out), "-q", *SHORT,
        "--set", "controllers.smc.K=1e11", "--set", "thrusters.max_thrust_N=1e12",
    ]  # fmt: skip
    assert cli.main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("odin-sim: error: smc: the simulation became unstable")
    assert "Traceback" not in "\n".join(err)
    assert not out.exists()


def test_a_comparison_without_figures_removes_stale_ones(tmp_path: Path):
    out = tmp_path / "out"
    base = ["compare", "station-keeping", "--jobs", "1", "--out", str(out), "-q", *SHORT]
    assert cli.main([*base, "--figures"]) == 0
    assert (out / "figures" / "error.png").is_file()
    assert cli.main(base) == 0
    assert not (out / "figures").exists()  # no figures of an earlier run beside new metrics


def _without_wall_times(path: Path) -> dict:
    data = json.loads(path.read_text())
    for run in data["meta"]["controllers"].values():
        run.pop("wall_time_s")
    return data


def test_several_scenarios_in_one_compare_write_what_each_writes_alone(tmp_path: Path, capsys):
    """``compare A B``: one pool for both, and each scenario's folder as its own compare
    writes it (metrics, recordings, figures; summary lines in order)."""
    base = ["--figures", *SHORT, "-c", "smc", "-c", "stsmc", "--jobs", "2"]
    scenarios = ["station-keeping", "paper-sine-noise"]
    alone = tmp_path / "alone"
    for name in scenarios:
        assert cli.main(["compare", name, "-q", *base, "--out", str(alone / name)]) == 0
    capsys.readouterr()
    together = tmp_path / "together"
    assert cli.main(["compare", *scenarios, *base, "--out", str(together)]) == 0
    printed = capsys.readouterr().out
    assert printed.index("station-keeping: 3 s simulated") < printed.index(
        "paper-sine-noise: 3 s simulated"
    )
    assert sorted(p.name for p in together.iterdir()) == sorted(scenarios)
    for name in scenarios:
        one, both = alone / name, together / name
        assert sorted(p.name for p in both.iterdir()) == sorted(p.name for p in one.iterdir())
        assert _without_wall_times(both / "metrics.json") == _without_wall_times(
            one / "metrics.json"
        )
        for figure in ("paths_3d.png", "error.png", "thrusters.png"):
            assert (both / "figures" / figure).read_bytes() == (
                one / "figures" / figure
            ).read_bytes()
        assert entity_paths(both / "comparison.rrd") == entity_paths(one / "comparison.rrd")


@pytest.mark.parametrize(
    ("scenarios", "message"),
    [
        (["station-keeping", "station-keeping"], "would both write"),
        (["station-keeping", "no-such-scenario"], "no-such-scenario"),
    ],
)
def test_several_scenarios_are_all_checked_before_any_run(
    tmp_path: Path, capsys, scenarios: list[str], message: str
):
    out = tmp_path / "out"
    assert cli.main(["compare", *scenarios, "-q", *SHORT, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("odin-sim: error:") and message in err[0]
    assert not out.exists()


def test_a_later_scenario_that_fails_leaves_the_earlier_ones_written(tmp_path: Path, capsys):
    """``compare A B`` queues both scenarios' runs at once, so B's run fails while A's figures
    are still being drawn: A is finished and written in full, nothing of B, the line names
    both."""
    text = (SCENARIO_DIR / "station-keeping.toml").read_text()
    unstable = tmp_path / "unstable.toml"  # absurd gains: MuJoCo resets, the run fails
    unstable.write_text(
        text.replace("max_thrust_N = 50.0", "max_thrust_N = 1e12")
        + "\n[controllers.smc]\nK = 1e11\n"
    )
    base = ["--figures", *SHORT, "-c", "smc", "-c", "stsmc", "--jobs", "2"]
    out = tmp_path / "out"
    assert cli.main(["compare", "station-keeping", str(unstable), *base, "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "station-keeping: written in full; unstable: stopped" in err
    assert "smc: the simulation became unstable" in err
    assert sorted(p.name for p in out.iterdir()) == ["station-keeping"]
    written = sorted(p.name for p in (out / "station-keeping").iterdir() if p.name[0] != ".")
    assert written == ["comparison.rrd", "figures", "metrics.json", "smc.rrd", "stsmc.rrd"]
    assert sorted(p.name for p in (out / "station-keeping" / "figures").iterdir()) == [
        "error.png", "paths_3d.png", "thrusters.png",
    ]  # fmt: skip
    assert not [p for p in (out / "station-keeping").iterdir() if "staging" in p.name]


def test_every_folder_is_locked_before_any_run(tmp_path: Path, capsys, monkeypatch):
    """A second scenario's folder held by another writer: refused (one line, status 2) before
    the first scenario's runs start, and nothing written for it either."""
    from odin_sim.common import atomic

    started = []
    monkeypatch.setattr(comparison, "_run_closed_loop", lambda *a: started.append(a))
    out = tmp_path / "out"
    (out / "paper-sine-noise").mkdir(parents=True)
    with atomic.output_lock(out / "paper-sine-noise"):
        argv = ["compare", "station-keeping", "paper-sine-noise", "-q", *SHORT, "--jobs", "1"]
        assert cli.main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "paper-sine-noise" in err[0] and "--out" in err[0], err
    assert started == []
    assert sorted(p.name for p in out.iterdir()) == ["paper-sine-noise"]
