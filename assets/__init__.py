"""Paths to the ODIN model files that ship with the package (MJCF and meshes)."""

from pathlib import Path

ASSETS_DIR: Path = Path(__file__).resolve().parent
"""Folder holding ``odin.xml``, ``scene.xml`` and ``meshes/``."""

ODIN_XML: Path = ASSETS_DIR / "odin.xml"
"""The ODIN vehicle model (MJCF)."""

SCENE_XML: Path = ASSETS_DIR / "scene.xml"
"""ODIN with light and sea floor, for viewing in MuJoCo's viewer."""

MESH_DIR: Path = ASSETS_DIR / "meshes"
HULL_MESH: Path = MESH_DIR / "hull.stl"
POD_MESH: Path = MESH_DIR / "thruster_pod.stl"
