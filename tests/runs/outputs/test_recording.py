"""Rerun recordings: contents read back from the file, validity, atomic writes, Euler angles."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from odin_sim.assets import ODIN_XML
from odin_sim.common.frames import quat_xyzw_from_euler
from odin_sim.runs.outputs import recording
from odin_sim.runs.outputs.recording import (
    APPLICATION_ID,
    PLOT_SIGNALS,
    TIMELINE,
    RecordingInfo,
    downsample_indices,
    write_comparison_recording,
    write_run_recording,
)
from odin_sim.runs.signals import RunSignals

CONTROLLERS = ("smc", "sta", "rbsta", "fuzzy")
RUN_ENTITIES = {
    "/world/vehicle",
    "/world/vehicle/hull",
    "/world/vehicle/pods",
    "/world/vehicle/thrust",
    "/world/desired_path",
    "/world/trajectory",
    "/world/region",
    "/info",
} | {f"/plots/{s}" for s in PLOT_SIGNALS}
TEMPORAL_RUN_ENTITIES = {"/world/vehicle", "/world/vehicle/thrust", "/world/region"} | {
    f"/plots/{s}" for s in PLOT_SIGNALS
}


@pytest.fixture(autouse=True)
def _strict_rerun():
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


@pytest.fixture(scope="module")
def thrusters() -> tuple[np.ndarray, np.ndarray]:
    """(8, 3) positions [m] and (8, 3) thrust directions of the sites in assets/odin.xml."""
    model = mujoco.MjModel.from_xml_path(str(ODIN_XML))
    ids = [model.site(f"thruster{i}").id for i in range(1, 9)]
    directions = np.empty((8, 3))
    for row, site in enumerate(ids):
        mat = np.empty(9)
        mujoco.mju_quat2Mat(mat, model.site_quat[site])
        directions[row] = mat.reshape(3, 3)[:, 2]
    return model.site_pos[ids].copy(), directions


def helix_signals(duration_s: float = 2.0, rate_hz: float = 1000.0, radius_m: float = 0.3):
    """Synthetic run: helix of radius 1 m, climbing 0.1 m/s, sinusoidal thrusts."""
    t = np.linspace(0.0, duration_s, round(duration_s * rate_hz) + 1)
    n = t.size
    eta = np.zeros((n, 6))
    eta[:, 0], eta[:, 1], eta[:, 2] = np.cos(0.5 * t), np.sin(0.5 * t), 0.1 * t
    eta[:, 3], eta[:, 4], eta[:, 5] = 0.05 * np.sin(t), 0.02 * np.cos(t), 0.5 * t + np.pi / 2
    p_d = np.column_stack([np.cos(0.5 * t), np.sin(0.5 * t), 0.1 * t]) + 0.02 * np.exp(-t)[:, None]
    thrust = 20.0 * np.sin(2 * np.pi * 0.5 * t[:, None] + np.arange(8) * np.pi / 4)
    wrench = np.column_stack([np.sin(t + k) for k in range(6)])
    return RunSignals(
        time_s=t,
        eta=eta,
        nu=np.zeros((n, 6)),
        position_desired=p_d,
        position_error=eta[:, :3] - p_d,
        wrench_command=wrench,
        wrench_realized=0.9 * wrench,
        thrust_command=thrust,
        thrust=0.95 * thrust,
        current=np.tile([0.1, 0.0, 0.0], (n, 1)),
        sliding=np.cos(np.outer(t, np.arange(1, 7))),
        region_radius_m=radius_m,
        perturbation_window_s=(np.nan, np.nan),
    )


def make_info(thrusters, controller: str = "rbsta") -> RecordingInfo:
    positions, directions = thrusters
    return RecordingInfo(
        scenario="helix",
        controller=controller,
        gains={"k1": 2.0, "lambda": [1.0, 1.0, 1.0, 0.5, 0.5, 0.5]},
        seed=7,
        version="0.1.0",
        thruster_positions_body=positions,
        thruster_directions_body=directions,
        region_shape="sphere",
        region_size_m=0.3,
    )


def temporal_rows(path: Path) -> dict[str, int]:
    """Rows on the sim_time timeline per entity path."""
    rows: dict[str, int] = {}
    for chunk in RrdReader(path).store().stream():
        if not chunk.is_static and TIMELINE in chunk.timeline_names:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def chunk_column(path: Path, entity: str, column: str) -> list:
    values: list = []
    for chunk in RrdReader(path).store().stream():
        if chunk.entity_path == entity:
            batch = chunk.to_record_batch()
            if column in batch.schema.names:
                values += batch.column(column).to_pylist()
    return values


def properties(path: Path) -> dict[str, object]:
    found: dict[str, object] = {}
    for chunk in RrdReader(path).store().stream():
        if chunk.entity_path.startswith("/__properties"):
            for name, value in chunk.to_record_batch().to_pydict().items():
                found[f"{chunk.entity_path}:{name}"] = value[0]
    return found


def test_downsample_by_stride():
    signals = helix_signals(2.0, 1000.0)
    assert np.array_equal(downsample_indices(signals, 50.0), np.arange(0, 2001, 20))
    assert downsample_indices(signals, 5000.0).size == 2001  # never upsampled


def test_run_recording_contents(tmp_path, thrusters):
    signals, info = helix_signals(), make_info(thrusters)
    path = tmp_path / "run.rrd"
    write_run_recording(path, signals, info)

    reader = RrdReader(path)
    [store_entry] = reader.recordings()
    assert store_entry.application_id == APPLICATION_ID
    assert len(reader.blueprints()) == 1
    assert set(reader.store().schema().entity_paths()) == RUN_ENTITIES
    n_rows = 101  # 2001 rows at 1 kHz, every 20th
    assert temporal_rows(path) == dict.fromkeys(TEMPORAL_RUN_ENTITIES, n_rows)
    assert sorted(os.listdir(tmp_path)) == ["run.rrd"]

    # The pose arrives as translation and x-y-z-w quaternion of every 20th row.
    translation = np.array(chunk_column(path, "/world/vehicle", "Transform3D:translation"))
    assert np.allclose(translation[:, 0], signals.eta[::20, :3], atol=1e-6)
    quaternion = np.array(chunk_column(path, "/world/vehicle", "Transform3D:quaternion"))
    assert np.allclose(quaternion[:, 0], quat_xyzw_from_euler(signals.eta[::20, 3:]), atol=1e-6)
    # Eight arrows per row: direction * thrust * 0.01 m/N.
    vectors = chunk_column(path, "/world/vehicle/thrust", "Arrows3D:vectors")
    assert len(vectors) == n_rows and all(len(v) == 8 for v in vectors)
    expected = signals.thrust[200, :, None] * thrusters[1] * info.arrow_scale
    assert np.allclose(np.array(vectors[10]), expected, atol=1e-6)
    assert np.array(chunk_column(path, "/plots/thrust", "Scalars:scalars")).shape == (n_rows, 8)

    props = properties(path)
    assert props["/__properties/run:scenario"] == ["helix"]
    assert props["/__properties/run:controller"] == ["rbsta"]
    assert props["/__properties/run:seed"] == [7]
    assert props["/__properties/gains:lambda"] == [1.0, 1.0, 1.0, 0.5, 0.5, 0.5]
    assert props["/__properties:RecordingInfo:name"] == ["helix: rbsta"]


def test_point_controller_has_no_region(tmp_path, thrusters):
    path = tmp_path / "run.rrd"
    write_run_recording(path, helix_signals(radius_m=np.nan), make_info(thrusters, "smc"))
    assert "/world/region" not in RrdReader(path).store().schema().entity_paths()


def test_each_recording_has_its_own_id(tmp_path, thrusters):
    signals, info = helix_signals(0.5), make_info(thrusters)
    ids = set()
    for name in ("a.rrd", "b.rrd"):
        write_run_recording(tmp_path / name, signals, info)
        ids.add(RrdReader(tmp_path / name).recordings()[0].recording_id)
    assert len(ids) == 2


def test_rerun_cli_verifies_the_file(tmp_path, thrusters):
    path = tmp_path / "run.rrd"
    write_run_recording(path, helix_signals(), make_info(thrusters))
    env = dict(
        os.environ, XDG_CONFIG_HOME=str(tmp_path / "cfg"), XDG_DATA_HOME=str(tmp_path / "data")
    )
    rerun_cli = Path(sys.executable).parent / "rerun"
    done = subprocess.run(
        [str(rerun_cli), "rrd", "verify", str(path)], env=env, capture_output=True, timeout=60
    )
    assert done.returncode == 0, done.stderr.decode()


def test_comparison_holds_every_controller(tmp_path, thrusters):
    runs = {}
    for k, name in enumerate(CONTROLLERS):
        radius = 0.3 if name == "rbsta" else np.nan
        runs[name] = (helix_signals(1.0 + 0.5 * k, radius_m=radius), make_info(thrusters, name))
    path = tmp_path / "comparison.rrd"
    write_comparison_recording(path, runs)

    entities = set(RrdReader(path).store().schema().entity_paths())
    rows = temporal_rows(path)
    for k, name in enumerate(CONTROLLERS):
        n_rows = round((1.0 + 0.5 * k) * 50) + 1
        assert f"/world/{name}/vehicle/hull" in entities
        assert f"/world/{name}/desired_path" in entities
        assert rows[f"/world/{name}/vehicle"] == n_rows
        assert rows[f"/world/{name}/vehicle/thrust"] == n_rows
        for signal in PLOT_SIGNALS:
            assert rows[f"/plots/{signal}/{name}"] == n_rows
    assert {e for e in entities if e.endswith("/region")} == {"/world/rbsta/region"}
    assert properties(path)["/__properties/run_sta:controller"] == ["sta"]


def test_bad_signals_leave_nothing(tmp_path, thrusters):
    good = helix_signals()
    bad = replace(good, thrust=good.thrust[:-1])
    with pytest.raises(ValueError, match="thrust"):
        write_run_recording(tmp_path / "run.rrd", bad, make_info(thrusters))
    with pytest.raises(ValueError, match="thruster_positions_body"):
        info = replace(make_info(thrusters), thruster_positions_body=np.zeros((7, 3)))
        write_run_recording(tmp_path / "run.rrd", good, info)
    with pytest.raises(ValueError, match="controller key"):
        write_comparison_recording(tmp_path / "cmp.rrd", {"a/b": (good, make_info(thrusters))})
    assert os.listdir(tmp_path) == []


def test_failure_mid_write_leaves_no_temporary_and_keeps_old_file(tmp_path, thrusters, monkeypatch):
    signals, info = helix_signals(), make_info(thrusters)
    path = tmp_path / "run.rrd"
    write_run_recording(path, signals, info)
    before = path.read_bytes()

    seen: list[list[str]] = []

    def fail(*args, **kwargs):
        seen.append(os.listdir(tmp_path))  # the temporary file exists by now
        raise RuntimeError("disk full")

    monkeypatch.setattr(recording, "_log_plots", fail)
    with pytest.raises(RuntimeError, match="disk full"):
        write_run_recording(path, signals, info)
    assert len(seen[0]) == 2  # run.rrd and the temporary file
    assert os.listdir(tmp_path) == ["run.rrd"]
    assert path.read_bytes() == before

    with pytest.raises(RuntimeError):
        write_run_recording(tmp_path / "other.rrd", signals, info)
    assert os.listdir(tmp_path) == ["run.rrd"]


def test_300_s_run_at_1_khz_is_downsampled_to_the_recording_rate(tmp_path, thrusters):
    """A paper-length run keeps one row in 20 (50 Hz of 1 kHz); speed is the benchmark's job."""
    signals = helix_signals(300.0, 1000.0)
    assert signals.n_samples == 300_001
    write_run_recording(tmp_path / "long.rrd", signals, make_info(thrusters))
    assert temporal_rows(tmp_path / "long.rrd")["/world/vehicle"] == 15_001
