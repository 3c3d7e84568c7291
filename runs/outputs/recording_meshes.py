"""The hull's and the thruster pod's triangle meshes as the recordings draw them.

They are trimesh's reading of the STL files (``trimesh.load_mesh``: vertices merged, faces,
and trimesh's vertex normals), the same arrays every time for the same file. Importing trimesh
costs about 0.7 s of CPU (it imports scipy.spatial), in every command that writes a recording;
so the arrays are kept on disk after the first time, as ``mesh-<stem>-<digest>.npz`` in numba's
cache folder (``common.numba_cache``), the digest being that of the STL's bytes and trimesh's
version: another mesh file or another trimesh gives another file. A missing, unreadable or
unwritable cache only means trimesh reads the STL here.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from odin_sim.common.atomic import atomic_path


class MeshArrays(NamedTuple):
    """A triangle mesh: vertices (n, 3) [m], faces (m, 3) indices, vertex normals (n, 3).

    Attributes
    ----------
    vertices : numpy.ndarray
        (n, 3) vertex positions [m] in the mesh's frame.
    faces : numpy.ndarray
        (m, 3) vertex indices of each triangle.
    vertex_normals : numpy.ndarray
        (n, 3) unit normals [-].
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_normals: np.ndarray


def cache_path(path: Path, cache_dir: Path | None = None) -> Path | None:
    """Where the arrays of the STL ``path`` are kept (None: no cache folder is set).

    Parameters
    ----------
    path : Path
        The STL file (read, for its digest).
    cache_dir : Path or None
        The folder; None: numba's cache folder.

    Returns
    -------
    Path or None
        ``mesh-<stem>-<digest>.npz``, the digest over the file's bytes and trimesh's version.
    """
    folder = cache_dir if cache_dir is not None else numba.config.CACHE_DIR
    if not folder:
        return None
    digest = hashlib.sha256(Path(path).read_bytes())
    digest.update(f"trimesh {metadata.version('trimesh')}".encode())
    return Path(folder) / f"mesh-{Path(path).stem}-{digest.hexdigest()[:16]}.npz"


@functools.cache
def mesh_arrays(path: Path, cache_dir: Path | None = None) -> MeshArrays:
    """The mesh of the STL file ``path`` as trimesh reads it (module docstring), read-only.

    Parameters
    ----------
    path : Path
        The STL file.
    cache_dir : Path or None
        The cache folder (:func:`cache_path`); a damaged or missing file is rebuilt.

    Returns
    -------
    MeshArrays
        Read-only arrays; cached per process.
    """
    stored = cache_path(path, cache_dir)
    if stored is not None and stored.is_file():
        try:
            with np.load(stored) as arrays:
                mesh = MeshArrays(*(arrays[name].copy() for name in MeshArrays._fields))
            return _read_only(mesh)
        except (OSError, KeyError, ValueError):
            pass  # a damaged file: read the STL anew below and overwrite it
    mesh = trimesh_arrays(path)
    if stored is not None:
        with contextlib.suppress(OSError):
            stored.parent.mkdir(parents=True, exist_ok=True)
            # a cache: atomic (readers never see half a file) but not fsynced
            with atomic_path(stored, suffix=".npz", durable=False) as partial:
                np.savez(partial, **mesh._asdict())
    return _read_only(mesh)


def trimesh_arrays(path: Path) -> MeshArrays:
    """The arrays of ``trimesh.load_mesh(path)`` (imports trimesh).

    Parameters
    ----------
    path : Path
        A mesh file holding one triangle mesh.

    Returns
    -------
    MeshArrays
        Copies of its vertices [m], faces and vertex normals.

    Raises
    ------
    ValueError
        When the file holds something else (a scene).
    """
    import trimesh

    mesh = trimesh.load_mesh(path)
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(f"{path}: expected a single triangle mesh, got {type(mesh).__name__}")
    return MeshArrays(np.array(mesh.vertices), np.array(mesh.faces), np.array(mesh.vertex_normals))


def _read_only(mesh: MeshArrays) -> MeshArrays:
    for array in mesh:
        array.flags.writeable = False
    return mesh
