"""The controller's own nominal model of the vehicle: M̂, Ĉ(ν), D̂(ν), ĝ(η) (Fossen 2011).

Used by the region STSMC's equivalent control (docs/formulation.md §5). The hats mark that these
numbers are the controller's belief, which may differ from the simulated vehicle: a relative
``model_error`` e scales every mass, inertia, added-mass and damping coefficient by (1 + e).
The restoring terms (weight, buoyancy, their points of action) are kept exact: a vehicle's
trim is weighed, not estimated.

Packed layout of ``NominalModel.coefficients`` for the kernels:
[0:6] D_l, [6:12] D_q, [12] W [N], [13] B [N], [14:17] r_g [m], [17:20] r_b [m],
[20] 1.0 for the isotropic translational quadratic drag, 0.0 per axis (``HydroParams``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from odin_sim.common import validation as check
from odin_sim.hydro.model import VehicleModel


@dataclass(frozen=True)
class NominalModel:
    """M̂ (6x6, about the body origin) and the packed coefficients of Ĉ, D̂ and ĝ.

    Attributes
    ----------
    mass_matrix : ndarray, shape (6, 6)
        M̂ = M_RB + M_A [kg, kg m, kg m²] in B, about the body origin.
    coefficients : ndarray, shape (21,)
        The packed layout of the module docstring: D_l [N s/m, N m s/rad], D_q
        [N s²/m², N m s²/rad²], W and B [N], r_g and r_b [m] in B, the drag flag.
    """

    mass_matrix: np.ndarray
    coefficients: np.ndarray


def nominal_model(vehicle: VehicleModel, model_error: float = 0.0) -> NominalModel:
    """The controller's model of ``vehicle``, masses and damping scaled by (1 + model_error).

    Parameters
    ----------
    vehicle : VehicleModel
        The simulated vehicle: its rigid-body and added mass, damping and restoring terms.
    model_error : float
        Relative error e [-], > −1: masses, inertias, added masses and damping coefficients
        are scaled by (1 + e); weight, buoyancy and their points are kept exact.

    Returns
    -------
    NominalModel
        M̂ and the packed coefficients.

    Raises
    ------
    ValueError
        If ``model_error`` is not a finite number > −1.
    """
    model_error = check.real("model_error", model_error, gt=-1.0)
    scale = 1.0 + model_error
    M = scale * (vehicle.rigid_body_mass_matrix() + vehicle.added_mass_matrix())
    coeffs = np.zeros(21)
    coeffs[0:6] = scale * np.asarray(vehicle.params.damping_linear)
    coeffs[6:12] = scale * np.asarray(vehicle.params.damping_quadratic)
    coeffs[12] = vehicle.weight
    coeffs[13] = vehicle.buoyancy
    coeffs[14:17] = vehicle.center_of_gravity
    coeffs[17:20] = vehicle.center_of_buoyancy
    coeffs[20] = 1.0 if vehicle.params.quadratic_drag == "isotropic" else 0.0
    return NominalModel(mass_matrix=M, coefficients=coeffs)


@njit(cache=True, _nrt=True)
def coriolis_times(M: np.ndarray, nu: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = C(ν) x for the Kirchhoff form of the Coriolis matrix (Fossen 2011, Eq. 3.46).

    C(ν) = [[0, −S(h₁)], [−S(h₁), −S(h₂)]], h₁ = M₁₁ν₁ + M₁₂ν₂, h₂ = M₂₁ν₁ + M₂₂ν₂, for the
    total inertia M = M_RB + M_A; skew-symmetric, so xᵀ C(ν) x = 0.

    Parameters
    ----------
    M : ndarray, shape (6, 6)
        Total inertia [kg, kg m, kg m²] in B.
    nu : ndarray, shape (6,)
        Body velocity ν [m/s, rad/s].
    x : ndarray, shape (6,)
        The velocity C(ν) multiplies [m/s, rad/s] (ν_r in the region STSMC).
    out : ndarray, shape (6,)
        Receives C(ν) x [N, N m] in B.
    """
    # h = M ν, in scalars: an array here was an allocation every control tick
    h0, h1, h2 = _row_times(M, 0, nu), _row_times(M, 1, nu), _row_times(M, 2, nu)
    h3, h4, h5 = _row_times(M, 3, nu), _row_times(M, 4, nu), _row_times(M, 5, nu)
    # −h₁ × x₂
    out[0] = -(h1 * x[5] - h2 * x[4])
    out[1] = -(h2 * x[3] - h0 * x[5])
    out[2] = -(h0 * x[4] - h1 * x[3])
    # −h₁ × x₁ − h₂ × x₂
    out[3] = -(h1 * x[2] - h2 * x[1]) - (h4 * x[5] - h5 * x[4])
    out[4] = -(h2 * x[0] - h0 * x[2]) - (h5 * x[3] - h3 * x[5])
    out[5] = -(h0 * x[1] - h1 * x[0]) - (h3 * x[4] - h4 * x[3])


@njit(cache=True, _nrt=True)
def _row_times(M: np.ndarray, i: int, v: np.ndarray) -> float:
    """Σ_j M[i, j] v[j], added from j = 0 on (row i of M times v)."""
    acc = 0.0
    for j in range(M.shape[1]):
        acc += M[i, j] * v[j]
    return acc


@njit(cache=True, _nrt=True)
def damping_times(coeffs: np.ndarray, nu: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = D(ν) x, the damping of the simulated hull (docs/formulation.md §2, ``hydro.forces``).

    D(ν) = diag(D_l + D_q s), s_i = ‖ν₁‖ = ‖(u, v, w)‖ for i < 3 with the isotropic drag
    (coeffs[20] = 1), s_i = |ν_i| per axis otherwise; s_i = |ν_i| for the rotations i ≥ 3.

    Parameters
    ----------
    coeffs : ndarray, shape (21,)
        ``NominalModel.coefficients`` (D_l, D_q and the drag flag are read).
    nu : ndarray, shape (6,)
        Body velocity ν [m/s, rad/s], the speeds s_i.
    x : ndarray, shape (6,)
        The velocity D(ν) multiplies [m/s, rad/s].
    out : ndarray, shape (6,)
        Receives D(ν) x [N, N m] in B.
    """
    speed = math.sqrt(nu[0] * nu[0] + nu[1] * nu[1] + nu[2] * nu[2])
    isotropic = coeffs[20] != 0.0
    for i in range(6):
        drag_speed = speed if isotropic and i < 3 else abs(nu[i])
        out[i] = (coeffs[i] + coeffs[6 + i] * drag_speed) * x[i]


@njit(cache=True, _nrt=True)
def restoring(coeffs: np.ndarray, R: np.ndarray, out: np.ndarray) -> None:
    """out = g(η) = −[f_W + f_B; r_g × f_W + r_b × f_B], forces in B (z-up world frame).

    f_W = Rᵀ [0, 0, −W] acts at the CG r_g, f_B = Rᵀ [0, 0, B] at the CB r_b.

    Parameters
    ----------
    coeffs : ndarray, shape (21,)
        ``NominalModel.coefficients`` (W, B [N], r_g, r_b [m] are read).
    R : ndarray, shape (3, 3)
        Rotation from B to W [-].
    out : ndarray, shape (6,)
        Receives g(η) [N, N m] in B.
    """
    W = coeffs[12]
    B = coeffs[13]
    # f_W, f_B in scalars: arrays here were two allocations every control tick
    fw0, fw1, fw2 = -W * R[2, 0], -W * R[2, 1], -W * R[2, 2]
    fb0, fb1, fb2 = B * R[2, 0], B * R[2, 1], B * R[2, 2]
    rg = coeffs[14:17]
    rb = coeffs[17:20]
    out[0] = -(fw0 + fb0)
    out[1] = -(fw1 + fb1)
    out[2] = -(fw2 + fb2)
    out[3] = -((rg[1] * fw2 - rg[2] * fw1) + (rb[1] * fb2 - rb[2] * fb1))
    out[4] = -((rg[2] * fw0 - rg[0] * fw2) + (rb[2] * fb0 - rb[0] * fb2))
    out[5] = -((rg[0] * fw1 - rg[1] * fw0) + (rb[0] * fb1 - rb[1] * fb0))
