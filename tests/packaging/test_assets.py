"""The committed model files: meshes as the script builds them, hydrostatics, trim, folder."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import trimesh

from odin_sim.assets import ASSETS_DIR, HULL_MESH, ODIN_XML, POD_MESH
from odin_sim.hydro.hull import hull_hydrostatics
from odin_sim.hydro.model import build_model
from odin_sim.hydro.params import HydroParams
from tools import build_meshes

A_M = 0.315  # horizontal semi-axis a [m] (paper: 0.63 m diameter)
C_M = 0.305  # vertical semi-axis c [m] (paper: 0.61 m diameter)
DRY_MASS_KG = 125.0  # paper


@pytest.mark.parametrize(
    ("make", "path"),
    [(build_meshes.hull_mesh, HULL_MESH), (build_meshes.pod_mesh, POD_MESH)],
    ids=["hull", "pod"],
)
def test_committed_mesh_is_what_the_script_builds(make, path) -> None:
    """The same geometry: vertices to 1 µm (float32 STL), volume and face count.

    Geometry, not bytes: another trimesh release may write the same mesh differently. If this
    fails after a change to tools/build_meshes.py, run ``python tools/build_meshes.py`` and
    commit the meshes (and check the MJCF's trim-ballast comment).
    """
    mesh = make()
    committed = trimesh.load(path, force="mesh", process=False)
    triangles = mesh.triangles.reshape(-1, 3)
    assert committed.triangles.shape == mesh.triangles.shape, f"{path} drifted"
    np.testing.assert_allclose(committed.triangles.reshape(-1, 3), triangles, atol=1e-6)
    assert committed.volume == pytest.approx(mesh.volume, rel=1e-6), f"{path} drifted"


def test_hull_is_the_paper_spheroid() -> None:
    """Every vertex on x²/a² + y²/a² + z²/c² = 1 (float32 precision), extents 2a, 2a, 2c."""
    mesh = trimesh.load(HULL_MESH, force="mesh")
    v = mesh.vertices
    level = (v[:, 0] ** 2 + v[:, 1] ** 2) / A_M**2 + v[:, 2] ** 2 / C_M**2
    np.testing.assert_allclose(level, 1.0, atol=1e-6)
    np.testing.assert_allclose(mesh.extents, [2 * A_M, 2 * A_M, 2 * C_M], rtol=1e-5)
    assert mesh.is_watertight and mesh.is_winding_consistent


def test_hull_volume_and_centre_of_buoyancy_against_the_spheroid() -> None:
    """V_mesh against 4/3·π·a²·c, CB at the origin.

    The mesh is a polyhedron inscribed in the spheroid, so V_mesh < V_spheroid, and the gap is
    bounded by the faces' sagitta: mapped to the unit sphere, each face lies within s_max of
    it, so 1 − V_mesh/V_spheroid ≤ 3 s_max (the shell of thickness s_max has relative volume
    ≤ 3 s_max). Measured: V_mesh = 0.126494 m³, V_spheroid = 0.126768 m³, 0.216 % smaller
    (bound 0.34 %); CB within 1e-17 m of the origin.
    """
    hydrostatics = hull_hydrostatics(HULL_MESH)
    spheroid = 4.0 / 3.0 * math.pi * A_M**2 * C_M
    deficit = 1.0 - hydrostatics.volume_m3 / spheroid

    mesh = trimesh.load(HULL_MESH, force="mesh")
    unit = mesh.vertices / np.array([A_M, A_M, C_M])
    corners = unit[mesh.faces]  # (F, 3, 3)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    plane_distance = np.abs(np.einsum("ij,ij->i", normals, corners[:, 0]))
    sagitta_max = float((1.0 - plane_distance).max())

    assert 0.0 < deficit <= 3.0 * sagitta_max
    assert np.linalg.norm(hydrostatics.center_of_buoyancy_m) < 1e-9
    np.testing.assert_allclose(build_model().center_of_buoyancy, 0.0, atol=1e-9)


def test_default_trim_ballast_is_neutral_for_the_mesh() -> None:
    """The MJCF's trim ballast (4.656 kg) = ρ V_mesh − 125 kg to 1e-3 kg."""
    spec = mujoco.MjSpec.from_file(str(ODIN_XML))
    ballast = spec.body("trim_ballast").mass
    assert spec.body("odin").mass == DRY_MASS_KG
    rho = HydroParams().water_density
    volume = float(trimesh.load(HULL_MESH, force="mesh").volume)
    assert ballast == pytest.approx(rho * volume - DRY_MASS_KG, abs=1e-3)
    vehicle = build_model()
    assert vehicle.buoyancy == pytest.approx(vehicle.weight, rel=1e-12)


def test_model_folder_is_complete() -> None:
    """Menagerie's folder check: model, scene, README, CHANGELOG and the meshes it uses."""
    for name in ("odin.xml", "scene.xml", "README.md", "CHANGELOG.md"):
        assert (ASSETS_DIR / name).is_file(), name
    model = mujoco.MjModel.from_xml_path(str(ODIN_XML))
    assert model.nmesh == 2


def test_hull_hydrostatics_agree_with_trimesh() -> None:
    """hydro.hull reads the STL itself (no trimesh at run time); trimesh is the cross-check."""
    hydrostatics = hull_hydrostatics(HULL_MESH)
    mesh = trimesh.load(HULL_MESH, force="mesh")
    assert hydrostatics.volume_m3 == pytest.approx(float(mesh.volume), rel=1e-12)
    assert np.allclose(hydrostatics.center_of_buoyancy_m, mesh.center_mass, atol=1e-12)


def test_an_open_hull_is_refused(tmp_path) -> None:
    mesh = trimesh.load(HULL_MESH, force="mesh")
    open_mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[1:], process=False)  # one hole
    path = tmp_path / "open_hull.stl"
    open_mesh.export(path)
    with pytest.raises(ValueError, match="not watertight"):
        hull_hydrostatics(path)


def test_a_file_that_is_not_binary_stl_is_refused(tmp_path) -> None:
    path = tmp_path / "hull.stl"
    path.write_text("solid hull\nendsolid hull\n")
    with pytest.raises(ValueError, match="not a binary STL file"):
        hull_hydrostatics(path)
