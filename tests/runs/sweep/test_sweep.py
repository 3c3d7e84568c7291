"""``odin-sim sweep`` on real Dask clusters on 127.0.0.1: the table is complete and the same
for 1 and 2 workers, after a worker is SIGKILLed mid-campaign, after an interruption and
``--resume``, and through ``--scheduler`` against a ``dask scheduler`` and two ``dask worker``
processes started here; bad campaign files exit 2 and write nothing.

The campaign: 2 controllers × 3 seeds × 2 grid values (12 runs) of a 30 s station keeping
with the constant current's direction sampled per seed (so the seed matters), about 0.2 s of
CPU each. Every process started here is stopped by its process id.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from odin_sim.runs import cli
from odin_sim.runs.config.campaign import load_campaign
from odin_sim.runs.sweep import cluster as sweep_cli
from odin_sim.runs.sweep.engine import (
    run_campaign,
    session_token,
    submit_task,
    take_row,
    task_key,
)
from odin_sim.runs.sweep.task import VOLATILE_COLUMNS
from odin_sim.runs.sweep.workers import (
    CLUSTER_CONFIG,
    TRIM_VARIABLE,
    differences,
    settings_here,
)

CAMPAIGN = """
description = "CI: 2 controllers x 3 seeds x 2 ramps"
scenario = "station-keeping"
controllers = ["stsmc", "region_stsmc"]
seeds = { start = 0, count = 3 }
seed = 5
[set]
duration_s = 30.0
"current.window.start_s" = 5.0
"current.window.end_s" = 25.0
[grid]
"current.window.ramp_s" = [0.5, 2.0]
[sample]
n = 1
"current.velocity_mps" = { direction = 0.0866 }
"""
RUNS = 12


def deterministic(table: pa.Table) -> pa.Table:
    """The table without the columns that depend on the machine and the moment."""
    return table.drop_columns([c for c in VOLATILE_COLUMNS if c in table.column_names])


def assert_same_table(table: pa.Table, reference: pa.Table) -> None:
    assert table.num_rows == RUNS
    assert len(set(table.column("run").to_pylist())) == RUNS
    assert table.column("index").to_pylist() == list(range(RUNS))
    a, b = deterministic(table), deterministic(reference)
    assert a.schema.equals(b.schema)
    for name in a.column_names:
        assert a.column(name).equals(b.column(name)), name
    assert a.equals(b)


def assert_campaign_settings(client) -> None:
    """Every worker runs with runs.sweep.workers' settings (no trim threshold, no profiler)."""
    settings = client.run(settings_here)
    assert settings
    assert {a: differences(s) for a, s in settings.items()} == {a: [] for a in settings}


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("campaign") / "ci.toml"
    path.write_text(CAMPAIGN)
    return path


@pytest.fixture(scope="module")
def reference(campaign_file: Path, tmp_path_factory, local_client) -> pa.Table:
    """The campaign on one worker: the table every other way of running it must equal."""
    out = tmp_path_factory.mktemp("one-worker") / "out"
    with local_client(1) as client:
        result = run_campaign(load_campaign(campaign_file), out, client, figures=False)
    table = pq.read_table(out / "runs.parquet")
    assert table.equals(result.table)
    assert set(table.column("status").to_pylist()) == {"ok"}
    assert not (out / "partial").exists()
    return table


def test_two_workers_give_the_complete_one_worker_table(
    campaign_file, reference, tmp_path, local_client
):
    out = tmp_path / "out"
    with local_client(2) as client:
        result = run_campaign(load_campaign(campaign_file), out, client)
    table = pq.read_table(out / "runs.parquet")
    assert_same_table(table, reference)
    assert len(set(table.column("worker").to_pylist())) == 2  # both workers ran some
    assert result.executed == RUNS and result.failed == 0
    summary = json.loads((out / "summary.json").read_text())
    assert [g["runs"] for g in summary["groups"]] == [3, 3, 3, 3]
    assert {p.name for p in (out / "figures").iterdir()} >= {"pareto.png", "box_max_error_m.png"}
    # the seed matters: the sampled direction differs between seeds
    seeds = {tuple(v) for v in table.column("current.velocity_mps").to_pylist()}
    assert len(seeds) == 3


def test_a_worker_killed_mid_campaign_loses_and_duplicates_nothing(
    campaign_file, reference, tmp_path, monkeypatch, local_client
):
    out = tmp_path / "out"
    monkeypatch.setenv(TRIM_VARIABLE, "65536")  # as a nanny of Dask's defaults leaves it here
    with local_client(2) as client:
        assert_campaign_settings(client)
        pids = client.run(os.getpid)
        victim = sorted(pids.values())[0]
        killed: list[int] = []

        def kill_one(_row) -> None:
            if not killed:  # at the first row: the other runs are in flight or queued
                os.kill(victim, signal.SIGKILL)
                killed.append(victim)

        result = run_campaign(
            load_campaign(campaign_file), out, client, on_row=kill_one, figures=False
        )
        assert killed
        assert victim not in client.run(os.getpid).values()  # its nanny started a new one
        assert_campaign_settings(client)  # the new one too
    assert_same_table(pq.read_table(out / "runs.parquet"), reference)
    assert result.executed == RUNS


@pytest.mark.parametrize("rows_before", [1, 5])
def test_resume_after_an_interruption_runs_only_the_missing_rows(
    rows_before, campaign_file, reference, tmp_path, local_client
):
    """Interrupted after ``rows_before`` rows, with the other runs in flight (then cancelled),
    and resumed at once on the same cluster: the resumed runs are not cancelled with them."""
    out = tmp_path / "out"
    campaign = load_campaign(campaign_file)
    seen: list[object] = []

    def interrupt(row) -> None:
        seen.append(row["run"])
        if len(seen) == rows_before:
            raise KeyboardInterrupt

    with local_client(2) as client:
        # rows are buffered (no flush before the end): the interruption itself must save them
        with pytest.raises(KeyboardInterrupt):
            run_campaign(
                campaign,
                out,
                client,
                on_row=interrupt,
                flush_rows=10**6,
                flush_interval_s=1e9,
            )
        assert not (out / "runs.parquet").exists()
        assert (out / "partial" / "manifest.json").is_file()
        result = run_campaign(campaign, out, client, resume=True, figures=False)
    assert result.reused == rows_before
    assert result.executed == result.submitted == RUNS - rows_before
    assert_same_table(pq.read_table(out / "runs.parquet"), reference)
    assert not (out / "partial").exists()


def test_runs_cancelled_and_resubmitted_at_once_by_a_new_session_finish(
    campaign_file, local_client
):
    """What a resume does to the runs an interruption cancelled, without the time in between:
    each is submitted again at once under the next session's key. (Under the same key, Dask
    hands back the cancelled future, and the run would be stored as an error row.)"""
    from distributed import as_completed, wait

    campaign = load_campaign(campaign_file)
    tasks = list(campaign.tasks())[:8]
    with local_client(2) as client:
        first = session_token()
        futures = [
            submit_task(client, t, task_key("run", campaign.sha256, first, t.index)) for t in tasks
        ]
        wait(futures, return_when="FIRST_COMPLETED")
        for future in futures:
            future.cancel()
        second = session_token()
        assert second != first
        again = {
            submit_task(client, t, task_key("run", campaign.sha256, second, t.index)): t
            for t in tasks
        }
        rows = [take_row(future, again[future]) for future in as_completed(list(again))]
    assert sorted(r["index"] for r in rows) == [t.index for t in tasks]
    assert {r["status"] for r in rows} == {"ok"}, {r["message"] for r in rows}


def descendants(pid: int) -> list[psutil.Process]:
    with contextlib.suppress(psutil.Error):
        return psutil.Process(pid).children(recursive=True)
    return []


def stop(processes) -> None:
    """SIGKILL the given processes (by pid) and reap them."""
    for p in processes:
        with contextlib.suppress(psutil.Error, ProcessLookupError):
            p.kill()
    for p in processes:
        with contextlib.suppress(Exception):
            p.wait(timeout=10)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_an_interrupted_client_leaves_a_resumable_partial_campaign(
    signum, campaign_file, reference, tmp_path
):
    out = tmp_path / "out"
    argv = [
        sys.executable,
        "-m",
        "odin_sim.runs.cli",
        "sweep",
        str(campaign_file),
        "--out",
        str(out),
        "--workers",
        "2",
        "-q",
    ]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    children: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 120
        while not list((out / "partial" / "parts").glob("part-*.parquet")):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        children = descendants(process.pid)
        process.send_signal(signum)
        _, err = process.communicate(timeout=60)
        if signum == signal.SIGKILL:  # no clean-up at all: the parts on disk are what is left
            assert process.returncode == -signal.SIGKILL
        else:
            assert process.returncode == 128 + signum, err
            assert "interrupted (SIGTERM)" in err and "--resume" in err
        assert not (out / "runs.parquet").exists()
        _gone, alive = psutil.wait_procs(children, timeout=15)
        assert not alive, f"worker processes left running: {alive}"
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        stop(children)

    # a changed campaign file is refused for resume, with a message, and nothing changes
    parts = sorted(p.name for p in (out / "partial" / "parts").iterdir())
    changed = campaign_file.with_name("changed.toml")
    changed.write_text(CAMPAIGN.replace("seed = 5", "seed = 6"))
    os.replace(campaign_file, campaign_file.with_name("original.toml"))
    os.replace(changed, campaign_file)
    try:
        assert cli.main(["sweep", str(campaign_file), "--out", str(out), "--resume", "-q"]) == 2
    finally:
        os.replace(campaign_file.with_name("original.toml"), campaign_file)
    assert sorted(p.name for p in (out / "partial" / "parts").iterdir()) == parts

    assert (
        cli.main(
            ["sweep", str(campaign_file), "--out", str(out), "--resume", "--workers", "2", "-q"]
        )
        == 0
    )
    info = json.loads((out / "campaign.json").read_text())
    assert 0 < info["reused_from_partial"] < RUNS
    assert info["submitted_this_session"] == RUNS - info["reused_from_partial"]
    assert_same_table(pq.read_table(out / "runs.parquet"), reference)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_command() -> list[str]:
    dask = Path(sys.executable).with_name("dask")
    return [str(dask)] if dask.is_file() else [sys.executable, "-m", "dask"]


def test_an_existing_dask_cluster_gives_the_same_table(campaign_file, reference, tmp_path, capsys):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = open(tmp_path / "dask.log", "w")  # closed in finally
    started: list[subprocess.Popen] = []
    try:
        started.append(
            subprocess.Popen(
                [
                    *dask_command(),
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(port),
                    "--no-dashboard",
                    "--preload",
                    "odin_sim.runs.sweep.workers",
                ],
                stdout=logs,
                stderr=logs,
            )
        )
        for _ in range(2):
            started.append(
                subprocess.Popen(
                    [
                        *dask_command(),
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--host",
                        "127.0.0.1",
                        "--no-dashboard",
                        "--preload-nanny",  # as README starts them
                        "odin_sim.runs.sweep.workers",
                    ],
                    stdout=logs,
                    stderr=logs,
                    env={**os.environ, TRIM_VARIABLE: "65536"},  # a shell that sets it
                )
            )
        from distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            assert_campaign_settings(client)
        out = tmp_path / "out"
        assert (
            cli.main(["sweep", str(campaign_file), "--out", str(out), "--scheduler", address, "-q"])
            == 0
        )
        assert "cluster settings" not in capsys.readouterr().err  # no note: all are set
        table = pq.read_table(out / "runs.parquet")
        assert_same_table(table, reference)
        assert len(set(table.column("worker").to_pylist())) == 2
    finally:
        workers = [c for p in started for c in descendants(p.pid)]  # the nannies' workers
        for p in started:
            p.kill()
        for p in started:
            p.wait(timeout=30)
        stop(workers)
        logs.close()


class FakeClient:
    """``client.run(settings_here)`` of a cluster whose workers report ``settings``."""

    def __init__(self, settings: dict[str, dict[str, object]]):
        self.settings = settings

    def run(self, function):
        assert function is settings_here
        return self.settings


def test_the_settings_note_names_what_differs_on_which_workers() -> None:
    import dask
    import distributed  # noqa: F401  (its defaults: Dask's own configuration)

    campaign = {TRIM_VARIABLE: None} | {
        k: v for k, v in CLUSTER_CONFIG.items() if not k.endswith(TRIM_VARIABLE)
    }
    defaults = {key: dask.config.get(key) for key in campaign if key != TRIM_VARIABLE}
    defaults[TRIM_VARIABLE] = str(
        dask.config.get("distributed.nanny.pre-spawn-environ")[TRIM_VARIABLE]
    )
    assert differences(campaign) == []
    assert f"{TRIM_VARIABLE}=65536" in differences(defaults)
    assert "distributed.worker.profile.enabled=True" in differences(defaults)
    assert differences({**campaign, "distributed.admin.tick.interval": "1000ms"}) == []
    assert sweep_cli.settings_note(FakeClient({"a": campaign, "b": campaign})) is None
    note = sweep_cli.settings_note(FakeClient({"a": campaign, "b": defaults}))
    assert note is not None and "1 of 2 workers" in note and f"{TRIM_VARIABLE}=65536" in note
    assert "--preload-nanny odin_sim.runs.sweep.workers" in note


def test_bad_campaign_files_exit_2_and_write_nothing(tmp_path: Path, user_error, monkeypatch):
    def no_cluster(*_args, **_kwargs):
        raise AssertionError("a cluster started although the input was invalid")

    monkeypatch.setattr(sweep_cli, "start_local_cluster", no_cluster)
    monkeypatch.setattr(sweep_cli, "connect", no_cluster)
    cases = [
        (
            CAMPAIGN.replace('"stsmc", "region_stsmc"', '"stsmc", "nope"'),
            [],
            "bad.toml: controllers: unknown controller 'nope' (expected one of: smc",
        ),
        (CAMPAIGN.replace("count = 3", "count = -3"), [], "bad.toml: seeds.count"),
        (
            CAMPAIGN.replace("[0.5, 2.0]", "[0.5, -2.0]"),
            [],
            "bad.toml: grid.current.window.ramp_s: gives an invalid scenario",
        ),
        (
            CAMPAIGN.replace("duration_s = 30.0", "duration_s = 30.0\nbogus.key = 1"),
            [],
            "bad.toml: set.bogus: gives an invalid scenario",
        ),
        (
            CAMPAIGN.replace("{ direction = 0.0866 }", "{ direction = -1 }"),
            [],
            "bad.toml: sample.current.velocity_mps.direction: expected a norm >= 0",
        ),
        (CAMPAIGN + "oops = 1\n", [], "bad.toml: sample.oops: expected"),
        (CAMPAIGN.replace("[grid]", "[grid"), [], "bad.toml: invalid TOML"),
        (CAMPAIGN, ["--workers", "0"], "--workers: expected an integer >= 1"),
        (CAMPAIGN, ["--record", "worst"], "--record 'worst': expected worst=N,best=N"),
        (CAMPAIGN, ["--resume"], "holds no partial campaign"),
    ]
    for text, extra, message in cases:
        (tmp_path / "bad.toml").write_text(text)
        before = sorted(p.name for p in tmp_path.iterdir())
        out = tmp_path / "out"
        line = user_error(["sweep", str(tmp_path / "bad.toml"), "--out", str(out), *extra], out)
        assert message in line, line
        assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert "unknown campaign" in user_error(["sweep", "no-such-campaign"])


def test_record_reruns_the_worst_and_best_run_of_each_controller(
    campaign_file, reference, tmp_path
):
    from odin_sim.runs.sweep.record import record_runs

    written = record_runs(
        load_campaign(campaign_file), reference, tmp_path, {"worst": 1, "best": 1}
    )
    rows = reference.to_pylist()
    expected = set()
    for controller in ("stsmc", "region_stsmc"):
        mine = sorted(
            (r["metrics.max_error_m"], r["index"]) for r in rows if r["controller"] == controller
        )
        expected |= {f"{controller}-best-{mine[0][1]}.rrd", f"{controller}-worst-{mine[-1][1]}.rrd"}
    assert {p.name for p in written} == expected
    assert all(p.stat().st_size > 10_000 for p in written)


def test_second_writer_to_one_folder_is_refused(tmp_path: Path, user_error) -> None:
    """One writer per output folder: a held lock makes a sweep exit 2 before any cluster."""
    from odin_sim.common import atomic

    (tmp_path / "camp.toml").write_text(CAMPAIGN)
    out = tmp_path / "out"
    out.mkdir()
    with atomic.output_lock(out):
        line = user_error(["sweep", str(tmp_path / "camp.toml"), "--out", str(out), "-q"])
    assert "another --out" in line, line
    assert sorted(p.name for p in out.iterdir()) == []  # nothing written, the lock file gone
