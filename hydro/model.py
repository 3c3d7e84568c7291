"""Build the ODIN MuJoCo model with the water's inertia in it, and read its derived quantities.

Formulation §3: the added mass goes into the model's inertia so that MuJoCo's own rigid-body
dynamics produce M_A ν̇ and the added-mass Coriolis terms exactly (no last-step accelerations):
the translational added mass a is the armature of the free joint's translational DOFs (which
MuJoCo expresses in the world frame: right for an isotropic a, and armature carries no
gravity), the rotational added inertia the armature of its rotational DOFs (body frame).

The trim ballast is set from the hull mesh's volume so that buoyancy minus weight equals
``HydroParams.net_buoyancy``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from odin_sim.assets import HULL_MESH, ODIN_XML
from odin_sim.common import validation as check
from odin_sim.hydro.hull import hull_hydrostatics
from odin_sim.hydro.params import HydroParams

BODY_NAME = "odin"
BALLAST_BODY_NAME = "trim_ballast"
THRUSTER_NAMES: tuple[str, ...] = tuple(f"thruster{k}" for k in range(1, 9))


@dataclass(frozen=True)
class ThrusterParams:
    """Thruster limit and lag, applied to all eight thrusters.

    Attributes
    ----------
    max_thrust : |u_k| limit [N]; ``None`` keeps the MJCF's value.
    time_constant : first-order lag time constant [s]; ``None`` keeps the MJCF's value.
    """

    max_thrust: float | None = None
    time_constant: float | None = None

    def __post_init__(self) -> None:
        for name in ("max_thrust", "time_constant"):
            value = getattr(self, name)
            if value is not None:
                check.positive(name, value)


@dataclass(frozen=True)
class VehicleModel:
    """A compiled ODIN model and the quantities derived from it (SI units, body frame B).

    Attributes
    ----------
    model : the compiled MuJoCo model (free joint ``root`` on body ``odin``)
    params : the hydro parameters it was built with
    body_id : MuJoCo id of the vehicle body
    gravity : |g| [m/s^2]
    volume : displaced volume V [m^3] (hull mesh)
    center_of_buoyancy : (3,) CB [m]; the body origin by construction
    mass : rigid-body mass m (dry + ballast) [kg]
    center_of_gravity : (3,) CG [m]
    inertia_origin : (3, 3) rigid-body inertia about the body origin [kg m^2]
    added_mass : translational added mass a [kg]
    added_inertia : (3,) rotational added inertia [kg m^2]
    buoyancy : ρ g V [N]
    weight : m g [N]
    thruster_positions : (8, 3) thruster site positions r_k [m]
    thruster_directions : (8, 3) unit thrust directions e_k
    configuration_matrix : (6, 8) B, column k = [e_k; r_k × e_k]
    max_thrust : (8,) thrust limits [N]
    time_constant : (8,) thruster lag time constants [s]
    """

    model: mujoco.MjModel
    params: HydroParams
    body_id: int
    gravity: float
    volume: float
    center_of_buoyancy: np.ndarray
    mass: float
    center_of_gravity: np.ndarray
    inertia_origin: np.ndarray
    added_mass: float
    added_inertia: np.ndarray
    buoyancy: float
    weight: float
    thruster_positions: np.ndarray
    thruster_directions: np.ndarray
    configuration_matrix: np.ndarray
    max_thrust: np.ndarray
    time_constant: np.ndarray

    @property
    def timestep(self) -> float:
        """Physics time step [s]."""
        return float(self.model.opt.timestep)

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """M_RB (6x6) about the body origin [kg, kg m, kg m^2] (Fossen 2011, Eq. 3.44).

        Returns
        -------
        ndarray, shape (6, 6)
            [[m I, −m S(r_g)], [m S(r_g), I_o]], r_g the CG [m] in B.
        """
        m = self.mass
        r = self.center_of_gravity
        S = skew(r)
        M = np.zeros((6, 6))
        M[:3, :3] = m * np.eye(3)
        M[:3, 3:] = -m * S
        M[3:, :3] = m * S
        M[3:, 3:] = self.inertia_origin
        return M

    def added_mass_matrix(self) -> np.ndarray:
        """M_A (6x6): diag(a, a, a, A_p, A_q, A_r).

        Returns
        -------
        ndarray, shape (6, 6)
            The added mass a [kg] on the translations and the added inertia [kg m²] on the
            rotations.
        """
        return np.diag(np.concatenate([np.full(3, self.added_mass), self.added_inertia]))


def skew(v: np.ndarray) -> np.ndarray:
    """S(v) with S(v) w = v × w.

    Parameters
    ----------
    v : ndarray, shape (3,)
        A vector, in any unit.

    Returns
    -------
    ndarray, shape (3, 3)
        The skew-symmetric matrix of v, in v's unit.
    """
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def build_model(
    params: HydroParams | None = None,
    thrusters: ThrusterParams | None = None,
    timestep: float | None = None,
    xml_path: Path = ODIN_XML,
    hull_mesh: Path = HULL_MESH,
) -> VehicleModel:
    """Compile ``xml_path`` with the ballast, added mass and thruster settings applied.

    Parameters
    ----------
    params : hydro parameters (default ``HydroParams()``)
    thrusters : thrust limit [N] and lag [s] overrides
    timestep : physics time step [s]; ``None`` keeps the MJCF's 1 ms
    xml_path, hull_mesh : model and hull mesh files

    Returns
    -------
    VehicleModel
        The compiled MuJoCo model with the trim ballast, added mass (as armature), thrust
        limits [N] and lags [s] set, and the vehicle's derived quantities (SI).

    Raises
    ------
    ValueError
        If the requested net buoyancy would need a negative ballast mass, or a value is invalid.
    """
    params = params or HydroParams()
    thrusters = thrusters or ThrusterParams()
    if timestep is not None:
        check.positive("timestep", timestep)

    spec = mujoco.MjSpec.from_file(str(xml_path))
    gravity = float(-spec.option.gravity[2])
    hydrostatics = hull_hydrostatics(hull_mesh)
    volume = hydrostatics.volume_m3
    buoyancy = params.water_density * gravity * volume

    body = spec.body(BODY_NAME)
    ballast = spec.body(BALLAST_BODY_NAME)
    if not (np.isfinite(body.mass) and body.mass > 0):
        # MuJoCo's compiler would silently make a negative mass zero (and the ballast, computed
        # from it, hundreds of kilograms): refuse it here.
        raise ValueError(
            f"{xml_path}: body '{BODY_NAME}' mass: expected a positive dry mass [kg], "
            f"got {body.mass!r}"
        )
    ballast_mass = buoyancy / gravity - body.mass - params.net_buoyancy / gravity
    if ballast_mass < 0:
        raise check.InvalidValueError(
            "net_buoyancy",
            f"a net buoyancy <= {buoyancy - body.mass * gravity:.1f} N (more needs a negative "
            f"trim ballast, here {ballast_mass:.3f} kg)",
            params.net_buoyancy,
        )
    ballast.mass = ballast_mass

    for name in THRUSTER_NAMES:
        actuator = spec.actuator(name)
        if thrusters.max_thrust is not None:
            actuator.ctrlrange = [-thrusters.max_thrust, thrusters.max_thrust]
        if thrusters.time_constant is not None:
            actuator.dynprm[0] = thrusters.time_constant
    if timestep is not None:
        spec.option.timestep = timestep

    model = spec.compile()
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BODY_NAME)

    added_mass = (
        0.5 * params.water_density * volume
        if params.added_mass_linear is None
        else params.added_mass_linear
    )
    added_inertia = np.asarray(params.added_inertia_rotational, dtype=float)
    dof = model.jnt_dofadr[model.body_jntadr[body_id]]
    model.dof_armature[dof : dof + 3] = added_mass
    model.dof_armature[dof + 3 : dof + 6] = added_inertia

    mass, cog, inertia_origin = _rigid_body_about_origin(model, body_id)
    positions, directions = _thruster_geometry(model, body_id)
    B = np.vstack([directions.T, np.cross(positions, directions).T])
    actuator_ids = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in THRUSTER_NAMES
    ]

    return VehicleModel(
        model=model,
        params=params,
        body_id=body_id,
        gravity=gravity,
        volume=volume,
        center_of_buoyancy=np.asarray(hydrostatics.center_of_buoyancy_m),
        mass=mass,
        center_of_gravity=cog,
        inertia_origin=inertia_origin,
        added_mass=float(added_mass),
        added_inertia=added_inertia,
        buoyancy=float(buoyancy),
        weight=mass * gravity,
        thruster_positions=positions,
        thruster_directions=directions,
        configuration_matrix=B,
        max_thrust=np.array([model.actuator_ctrlrange[i, 1] for i in actuator_ids]),
        time_constant=np.array([model.actuator_dynprm[i, 0] for i in actuator_ids]),
    )


def _rigid_body_about_origin(
    model: mujoco.MjModel, body_id: int
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], CG [m] and inertia about the origin [kg m^2] of the body and its welded children.

    Uses a zero-pose ``MjData``: each body's inertia is rotated into the vehicle frame and
    shifted with the parallel-axis theorem.
    """
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    origin = data.xpos[body_id].copy()
    R0 = data.xmat[body_id].reshape(3, 3)
    total_mass = 0.0
    first_moment = np.zeros(3)
    inertia = np.zeros((3, 3))
    for b in range(model.nbody):
        if b != body_id and model.body_rootid[b] != body_id:
            continue
        m_b = float(model.body_mass[b])
        r = R0.T @ (data.xipos[b] - origin)
        R_b = R0.T @ data.ximat[b].reshape(3, 3)
        I_com = R_b @ np.diag(model.body_inertia[b]) @ R_b.T
        inertia += I_com + m_b * (float(r @ r) * np.eye(3) - np.outer(r, r))
        total_mass += m_b
        first_moment += m_b * r
    return total_mass, first_moment / total_mass, inertia


def _thruster_geometry(model: mujoco.MjModel, body_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions r_k [m] and unit directions e_k of the thruster sites, in the body frame."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    origin = data.xpos[body_id]
    R0 = data.xmat[body_id].reshape(3, 3)
    positions = np.zeros((len(THRUSTER_NAMES), 3))
    directions = np.zeros((len(THRUSTER_NAMES), 3))
    for k, name in enumerate(THRUSTER_NAMES):
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
        actuator = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if site < 0 or actuator < 0:
            raise ValueError(f"{name}: the model needs a site and an actuator of this name")
        gear_axis = model.actuator_gear[actuator, :3]
        site_R = R0.T @ data.site_xmat[site].reshape(3, 3)
        positions[k] = R0.T @ (data.site_xpos[site] - origin)
        directions[k] = site_R @ gear_axis
    return positions, directions
