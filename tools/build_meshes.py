"""Build ODIN's hull and thruster-pod meshes with trimesh and write them to ``assets/meshes``.

Run ``python -m assets.build_meshes`` after changing a dimension here; the test
``tests/packaging/test_assets.py`` fails if the committed meshes differ from what this script makes.

Dimensions (University of Hawaii ODIN, as quoted by Putranti & Ismail):
- hull: oblate spheroid, 0.63 m horizontal and 0.61 m vertical diameter, centred on the
  body origin (the centre of buoyancy);
- thruster pod (an assumption, no drawing is public): cylinder of 0.05 m radius and 0.14 m
  length along its local z axis, the thrust direction, centred on the thruster site.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from odin_sim.assets import HULL_MESH, POD_MESH

HULL_HORIZONTAL_DIAMETER_M = 0.63
HULL_VERTICAL_DIAMETER_M = 0.61
HULL_SUBDIVISIONS = 4  # icosphere level: 5120 faces, volume 0.22 % below the spheroid's
POD_RADIUS_M = 0.05
POD_LENGTH_M = 0.14
POD_SECTIONS = 32


def hull_mesh() -> trimesh.Trimesh:
    """Closed, outward-oriented hull surface [m], centred on the body origin."""
    sphere = trimesh.creation.icosphere(subdivisions=HULL_SUBDIVISIONS, radius=1.0)
    scale = (
        np.array([HULL_HORIZONTAL_DIAMETER_M, HULL_HORIZONTAL_DIAMETER_M, HULL_VERTICAL_DIAMETER_M])
        / 2.0
    )
    sphere.apply_scale(scale)
    return sphere


def pod_mesh() -> trimesh.Trimesh:
    """Thruster pod [m]: a cylinder along +z, centred on its site."""
    return trimesh.creation.cylinder(
        radius=POD_RADIUS_M, height=POD_LENGTH_M, sections=POD_SECTIONS
    )


def write_meshes(hull_path: Path = HULL_MESH, pod_path: Path = POD_MESH) -> None:
    """Write both meshes as binary STL files."""
    hull_path.parent.mkdir(parents=True, exist_ok=True)
    hull_mesh().export(hull_path)
    pod_mesh().export(pod_path)


if __name__ == "__main__":
    write_meshes()
    print(f"wrote {HULL_MESH} and {POD_MESH}")
