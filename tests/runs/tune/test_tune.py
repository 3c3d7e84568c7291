"""``odin-sim tune`` on Dask clusters on 127.0.0.1: a tiny study completes and writes its files,
its best.toml runs through ``run --overrides``, a resumed study continues without repeating
trials, an interrupted one keeps its trials, bad files exit 2 and write nothing, and unstable
trials are recorded as failed while the study goes on.

The tuning: SMC's K on a 3 s station keeping, over twelve decades (log scale) with the thrust
limit lifted, so that the largest gains make MuJoCo blow up (sampler seed 262: its first
generation is K = 25, stable, and K = 6.3e11, unstable), on two seeds, in batches of two.
Every cluster started here is stopped here.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import optuna
import pyarrow.parquet as pq
import pytest

from odin_sim.runs import cli, stopping
from odin_sim.runs.config.campaign import load_campaign
from odin_sim.runs.config.tuning import TuningError, load_tuning
from odin_sim.runs.sweep import cluster as sweep_cli
from odin_sim.runs.tune import study as tune

TUNING = """
scenario = "station-keeping"
controller = "smc"
seeds = [1, 2]
aggregate = "worst"
trials = 4
batch = 2
sampler = "nsga2"
seed = 262
[set]
duration_s = 3.0
"current.window.start_s" = 1.0
"current.window.end_s" = 2.5
"current.window.ramp_s" = 0.2
"thrusters.max_thrust_N" = 1e12
[gains]
K = { low = 1.0, high = 1e12, scale = "log" }
[objectives]
force_rms_N = "minimize"
max_error_m = "minimize"
[constraints]
max_error_m = { le = 0.5 }
"""
SHORT = [
    "--set", "duration_s=3", "--set", "current.window.start_s=1",
    "--set", "current.window.end_s=2.5", "--set", "current.window.ramp_s=0.2",
    "--set", "thrusters.max_thrust_N=1e12",
]  # fmt: skip


@pytest.fixture(scope="module")
def tuning_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tuning") / "tiny.toml"
    path.write_text(TUNING)
    return path


@pytest.fixture(scope="module")
def scheduler():
    """A two-worker LocalCluster on 127.0.0.1 for the tests that pass --scheduler."""
    cluster, client = sweep_cli.start_local_cluster(2)
    try:
        yield cluster.scheduler_address
    finally:
        sweep_cli.close_cluster(client, cluster)


@pytest.fixture(scope="module")
def finished(tuning_file, tmp_path_factory) -> Path:
    """The study run once, start to end, by a LocalCluster of 2 workers it starts itself."""
    out = tmp_path_factory.mktemp("tune") / "out"
    assert cli.main(["tune", str(tuning_file), "--out", str(out), "--workers", "2", "-q"]) == 0
    return out


def rows(out: Path) -> list[dict]:
    return pq.read_table(out / "trials.parquet").to_pylist()


def params(out: Path) -> list[tuple[int, float, str]]:
    return [(r["trial"], r["gain.K"], r["state"]) for r in rows(out)]


def test_a_tiny_study_writes_its_files(finished: Path) -> None:
    names = {p.relative_to(finished).as_posix() for p in finished.rglob("*") if p.is_file()}
    assert names == {
        "study.sqlite3", "trials.parquet", "pareto.csv", "best.toml", "figures/pareto.png",
    }  # fmt: skip
    table = rows(finished)
    assert [r["trial"] for r in table] == [0, 1, 2, 3]
    ok = [r for r in table if r["state"] == "COMPLETE"]
    for r in ok:  # the aggregate is the worst seed's value, the constraint its violation
        seeds = [r["seed=1.force_rms_N"], r["seed=2.force_rms_N"]]
        assert r["objective.force_rms_N"] == max(seeds)
        worst = max(r["seed=1.max_error_m"], r["seed=2.max_error_m"])
        assert r["constraint.max_error_m"] == pytest.approx(worst - 0.5, abs=1e-12)
    front = [r for r in ok if r["pareto"]]
    assert front and all(r["feasible"] for r in front)
    with (finished / "pareto.csv").open() as f:
        assert len(f.read().splitlines()) == 1 + len(front)
    best = tomllib.loads((finished / "best.toml").read_text())
    chosen = min(front, key=lambda r: r["objective.force_rms_N"])
    assert best == {"controllers.smc.K": chosen["gain.K"]}


def test_unstable_trials_are_failed_with_their_message_and_the_study_goes_on(finished) -> None:
    table = rows(finished)
    failed = [r for r in table if r["state"] == "FAIL"]
    assert len(failed) >= 1 and len(table) == 4  # they count against the budget of 4
    assert table[1]["state"] == "FAIL"  # K = 6.3e11: MuJoCo blows up
    for r in failed:
        assert r["gain.K"] > 1e11
        assert "unstable" in r["message"] and r["message"].startswith("seed ")
        assert r["objective.force_rms_N"] is None and not r["pareto"]
    assert table[0]["state"] == "COMPLETE"
    assert any(r["state"] == "COMPLETE" and r["trial"] > failed[0]["trial"] for r in table)


def test_a_study_with_no_feasible_trial_says_why_and_what_it_did_not_write(
    scheduler, tmp_path, capsys
) -> None:
    # The tiny tuning's two stable trials of its first batch, under a bound no run can meet.
    path = tmp_path / "unmeetable.toml"
    path.write_text(TUNING.replace("trials = 4", "trials = 2").replace("le = 0.5", "le = 1e-9"))
    out = tmp_path / "out"
    argv = ["tune", str(path), "--out", str(out), "--scheduler", scheduler, "-q"]
    assert cli.main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1, err
    complete = [r for r in rows(out) if r["state"] == "COMPLETE"]
    assert complete and not any(r["feasible"] for r in complete)
    best = min(complete, key=lambda r: (r["objective.max_error_m"], r["trial"]))
    assert err[0] == (
        f"odin-sim: unmeetable: no trial of {len(complete)} met the constraints: "
        f"max_error_m <= 1e-09 m never met, best {best['objective.max_error_m']:.6g} m "
        f"(worst over the seeds, trial {best['trial']}); best.toml not written (pareto.csv "
        "has no row, see trials.parquet)"
    )
    assert not (out / "best.toml").exists()
    assert (out / "pareto.csv").read_text().count("\n") == 1  # its header only
    assert (out / "trials.parquet").is_file() and (out / "figures" / "pareto.png").is_file()


def test_a_study_with_a_choice_says_nothing_of_it(finished: Path, tuning_file, tmp_path, capsys):
    assert (finished / "best.toml").is_file()
    from odin_sim.runs.config.tuning import load_tuning
    from odin_sim.runs.tune.outputs import trial_rows, why_no_choice

    study = optuna.load_study(study_name=None, storage=f"sqlite:///{finished / 'study.sqlite3'}")
    tuning = load_tuning(tuning_file)
    assert why_no_choice(tuning, trial_rows(tuning, study)) is None


def test_best_toml_runs_through_run_overrides(finished: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    argv = ["run", "station-keeping", "-c", "smc", "--overrides", str(finished / "best.toml")]
    assert cli.main([*argv, *SHORT, "--seed", "1", "--out", str(out), "-q"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())["runs"]["smc"]
    chosen = next(r for r in rows(finished) if r["pareto"] and r["gain.K"] == tomllib.loads(
        (finished / "best.toml").read_text())["controllers.smc.K"])  # fmt: skip
    assert metrics["force_rms_N"] == pytest.approx(chosen["seed=1.force_rms_N"], rel=1e-9)


def test_a_resumed_study_continues_without_repeating_trials(
    tuning_file, finished, scheduler, tmp_path
) -> None:
    out = tmp_path / "out"
    base = ["tune", str(tuning_file), "--out", str(out), "--scheduler", scheduler, "-q"]
    assert cli.main([*base, "--trials", "2"]) == 0
    first = {t.number: t.datetime_start for t in _study(out).trials}
    assert sorted(first) == [0, 1]
    assert cli.main([*base, "--trials", "4", "--resume"]) == 0
    study = _study(out)
    assert {t.number: t.datetime_start for t in study.trials if t.number < 2} == first
    assert params(out) == params(finished)  # the same trials as one uninterrupted session
    # no gains asked twice (a sampler re-seeded as at the start would replay its draws; with one
    # gain NSGA-II mutates every child, so a repeat can only be a replay)
    assert len({k for _, k, _ in params(out)}) == 4
    assert cli.main([*base, "--resume"]) == 0  # budget spent: nothing more runs
    assert len(_study(out).trials) == 4


def test_an_interrupted_study_keeps_its_trials(
    tuning_file, finished, scheduler, tmp_path, monkeypatch
):
    out = tmp_path / "out"
    base = ["tune", str(tuning_file), "--out", str(out), "--scheduler", scheduler, "-q"]
    real, calls = tune.evaluate_batch, []

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:  # the reference, the first batch, then SIGTERM
            raise stopping.StopRequested(15)
        return real(*args, **kwargs)

    monkeypatch.setattr(tune, "evaluate_batch", interrupted)
    assert cli.main(base) == 143
    assert not (out / "trials.parquet").exists()
    states = [t.state.name for t in _study(out).trials]
    assert states[:2] in (
        ["COMPLETE", "FAIL"],
        ["FAIL", "COMPLETE"],
        ["COMPLETE"] * 2,
        ["FAIL"] * 2,
    )
    assert states[2:] == ["RUNNING", "RUNNING"]  # asked, never told: run again on resume
    monkeypatch.setattr(tune, "evaluate_batch", real)
    assert cli.main([*base, "--resume"]) == 0
    assert params(out) == params(finished)


def test_one_worker_gives_the_same_trials(tuning_file, finished, tmp_path) -> None:
    out = tmp_path / "out"
    assert cli.main(["tune", str(tuning_file), "--out", str(out), "--workers", "1", "-q"]) == 0
    a, b = rows(out), rows(finished)
    volatile = {"wall_time_s"}
    assert [{k: v for k, v in r.items() if k not in volatile} for r in a] == [
        {k: v for k, v in r.items() if k not in volatile} for r in b
    ]


def _study(out: Path) -> optuna.Study:
    return optuna.load_study(study_name="tiny", storage=tune.storage_url(out))


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ('controller = "smc"', 'controller = "smc"\nbogus = 1', "bogus"),
        (
            'K = { low = 1.0, high = 1e12, scale = "log" }',
            "zeta = { low = 1.0, high = 2.0 }",
            "gains.zeta",
        ),
        (
            'K = { low = 1.0, high = 1e12, scale = "log" }',
            "K = { low = 5.0, high = 2.0 }",
            "gains.K",
        ),
        (
            'K = { low = 1.0, high = 1e12, scale = "log" }',
            'K = { low = 0.0, high = 2.0, scale = "log" }',
            "gains.K.low",
        ),
        (
            'K = { low = 1.0, high = 1e12, scale = "log" }',
            'K = { low = 1.0, high = 2.0, scale = "cubic" }',
            "gains.K.scale",
        ),
        ('force_rms_N = "minimize"', 'force_rms = "minimize"', "objectives.force_rms"),
        ('force_rms_N = "minimize"', 'force_rms_N = "lower"', "objectives.force_rms_N"),
        ('sampler = "nsga2"', 'sampler = "grid"', "sampler"),
        ("trials = 4", "trials = 0", "trials"),
        ("seeds = [1, 2]", "seeds = [1, 1]", "seeds"),
        ('aggregate = "worst"', 'aggregate = "median"', "aggregate"),
        ("max_error_m = { le = 0.5 }", "max_error_m = { lt = 0.5 }", "constraints.max_error_m"),
        ('controller = "smc"', 'controller = "nope"', "controller"),
        ("duration_s = 3.0", "duration_s = -3.0", "scenario duration_s"),
        ('controller = "smc"', 'controller = "smc"\nchoose = "chattering"', "choose"),
    ],
)
def test_bad_tuning_files_exit_2_and_write_nothing(tmp_path, user_error, old, new, field) -> None:
    assert old in TUNING
    path = tmp_path / "bad.toml"
    path.write_text(TUNING.replace(old, new, 1))
    out = tmp_path / "out"
    line = user_error(["tune", str(path), "--out", str(out), "-q"], out)
    assert line.startswith(f"odin-sim: error: {path}: {field}: "), line


def test_the_tunings_own_keys_are_refused_in_its_set(tmp_path) -> None:
    path = tmp_path / "t.toml"
    path.write_text(TUNING.replace("duration_s = 3.0", "duration_s = 3.0\nseed = 4"))
    with pytest.raises(TuningError) as info:
        load_tuning(path, check_scenario=False)
    assert str(info.value) == (
        f"{path}: set.seed: is set by the tuning from 'seeds' (expected another scenario key)"
    )
    path.write_text(TUNING.replace("duration_s = 3.0", 'duration_s = 3.0\n"controllers.smc.K" = 2'))
    with pytest.raises(TuningError, match=r": set\.controllers\.smc\.K: set by the tuning itself"):
        load_tuning(path, check_scenario=False)


def test_resume_and_overwrite_mistakes_exit_2(tuning_file, finished, tmp_path, capsys) -> None:
    assert cli.main(["tune", str(tuning_file), "--out", str(tmp_path / "none"), "--resume"]) == 2
    assert not (tmp_path / "none").exists()
    assert cli.main(["tune", str(tuning_file), "--out", str(finished)]) == 2  # a study is there
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--resume" in err[0] and "--resume" in err[1]
    assert cli.main(["tune", "no-such-tuning"]) == 2


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("K = ", None),
        ('"controllers.smc.K" = { a = [{ b = 1 }] }', "controllers.smc.K.a"),
        ("", None),
    ],
)
def test_bad_overrides_files_exit_2(tmp_path, user_error, text, field) -> None:
    path = tmp_path / "o.toml"
    path.write_text(text)
    out = tmp_path / "out"
    argv = ["run", "station-keeping", "-c", "smc", "--overrides", str(path), "--out", str(out)]
    line = user_error([*argv, "-q"], out)
    prefix = f"odin-sim: error: {path}: " + (f"{field}: " if field else "")
    assert line.startswith(prefix), line


def test_a_campaign_takes_an_overrides_file_before_its_set(tmp_path) -> None:
    (tmp_path / "best.toml").write_text('"controllers.smc.K" = 3.5\nduration_s = 110.0\n')
    (tmp_path / "c.toml").write_text(
        'scenario = "station-keeping"\ncontrollers = ["smc"]\nseeds = [0]\n'
        'overrides = "best.toml"\n[set]\nduration_s = 100.0\n'
    )
    campaign = load_campaign(tmp_path / "c.toml")
    assert campaign.fixed == {"controllers.smc.K": 3.5, "duration_s": 100.0}
    task = next(campaign.tasks())
    assert "controllers.smc.K=3.5" in task.overrides and "duration_s=100.0" in task.overrides


def test_aggregates() -> None:
    assert tune.aggregate([1.0, 3.0], "mean", True) == 2.0
    assert tune.aggregate([1.0, 3.0], "worst", True) == 3.0
    assert tune.aggregate([1.0, 3.0], "worst", False) == 1.0
    assert math.isclose(tune.aggregate([0.1, 0.2, 0.3], "mean", False), 0.2)
