"""Hydrostatics of the hull mesh: displaced volume and centre of buoyancy, from trimesh."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

from assets import HULL_MESH


@dataclass(frozen=True)
class HullHydrostatics:
    """Displaced volume [m^3] and centre of buoyancy [m] (body frame) of a closed hull mesh."""

    volume_m3: float
    center_of_buoyancy_m: tuple[float, float, float]


@lru_cache(maxsize=8)
def hull_hydrostatics(mesh_path: Path = HULL_MESH) -> HullHydrostatics:
    """Volume and centroid of the fully submerged hull mesh at ``mesh_path``.

    Raises
    ------
    ValueError
        If the mesh is not watertight (its volume would be meaningless).
    """
    mesh = trimesh.load(mesh_path, force="mesh")
    if not mesh.is_watertight:
        raise ValueError(f"{mesh_path}: hull mesh is not watertight; its volume is undefined")
    if not mesh.volume > 0:
        raise ValueError(
            f"{mesh_path}: hull mesh volume: expected a positive displaced volume [m^3], got "
            f"{mesh.volume!r} (inward-facing triangles?)"
        )
    center = np.asarray(mesh.center_mass, dtype=float)
    return HullHydrostatics(
        float(mesh.volume), (float(center[0]), float(center[1]), float(center[2]))
    )
