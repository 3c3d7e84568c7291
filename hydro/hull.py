"""Hydrostatics of the hull mesh: displaced volume and centre of buoyancy.

Read straight from the binary STL that ``assets/build_meshes.py`` writes with trimesh, with the
divergence theorem: each triangle (a, b, c) and the origin span a tetrahedron of signed volume
a·(b × c)/6 and centroid (a + b + c)/4; their sums are the closed surface's volume and first
moment. Why not trimesh here: importing it costs about half a second and 60 MB in every
process that builds a vehicle (each worker of ``odin-sim compare``);
``tests/packaging/test_assets.py`` checks these numbers against trimesh's and against the
spheroid's closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from odin_sim.assets import HULL_MESH

_STL_HEADER_BYTES = 80
_STL_RECORD = np.dtype(
    [("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")]
)  # 50 bytes per triangle


@dataclass(frozen=True)
class HullHydrostatics:
    """Displaced volume [m^3] and centre of buoyancy [m] (body frame) of a closed hull mesh.

    Attributes
    ----------
    volume_m3 : float
        Displaced volume V [m³], > 0.
    center_of_buoyancy_m : tuple[float, float, float]
        The volume's centroid r_b [m] in B (the mesh's frame).
    """

    volume_m3: float
    center_of_buoyancy_m: tuple[float, float, float]


def read_binary_stl(path: Path) -> np.ndarray:
    """Triangles (n, 3, 3) [m] of a binary STL file.

    Parameters
    ----------
    path : Path
        The file; its coordinates are taken as metres.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Triangle k's three vertices [m], float64, in the file's order (its normals ignored).

    Raises
    ------
    ValueError
        If the file is not a binary STL (its size does not match its triangle count).
    """
    data = Path(path).read_bytes()
    if len(data) < _STL_HEADER_BYTES + 4:
        raise ValueError(f"{path}: not a binary STL file (only {len(data)} bytes)")
    count = int(np.frombuffer(data, "<u4", count=1, offset=_STL_HEADER_BYTES)[0])
    expected = _STL_HEADER_BYTES + 4 + count * _STL_RECORD.itemsize
    if len(data) != expected:
        raise ValueError(
            f"{path}: not a binary STL file ({len(data)} bytes, {count} triangles need {expected})"
        )
    records = np.frombuffer(data, _STL_RECORD, count=count, offset=_STL_HEADER_BYTES + 4)
    return records["vertices"].astype(np.float64)


def is_closed_surface(triangles: np.ndarray) -> bool:
    """True if every edge is shared by exactly two triangles that traverse it oppositely.

    Parameters
    ----------
    triangles : ndarray, shape (n, 3, 3)
        Vertices [m]; vertices are matched exactly (bit-equal coordinates).

    Returns
    -------
    bool
        Whether the mesh is closed and consistently oriented (no degenerate triangle).
    """
    vertices, index = np.unique(triangles.reshape(-1, 3), axis=0, return_inverse=True)
    faces = index.reshape(-1, 3)
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    if np.any(directed[:, 0] == directed[:, 1]):
        return False  # a degenerate triangle
    keys = directed[:, 0] * len(vertices) + directed[:, 1]
    reverse = directed[:, 1] * len(vertices) + directed[:, 0]
    unique_keys, counts = np.unique(keys, return_counts=True)
    return bool(np.all(counts == 1) and np.array_equal(np.sort(reverse), unique_keys))


@lru_cache(maxsize=8)
def hull_hydrostatics(mesh_path: Path = HULL_MESH) -> HullHydrostatics:
    """Volume and centroid of the fully submerged hull mesh at ``mesh_path``.

    Parameters
    ----------
    mesh_path : Path
        A binary STL [m] (default: the package's hull mesh).

    Returns
    -------
    HullHydrostatics
        V [m³] and r_b [m] by the divergence theorem (signed tetrahedra from the origin);
        cached per path.

    Raises
    ------
    ValueError
        If the mesh is not a closed surface (its volume would be meaningless), or its volume is
        not positive (triangles facing inwards).
    """
    triangles = read_binary_stl(mesh_path)
    if not is_closed_surface(triangles):
        raise ValueError(f"{mesh_path}: hull mesh is not watertight; its volume is undefined")
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    signed = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(signed.sum())
    if not volume > 0:
        raise ValueError(
            f"{mesh_path}: hull mesh volume: expected a positive displaced volume [m^3], got "
            f"{volume!r} (inward-facing triangles?)"
        )
    center = (signed[:, None] * (a + b + c) / 4.0).sum(axis=0) / volume
    return HullHydrostatics(volume, (float(center[0]), float(center[1]), float(center[2])))
