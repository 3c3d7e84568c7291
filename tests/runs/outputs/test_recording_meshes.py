"""The recordings' meshes come from numba's cache folder once trimesh has read them.

- The stored arrays are trimesh's own (vertices, faces, vertex normals: equal, same dtypes),
  for both STL files, whether read from the cache or made afresh.
- A damaged cache file is replaced, not trusted.
- A new process that writes a recording with the arrays cached never imports trimesh.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from odin_sim.assets import HULL_MESH, POD_MESH
from odin_sim.runs.outputs import recording_meshes
from odin_sim.runs.outputs.recording_meshes import cache_path, mesh_arrays


def _trimesh(stl: Path) -> tuple[np.ndarray, ...]:
    """trimesh's own arrays, read here (not through the module under test)."""
    import trimesh

    mesh = trimesh.load_mesh(stl)
    return mesh.vertices, mesh.faces, mesh.vertex_normals


@pytest.mark.parametrize("stl", [HULL_MESH, POD_MESH], ids=["hull", "pod"])
def test_the_cached_arrays_are_trimeshs(tmp_path: Path, stl: Path) -> None:
    expected = _trimesh(stl)
    made = mesh_arrays(stl, tmp_path)  # made by trimesh, and stored
    assert cache_path(stl, tmp_path).is_file()
    mesh_arrays.cache_clear()
    read = mesh_arrays(stl, tmp_path)  # read from the stored file
    for name, want, got_made, got_read in zip(made._fields, expected, made, read,
                                              strict=True):  # fmt: skip
        assert got_read.dtype == want.dtype and got_made.dtype == want.dtype, name
        np.testing.assert_array_equal(got_made, want, err_msg=name)
        np.testing.assert_array_equal(got_read, want, err_msg=name)


def test_a_damaged_cache_file_is_made_again(tmp_path: Path) -> None:
    path = cache_path(POD_MESH, tmp_path)
    path.write_bytes(b"not an npz file")
    mesh_arrays.cache_clear()
    mesh = mesh_arrays(POD_MESH, tmp_path)
    np.testing.assert_array_equal(mesh.vertices, _trimesh(POD_MESH)[0])
    mesh_arrays.cache_clear()
    with np.load(path) as stored:
        np.testing.assert_array_equal(stored["faces"], _trimesh(POD_MESH)[1])


def test_a_recording_with_the_meshes_cached_does_not_import_trimesh(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from odin_sim.runs.outputs import recording\n"
        "from odin_sim.runs.loop.closed_loop import run\n"
        "from odin_sim.runs.config.scenario import load_scenario\n"
        "s = load_scenario('station-keeping', ['duration_s=2', 'current.window.start_s=0.5',\n"
        "    'current.window.end_s=1.5', 'current.window.ramp_s=0.1'])\n"
        "r = run(s, 'smc')\n"
        "info = recording.RecordingInfo(scenario=s.name, controller='smc', gains={}, seed=1,\n"
        "    version='test', thruster_positions_body=r.vehicle.thruster_positions,\n"
        "    thruster_directions_body=r.vehicle.thruster_directions,\n"
        "    recording_rate_hz=s.record_rate_hz)\n"
        f"recording.write_run_recording({str(tmp_path / 'smc.rrd')!r}, r.signals, info)\n"
        "print('trimesh' in sys.modules)\n"
    )
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=600)  # fmt: skip
    assert first.returncode == 0, first.stderr
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=600)  # fmt: skip
    assert second.returncode == 0, second.stderr
    assert second.stdout.split()[-1] == "False", second.stdout
    assert (tmp_path / "smc.rrd").stat().st_size > 0
    assert recording_meshes.MeshArrays._fields == ("vertices", "faces", "vertex_normals")
