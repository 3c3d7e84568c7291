"""Objective regions on the position error and their potential, region error and its Jacobian.

The region controller (``docs/formulation.md`` §5) asks that the position
error :math:`\\Delta p = p - p_d` (3-vector, [m], in W) satisfy a set of inequalities
:math:`f_j(\\Delta p) \\le 0` (Eq. 14). Supported inequalities:

- sphere, :math:`f = |\\Delta p|^2 - r^2` [m²] (Eq. 40);
- slab along axis j, :math:`f = \\Delta p_j^2 - r_j^2` [m²]; a box is three slabs (Eq. 15
  extended to 3-D);
- ellipsoid, :math:`f = \\sum_j (\\Delta p_j / a_j)^2 - 1` [-] (dimensionless: its ``k_p`` has
  other units than a sphere's; an ellipsoid with equal semi-axes r gives the sphere's f / r²).

For kernels a region is three arrays, one row per inequality: ``kinds`` (int64, the ``KIND_*``
constants), ``params`` (n, 3) float64 (sphere: [r, 0, 0]; slab: [r_j, 0, 0]; ellipsoid:
[a_x, a_y, a_z]) and ``kp`` (n,) float64. :func:`region_terms` evaluates the potential, the
region error and the Jacobian of the region error, which the second-order reference (Eq. 22)
needs for :math:`\\Delta\\dot e = H\\,\\Delta\\dot p`. The frozen dataclasses
:class:`SphereRegion`, :class:`BoxRegion`, :class:`EllipsoidRegion` and :class:`RegionSet` build
those arrays and wrap the kernel for Python callers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from odin_sim.common import validation as check

__all__ = [
    "KIND_ELLIPSOID",
    "KIND_SLAB_X",
    "KIND_SLAB_Y",
    "KIND_SLAB_Z",
    "KIND_SPHERE",
    "BoxRegion",
    "EllipsoidRegion",
    "Region",
    "RegionArrays",
    "RegionSet",
    "SphereRegion",
    "region_terms",
    "region_terms_into",
]

KIND_SPHERE = 0
"""Sphere inequality, params [r, 0, 0]."""
KIND_ELLIPSOID = 1
"""Axis-aligned ellipsoid inequality, params [a_x, a_y, a_z]."""
KIND_SLAB_X = 2
"""Slab |Δp_x| <= r, params [r, 0, 0]; ``KIND_SLAB_X + j`` is the slab on axis j."""
KIND_SLAB_Y = 3
"""Slab |Δp_y| <= r, params [r, 0, 0]."""
KIND_SLAB_Z = 4
"""Slab |Δp_z| <= r, params [r, 0, 0]."""

RegionArrays = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(kinds (n,) int64, params (n, 3) float64, kp (n,) float64)."""


# --------------------------------------------------------------------------- kernel


@njit(cache=True, _nrt=True)
def region_terms_into(
    dp: np.ndarray,
    kinds: np.ndarray,
    params: np.ndarray,
    kp: np.ndarray,
    de_out: np.ndarray,
    h_out: np.ndarray,
) -> float:
    """Allocation-free :func:`region_terms`: writes Δe into ``de_out`` (3,) and H into
    ``h_out`` (3, 3), returns P.

    Parameters
    ----------
    dp : ndarray, shape (3,)
        Position error Δp = p − p_d [m] in W.
    kinds : ndarray, shape (n,)
        Kind of each inequality (``KIND_*``; int64, or float64 from a packed vector).
    params : ndarray, shape (n, 3)
        Size parameters of each inequality [m].
    kp : ndarray, shape (n,)
        Potential gain of each inequality [1/m² for sphere and slab, m² for ellipsoid].
    de_out : ndarray, shape (3,)
        Overwritten with the region error Δe [m].
    h_out : ndarray, shape (3, 3)
        Overwritten with the Jacobian H = ∂Δe/∂Δp [-].

    Returns
    -------
    float
        The potential P [m²].

    Raises
    ------
    ValueError
        On an unknown kind.
    """
    de_out[:] = 0.0
    h_out[:, :] = 0.0
    P = 0.0
    for i in range(kinds.shape[0]):
        kind = int(kinds[i])  # int64 kinds, or float64 from a packed parameter vector
        k = kp[i]
        if kind == KIND_SPHERE:
            r = params[i, 0]
            f = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2] - r * r
            if f > 0.0:
                P += 0.5 * k * f * f
                for a in range(3):
                    ga = 2.0 * dp[a]
                    de_out[a] += k * f * ga
                    h_out[a, a] += 2.0 * k * f
                    for b in range(3):
                        h_out[a, b] += k * ga * 2.0 * dp[b]
        elif kind == KIND_ELLIPSOID:
            f = -1.0
            for a in range(3):
                q = dp[a] / params[i, a]
                f += q * q
            if f > 0.0:
                P += 0.5 * k * f * f
                for a in range(3):
                    inv2 = 1.0 / (params[i, a] * params[i, a])
                    ga = 2.0 * dp[a] * inv2
                    de_out[a] += k * f * ga
                    h_out[a, a] += 2.0 * k * f * inv2
                    for b in range(3):
                        h_out[a, b] += k * ga * 2.0 * dp[b] / (params[i, b] * params[i, b])
        elif kind == KIND_SLAB_X or kind == KIND_SLAB_Y or kind == KIND_SLAB_Z:
            j = kind - KIND_SLAB_X
            r = params[i, 0]
            f = dp[j] * dp[j] - r * r
            if f > 0.0:
                P += 0.5 * k * f * f
                g = 2.0 * dp[j]
                de_out[j] += k * f * g
                h_out[j, j] += k * (2.0 * f + g * g)
        else:
            raise ValueError("region_terms: unknown region kind (expected a KIND_* constant)")
    return P


@njit(cache=True, _nrt=True)
def region_terms(
    dp: np.ndarray, kinds: np.ndarray, params: np.ndarray, kp: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    """Potential, region error and region-error Jacobian of a set of inequalities (Eq. 16-18).

    .. math::

        P = \\sum_j \\frac{k_{p,j}}{2}\\max(0, f_j)^2, \\qquad
        \\Delta e = \\sum_j k_{p,j}\\max(0, f_j)\\,\\nabla f_j, \\\\
        H = \\frac{\\partial \\Delta e}{\\partial \\Delta p}
          = \\sum_j k_{p,j}\\left[\\max(0, f_j)\\,\\nabla^2 f_j
            + \\mathbb{1}(f_j > 0)\\,\\nabla f_j \\nabla f_j^T\\right]

    Δe and H are exactly zero wherever every :math:`f_j \\le 0`; H jumps at a boundary
    (P is C¹, not C²).

    Parameters
    ----------
    dp : ndarray, shape (3,)
        Position error Δp = p − p_d [m] in W.
    kinds : ndarray, shape (n,), int64
        Kind of each inequality (``KIND_*``).
    params : ndarray, shape (n, 3)
        Size parameters of each inequality [m] (see module docstring).
    kp : ndarray, shape (n,)
        Potential gain of each inequality, > 0 [1/m² for sphere and slab, m² for ellipsoid,
        so that Δe is in m].

    Returns
    -------
    P : float
        Potential [m²].
    de : ndarray, shape (3,)
        Region error Δe = (∂P/∂Δp)ᵀ [m].
    H : ndarray, shape (3, 3)
        Symmetric Jacobian ∂Δe/∂Δp [-], so that Δė = H Δṗ.

    Raises
    ------
    ValueError
        On an unknown kind.
    """
    de = np.empty(3)
    H = np.empty((3, 3))
    P = region_terms_into(dp, kinds, params, kp, de, H)
    return P, de, H


# --------------------------------------------------------------------------- Python API


def _positive_vector3(owner: str, name: str, value: object, *, allow_inf: bool) -> np.ndarray:
    """Three sizes > 0 (+inf too if ``allow_inf``) as a read-only (3,) array [m]."""
    return check.vector(name, value, 3, owner=owner, gt=0.0, allow_inf=allow_inf)


def _positive_scalar(owner: str, name: str, value: object) -> float:
    """A finite real number > 0 (rules: common.validation)."""
    return check.positive(name, value, owner=owner)


def _kp_array(owner: str, value: object, n: int) -> np.ndarray:
    """kp as a read-only (n,) float64 array of positive finite gains (a number is broadcast)."""
    return check.vector("kp", value, n, owner=owner, gt=0.0, broadcast=True)


def _dp_vector(dp: np.ndarray) -> np.ndarray:
    arr = np.asarray(dp, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"dp: expected shape (3,), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _dp_rows(dp: np.ndarray) -> np.ndarray:
    arr = np.asarray(dp, dtype=np.float64)
    if arr.shape[-1:] != (3,) or arr.ndim > 2:
        raise ValueError(f"dp: expected shape (3,) or (N, 3), got shape {arr.shape}")
    return arr


# --------------------------------------------------------------------------- distances (metrics)


def _ellipsoid_distance(dp: np.ndarray, semi_axes: np.ndarray) -> np.ndarray:
    """Euclidean distance [m] from each row of ``dp`` (N, 3) to the solid ellipsoid (0 inside).

    The closest boundary point of an outside point y (taken in the first octant, |y_i|) is
    x_i = a_i² y_i / (t + a_i²), with t > 0 the root of the secular equation
    F(t) = Σ_i (a_i y_i / (t + a_i²))² − 1 = 0 (Eberly, "Distance from a point to an ellipse,
    an ellipsoid, or a hyperellipsoid"). F is decreasing and convex on t > −min a_i², F(0) > 0
    for an outside point. Since t + a_i² ≤ t + max a², the root is at least
    t₀ = max(0, ‖(a_i y_i)‖ − max a²) (where the bound Σ(a_i y_i)²/(t + max a²)² − 1 vanishes),
    so Newton's method from t₀ rises monotonically to the root without overshooting; it runs on
    the outside rows only, vectorized, until no row moves.
    """
    y = np.abs(dp)
    a2 = semi_axes**2
    out = np.zeros(y.shape[0])
    outside = np.sum((y / semi_axes) ** 2, axis=1) > 1.0
    if not outside.any():
        return out
    yo = y[outside]
    ay = semi_axes * yo
    t = np.maximum(np.linalg.norm(ay, axis=1) - np.max(a2), 0.0)
    active = np.arange(t.size)
    for _ in range(100):  # quadratic convergence: about 12 iterations from t₀
        denom = t[active, None] + a2
        q2 = (ay[active] / denom) ** 2
        step = (np.sum(q2, axis=1) - 1.0) / (2.0 * np.sum(q2 / denom, axis=1))  # −F/F'
        step = np.maximum(step, 0.0)  # monotone from the left; rounding cannot push back
        t[active] += step
        active = active[step > 1e-15 * np.maximum(t[active], 1.0)]
        if active.size == 0:
            break
    x = a2 * yo / (t[:, None] + a2)
    out[outside] = np.linalg.norm(yo - x, axis=1)
    return out


def _rows_result(dp: np.ndarray, values: np.ndarray) -> float | np.ndarray:
    """A float for one point (3,), the (N,) array for rows (N, 3)."""
    return float(values[0]) if dp.ndim == 1 else values


class Region(Protocol):
    """What every objective region provides."""

    def arrays(self) -> RegionArrays:
        """Kernel representation (kinds, params, kp).

        Returns
        -------
        RegionArrays
            kinds (n,) int64 (``KIND_*``), params (n, 3) [m] and kp (n,) of the region's n
            inequalities, what :func:`region_terms` reads.
        """
        ...

    def contains(self, dp: np.ndarray, tol: float = 0.0) -> bool | np.ndarray:
        """Whether Δp lies in the region grown by ``tol`` [m].

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp = p − p_d [m] in W.
        tol : float
            Growth of the region [m], >= 0.

        Returns
        -------
        bool or ndarray
            A bool for one Δp (3,); a (N,) bool array for rows (N, 3).
        """
        ...

    def distance(self, dp: np.ndarray) -> float | np.ndarray:
        """Euclidean distance [m] from Δp to the region, 0 inside (a lower bound for sets).

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp = p − p_d [m] in W.

        Returns
        -------
        float or ndarray
            The distance [m]: a float for one Δp (3,), a (N,) array for rows (N, 3).
        """
        ...

    @property
    def half_extent_m(self) -> np.ndarray:
        """(3,) half-extent of the region along x, y, z [m] (inf on a free axis)."""
        ...

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest origin-centred sphere containing the region [m]."""
        ...


class _RegionMethods:
    """Shared wrappers of :func:`region_terms` for regions that implement ``arrays()``."""

    def arrays(self) -> RegionArrays:  # pragma: no cover - overridden
        raise NotImplementedError

    def terms(self, dp: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(P, Δe (3,), H (3, 3)) at Δp (3,) [m]; see :func:`region_terms`."""
        kinds, params, kp = self.arrays()
        return region_terms(_dp_vector(dp), kinds, params, kp)

    def potential(self, dp: np.ndarray) -> float:
        """Potential P (Eq. 16-17) at Δp (3,) [m]."""
        return float(self.terms(dp)[0])

    def error(self, dp: np.ndarray) -> np.ndarray:
        """Region error Δe (3,) (Eq. 18) at Δp (3,) [m]; zero inside the region."""
        return self.terms(dp)[1]

    def error_jacobian(self, dp: np.ndarray) -> np.ndarray:
        """Jacobian H = ∂Δe/∂Δp (3, 3) at Δp (3,) [m]; Δė = H Δṗ."""
        return self.terms(dp)[2]


@dataclass(frozen=True)
class SphereRegion(_RegionMethods):
    """Sphere |Δp| <= r (Eq. 40): f = |Δp|² − r².

    Attributes
    ----------
    radius_m : radius r [m], > 0 (paper: 0.2).
    kp : potential gain k_p [1/m²] (so that Δe is in m), > 0 (Table 2: 1).
    """

    radius_m: float
    kp: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "radius_m", _positive_scalar("SphereRegion", "radius_m", self.radius_m)
        )
        object.__setattr__(self, "kp", _positive_scalar("SphereRegion", "kp", self.kp))

    def arrays(self) -> RegionArrays:
        """Kernel representation: one sphere inequality.

        Returns
        -------
        RegionArrays
            kinds ``[KIND_SPHERE]``, params ``[[r, 0, 0]]`` [m], kp ``[k_p]`` [1/m²].
        """
        return (
            np.array([KIND_SPHERE], dtype=np.int64),
            np.array([[self.radius_m, 0.0, 0.0]]),
            np.array([self.kp]),
        )

    def contains(self, dp: np.ndarray, tol: float = 0.0) -> bool | np.ndarray:
        """|Δp| <= r + tol; Δp of shape (3,) gives a bool, (N, 3) a (N,) bool array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.
        tol : float
            Added to the radius [m].

        Returns
        -------
        bool or ndarray
            Inside the sphere of radius r + tol: a bool, or a (N,) bool array.
        """
        dp = _dp_rows(dp)
        inside = np.linalg.norm(dp, axis=-1) <= self.radius_m + tol
        return bool(inside) if dp.ndim == 1 else inside

    def distance(self, dp: np.ndarray) -> float | np.ndarray:
        """max(|Δp| − r, 0) [m], exact; (3,) gives a float, (N, 3) a (N,) array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.

        Returns
        -------
        float or ndarray
            The distance to the sphere [m], 0 inside.
        """
        dp = _dp_rows(dp)
        rows = np.atleast_2d(dp)
        return _rows_result(dp, np.maximum(np.linalg.norm(rows, axis=1) - self.radius_m, 0.0))

    @property
    def half_extent_m(self) -> np.ndarray:
        """(r, r, r) [m]."""
        return np.full(3, self.radius_m)

    @property
    def bounding_radius_m(self) -> float:
        """The radius [m]."""
        return self.radius_m


@dataclass(frozen=True)
class BoxRegion(_RegionMethods):
    """Axis-aligned box |Δp_j| <= r_j: three slab inequalities f_j = Δp_j² − r_j² (Eq. 15).

    An infinite half-size leaves that axis free and emits no inequality (Eq. 15 as printed is
    the 2-D box ``half_sizes_m=(r_x, r_y, inf)``).

    Attributes
    ----------
    half_sizes_m : (3,) half-sizes r_x, r_y, r_z [m], > 0 or inf, at least one finite.
    kp : gain per axis [1/m²], a number or (3,), > 0 (Table 2: diag(1, 1, 1)).
    """

    half_sizes_m: np.ndarray
    kp: float | np.ndarray = 1.0

    def __post_init__(self) -> None:
        hs = _positive_vector3("BoxRegion", "half_sizes_m", self.half_sizes_m, allow_inf=True)
        if not np.any(np.isfinite(hs)):
            raise check.InvalidValueError(
                "half_sizes_m",
                "at least one finite half-size",
                self.half_sizes_m,
                owner="BoxRegion",
            )
        object.__setattr__(self, "half_sizes_m", hs)
        object.__setattr__(self, "kp", _kp_array("BoxRegion", self.kp, 3))

    def arrays(self) -> RegionArrays:
        """Kernel representation: one slab per finite half-size.

        Returns
        -------
        RegionArrays
            kinds ``KIND_SLAB_X + axis`` per finite axis, params ``[r_j, 0, 0]`` [m], and
            that axis's k_p [1/m²]; a free axis has no row.
        """
        axes = np.flatnonzero(np.isfinite(self.half_sizes_m))
        params = np.zeros((axes.size, 3))
        params[:, 0] = self.half_sizes_m[axes]
        kp = np.asarray(self.kp)[axes].copy()
        return (KIND_SLAB_X + axes).astype(np.int64), params, kp

    def contains(self, dp: np.ndarray, tol: float = 0.0) -> bool | np.ndarray:
        """|Δp_j| <= r_j + tol on every axis; (3,) gives a bool, (N, 3) a (N,) bool array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.
        tol : float
            Added to each half-size [m] (a free axis stays free).

        Returns
        -------
        bool or ndarray
            Inside the grown box: a bool, or a (N,) bool array.
        """
        dp = _dp_rows(dp)
        inside = np.all(np.abs(dp) <= self.half_sizes_m + tol, axis=-1)
        return bool(inside) if dp.ndim == 1 else inside

    def distance(self, dp: np.ndarray) -> float | np.ndarray:
        """‖max(|Δp_j| − r_j, 0)‖ [m]: the exact Euclidean distance to the box (a free axis
        adds nothing); (3,) gives a float, (N, 3) a (N,) array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.

        Returns
        -------
        float or ndarray
            The distance to the box [m], 0 inside.
        """
        dp = _dp_rows(dp)
        excess = np.maximum(np.abs(np.atleast_2d(dp)) - self.half_sizes_m, 0.0)
        return _rows_result(dp, np.linalg.norm(excess, axis=1))

    @property
    def half_extent_m(self) -> np.ndarray:
        """The half-sizes (r_x, r_y, r_z) [m], inf on a free axis."""
        return np.array(self.half_sizes_m, dtype=float)

    @property
    def bounding_radius_m(self) -> float:
        """Half-diagonal |(r_x, r_y, r_z)| [m] (inf if an axis is free)."""
        return float(np.linalg.norm(self.half_sizes_m))


@dataclass(frozen=True)
class EllipsoidRegion(_RegionMethods):
    """Axis-aligned ellipsoid Σ (Δp_j / a_j)² <= 1: f = Σ (Δp_j / a_j)² − 1 (dimensionless).

    Attributes
    ----------
    semi_axes_m : (3,) semi-axes a_x, a_y, a_z [m], > 0.
    kp : potential gain [m²] (f is dimensionless, so Δe = k_p f ∇f is in m), > 0.
    """

    semi_axes_m: np.ndarray
    kp: float = 1.0

    def __post_init__(self) -> None:
        axes = _positive_vector3(
            "EllipsoidRegion", "semi_axes_m", self.semi_axes_m, allow_inf=False
        )
        object.__setattr__(self, "semi_axes_m", axes)
        object.__setattr__(self, "kp", _positive_scalar("EllipsoidRegion", "kp", self.kp))

    def arrays(self) -> RegionArrays:
        """Kernel representation: one ellipsoid inequality.

        Returns
        -------
        RegionArrays
            kinds ``[KIND_ELLIPSOID]``, params ``[[a_x, a_y, a_z]]`` [m], kp ``[k_p]`` [m²].
        """
        return (
            np.array([KIND_ELLIPSOID], dtype=np.int64),
            np.array(self.semi_axes_m, dtype=np.float64).reshape(1, 3),
            np.array([self.kp]),
        )

    def contains(self, dp: np.ndarray, tol: float = 0.0) -> bool | np.ndarray:
        """Inside the ellipsoid with every semi-axis grown by tol [m]; (3,) → bool, (N, 3) →
        (N,) bool array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.
        tol : float
            Added to each semi-axis [m] (not a uniform offset of the surface).

        Returns
        -------
        bool or ndarray
            Σ (Δp_j / (a_j + tol))² <= 1: a bool, or a (N,) bool array.
        """
        dp = _dp_rows(dp)
        inside = np.sum((dp / (self.semi_axes_m + tol)) ** 2, axis=-1) <= 1.0
        return bool(inside) if dp.ndim == 1 else inside

    def distance(self, dp: np.ndarray) -> float | np.ndarray:
        """Exact Euclidean distance [m] to the solid ellipsoid (not the algebraic f), 0 inside;
        (3,) gives a float, (N, 3) a (N,) array. See :func:`_ellipsoid_distance`.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.

        Returns
        -------
        float or ndarray
            The distance to the ellipsoid [m], 0 inside.
        """
        dp = _dp_rows(dp)
        return _rows_result(dp, _ellipsoid_distance(np.atleast_2d(dp), self.semi_axes_m))

    @property
    def half_extent_m(self) -> np.ndarray:
        """The semi-axes (a_x, a_y, a_z) [m]."""
        return np.array(self.semi_axes_m, dtype=float)

    @property
    def bounding_radius_m(self) -> float:
        """Largest semi-axis [m]."""
        return float(np.max(self.semi_axes_m))


@dataclass(frozen=True)
class RegionSet(_RegionMethods):
    """Intersection of several regions; their potentials add (Eq. 16).

    Attributes
    ----------
    regions : non-empty tuple of regions (sphere, box, ellipsoid or nested sets).
    kp : None to keep each member's own gains, or one gain per inequality, a number or
        shape (n_inequalities,) [> 0], in the order of the members' rows.
    """

    regions: tuple[Region, ...]
    kp: float | np.ndarray | None = None

    def __post_init__(self) -> None:
        regions = tuple(self.regions)
        if len(regions) == 0:
            raise ValueError("RegionSet.regions: expected at least one region, got none")
        for i, r in enumerate(regions):
            if not callable(getattr(r, "arrays", None)):
                raise ValueError(
                    f"RegionSet.regions[{i}]: expected a region, got {type(r).__name__}"
                )
        object.__setattr__(self, "regions", regions)
        n = sum(r.arrays()[0].shape[0] for r in regions)
        if self.kp is not None:
            object.__setattr__(self, "kp", _kp_array("RegionSet", self.kp, n))

    def arrays(self) -> RegionArrays:
        """Kernel representation: the members' rows, concatenated in order.

        Returns
        -------
        RegionArrays
            The members' kinds and params [m] one after the other; kp the members' own, or
            the set's ``kp`` when given.
        """
        parts = [r.arrays() for r in self.regions]
        kinds = np.concatenate([p[0] for p in parts]).astype(np.int64)
        params = np.concatenate([p[1] for p in parts], axis=0)
        kp = np.concatenate([p[2] for p in parts]) if self.kp is None else np.array(self.kp)
        return kinds, params, kp

    def contains(self, dp: np.ndarray, tol: float = 0.0) -> bool | np.ndarray:
        """Inside every member (each grown by tol [m]).

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W.
        tol : float
            The growth [m] handed to each member's ``contains``.

        Returns
        -------
        bool or ndarray
            The members' answers and-ed: a bool for one Δp, a (N,) bool array for rows.
        """
        results = [r.contains(dp, tol) for r in self.regions]
        inside = np.logical_and.reduce(np.asarray(results), axis=0)
        return bool(inside) if np.ndim(inside) == 0 else inside

    def distance(self, dp: np.ndarray) -> float | np.ndarray:
        """max_j d_j(Δp) [m], d_j each member's exact distance: 0 exactly when Δp is inside
        every member, and a lower bound on the distance to the intersection (which lies in
        every member, so is at least as far as the farthest of them); equal to it when the
        nearest point of the farthest member lies in all the others (one member; a box's
        slabs). (3,) gives a float, (N, 3) a (N,) array.

        Parameters
        ----------
        dp : ndarray, shape (3,) or (N, 3)
            Position error(s) Δp [m] in W; another shape is a ValueError.

        Returns
        -------
        float or ndarray
            max_j d_j [m], 0 inside the intersection.
        """
        dp = _dp_rows(dp)
        values = np.max([np.atleast_1d(r.distance(dp)) for r in self.regions], axis=0)
        return _rows_result(dp, values)

    @property
    def half_extent_m(self) -> np.ndarray:
        """Per axis the smallest member's half-extent [m] (an upper bound for the
        intersection)."""
        return np.min([r.half_extent_m for r in self.regions], axis=0)

    @property
    def bounding_radius_m(self) -> float:
        """Smallest member's bounding radius [m] (an upper bound for the intersection)."""
        return float(min(r.bounding_radius_m for r in self.regions))
