"""Draw ODIN's hull, thruster pods and thrust directions to ``assets/odin.png`` (matplotlib).

``python -m assets.render_picture``: the picture in ``assets/README.md`` and README, made from
the same meshes and thruster sites the simulator uses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from odin_sim.assets import ASSETS_DIR, HULL_MESH, POD_MESH
from odin_sim.hydro.model import build_model

PICTURE = ASSETS_DIR / "odin.png"


def _pod_transform(position: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """4x4 pose putting the pod's +z axis along ``direction`` at ``position``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = position
    return pose


def render(path: Path = PICTURE) -> Path:
    """Write the picture; return its path."""
    vehicle = build_model()
    hull = trimesh.load_mesh(HULL_MESH)
    pod = trimesh.load_mesh(POD_MESH)
    figure = Figure(figsize=(6.4, 5.6))
    axis = figure.add_subplot(projection="3d")
    axis.add_collection3d(
        Poly3DCollection(hull.triangles, facecolor=(0.95, 0.75, 0.1, 0.35), edgecolor="none")
    )
    for k, (r, e) in enumerate(
        zip(vehicle.thruster_positions, vehicle.thruster_directions, strict=True)
    ):
        placed = pod.copy()
        placed.apply_transform(_pod_transform(r, e))
        axis.add_collection3d(
            Poly3DCollection(placed.triangles, facecolor=(0.3, 0.3, 0.35, 0.9), edgecolor="none")
        )
        axis.quiver(*r, *(0.18 * e), color="tab:red", linewidth=1.5)
        axis.text(*(r + 0.09 * e + np.array([0.0, 0.0, 0.04])), f"{k + 1}", fontsize=9)
    limit = 0.5
    axis.set_xlim(-limit, limit)
    axis.set_ylim(-limit, limit)
    axis.set_zlim(-limit, limit)
    axis.set_box_aspect((1, 1, 1))
    axis.set_xlabel("x [m]")
    axis.set_ylabel("y [m]")
    axis.set_zlabel("z [m]")
    axis.view_init(elev=25, azim=-60)
    axis.set_title("ODIN: 0.63 m hull, thrusters 1-4 horizontal, 5-8 vertical (red: thrust +)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    return path


if __name__ == "__main__":
    print(f"wrote {render()}")
