"""Hydrodynamic and hydrostatic generalized forces on ODIN's free joint (Fossen 2011, Eq. 6.3).

What MuJoCo does itself: the rigid-body dynamics with the added mass in the joint armature
(``hydro.model``), the weight at each body's centre of gravity, the thrusters. What this
module adds, as a generalized force on the free joint's six DOFs (translation: force at the
body origin in W; rotation: moment about the origin in B):

- damping on the velocity relative to the water ν_r = [v_r; ω] = ν − [Rᵀ V_c; 0], linear and
  quadratic (Eq. 6.59 in Fossen 2011). Translation, ``HydroParams.quadratic_drag``:
  "isotropic" (default) F = −(D_l + D_q ‖v_r‖) v_r, a sphere's drag ½ ρ C_d A ‖v_r‖ v_r along
  the relative velocity; "per_axis" F_i = −(D_l,i + D_q,i |v_r,i|) v_r,i (along a diagonal
  v_r its quadratic part is 1/√3 of the sphere's). Rotation, per axis:
  M_i = −(D_l,i + D_q,i |ω_i|) ω_i;
- buoyancy ρ g V, upward, at the centre of buoyancy (the body origin);
- an accelerating current: (a + ρ V) V̇_c, the added-mass part a V̇_c (what makes
  a (ν̇_r + ω × v_r) from the armature's a (v̇ + ω × v)) and the Froude–Krylov part ρ V V̇_c;
- the rotational added-mass Coriolis moment −ω × (A ω), which armature does not produce
  (zero for isotropic A).

The kernel is compiled with numba; ``hydro_generalized_force.py_func`` is the same code run by
the Python interpreter, the reference the tests compare against.
"""

from __future__ import annotations

import math

import numpy as np

from odin_sim.common.frames import quat_rotation_entries
from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.hydro.model import VehicleModel

# Layout of the packed coefficient vector the kernel reads (one array, no Python objects).
_DL = slice(0, 6)
_DQ = slice(6, 12)
_AROT = slice(12, 15)
_BUOY = 15
_CURRENT_MASS = 16
_ISOTROPIC_DRAG = 17
COEFFICIENT_COUNT = 18


def pack_coefficients(vehicle: VehicleModel) -> np.ndarray:
    """The kernel's coefficient vector: D_l (6), D_q (6), A_rot (3), ρgV [N], a + ρV [kg], and
    1.0 for the isotropic translational quadratic drag (0.0 per axis).

    Parameters
    ----------
    vehicle : VehicleModel
        The vehicle: its damping, added inertia, buoyancy, added mass and volume.

    Returns
    -------
    ndarray, shape (COEFFICIENT_COUNT,)
        D_l [N s/m, N m s/rad], D_q [N s²/m², N m s²/rad²], A_rot [kg m²], ρgV [N],
        a + ρV [kg] (ρV only with ``froude_krylov``), the drag flag.
    """
    p = vehicle.params
    coeffs = np.zeros(COEFFICIENT_COUNT)
    coeffs[_DL] = p.damping_linear
    coeffs[_DQ] = p.damping_quadratic
    coeffs[_AROT] = vehicle.added_inertia
    coeffs[_BUOY] = vehicle.buoyancy
    froude_krylov_mass = p.water_density * vehicle.volume if p.froude_krylov else 0.0
    coeffs[_CURRENT_MASS] = vehicle.added_mass + froude_krylov_mass
    coeffs[_ISOTROPIC_DRAG] = 1.0 if p.quadratic_drag == "isotropic" else 0.0
    return coeffs


@lean_kernel
def hydro_generalized_force(
    qpos: np.ndarray,
    qvel: np.ndarray,
    current_velocity: np.ndarray,
    current_acceleration: np.ndarray,
    coeffs: np.ndarray,
    out: np.ndarray,
) -> None:
    """Write the hydro generalized force (6,) of the free joint into ``out``.

    With v_r = Rᵀ (v_W − V_c) and ω the body rates: force R f + (a + ρV) V̇_c + [0, 0, ρgV],
    f = −(D_l + D_q ‖v_r‖) v_r (isotropic drag) or f_i = −(D_l,i + D_q,i |v_r,i|) v_r,i (per
    axis); moment M_i = −(D_l,i + D_q,i |ω_i|) ω_i − (ω × A ω)_i.

    Parameters
    ----------
    qpos : (7,) free-joint position [x, y, z (m, W); quaternion w-x-y-z]
    qvel : (6,) [world velocity of the body origin (m/s); body angular velocity (rad/s)]
    current_velocity : (3,) V_c [m/s] in W
    current_acceleration : (3,) V̇_c [m/s^2] in W
    coeffs : packed coefficients from ``pack_coefficients``
    out : (6,) [force at the origin in W (N); moment about the origin in B (N m)]
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rotation_entries(qpos[3:7])
    # velocity relative to the water, in B: v_r = Rᵀ (v_W − V_c)
    rel_w0 = qvel[0] - current_velocity[0]
    rel_w1 = qvel[1] - current_velocity[1]
    rel_w2 = qvel[2] - current_velocity[2]
    v0 = r00 * rel_w0 + r10 * rel_w1 + r20 * rel_w2
    v1 = r01 * rel_w0 + r11 * rel_w1 + r21 * rel_w2
    v2 = r02 * rel_w0 + r12 * rel_w1 + r22 * rel_w2
    # the quadratic term's speed: ‖v_r‖ (isotropic) or each |v_r,i| (per axis)
    speed = math.sqrt(rel_w0 * rel_w0 + rel_w1 * rel_w1 + rel_w2 * rel_w2)
    isotropic = coeffs[17] != 0.0
    f0 = -(coeffs[0] + coeffs[6] * (speed if isotropic else abs(v0))) * v0
    f1 = -(coeffs[1] + coeffs[7] * (speed if isotropic else abs(v1))) * v1
    f2 = -(coeffs[2] + coeffs[8] * (speed if isotropic else abs(v2))) * v2
    buoyancy = coeffs[15]
    current_mass = coeffs[16]
    out[0] = r00 * f0 + r01 * f1 + r02 * f2 + current_mass * current_acceleration[0]
    out[1] = r10 * f0 + r11 * f1 + r12 * f2 + current_mass * current_acceleration[1]
    out[2] = r20 * f0 + r21 * f1 + r22 * f2 + current_mass * current_acceleration[2]
    out[2] += buoyancy
    p, q, r = qvel[3], qvel[4], qvel[5]
    Ap, Aq, Ar = coeffs[12] * p, coeffs[13] * q, coeffs[14] * r
    # −ω × (A ω): the Munk-type moment of anisotropic rotational added inertia
    munk0 = -(q * Ar - r * Aq)
    munk1 = -(r * Ap - p * Ar)
    munk2 = -(p * Aq - q * Ap)
    out[3] = -(coeffs[3] + coeffs[9] * abs(p)) * p + munk0
    out[4] = -(coeffs[4] + coeffs[10] * abs(q)) * q + munk1
    out[5] = -(coeffs[5] + coeffs[11] * abs(r)) * r + munk2
