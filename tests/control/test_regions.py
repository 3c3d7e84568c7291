"""Tests of control.regions: closed forms, finite differences, zero inside, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.control.regions import (
    KIND_ELLIPSOID,
    KIND_SLAB_X,
    KIND_SLAB_Y,
    KIND_SLAB_Z,
    KIND_SPHERE,
    BoxRegion,
    EllipsoidRegion,
    RegionSet,
    SphereRegion,
    region_terms,
    region_terms_into,
)

RNG = np.random.default_rng(42)

REGIONS = {
    "sphere": SphereRegion(radius_m=0.2, kp=1.5),
    "box": BoxRegion(half_sizes_m=(0.3, 0.2, 0.1), kp=(1.0, 2.0, 0.5)),
    "box2d": BoxRegion(half_sizes_m=(0.3, 0.2, math.inf)),
    "ellipsoid": EllipsoidRegion(semi_axes_m=(0.4, 0.2, 0.1), kp=0.3),
    "set": RegionSet(
        regions=(
            SphereRegion(radius_m=0.25),
            BoxRegion(half_sizes_m=(0.1, 0.3, 0.3)),
            EllipsoidRegion(semi_axes_m=(0.5, 0.5, 0.15)),
        ),
        kp=(1.0, 2.0, 3.0, 4.0, 0.5),
    ),
}


def _outside_points(region, n: int) -> list[np.ndarray]:
    """Random points in a shell around the region, away from every inequality's f = 0."""
    kinds, params, _ = region.arrays()
    pts: list[np.ndarray] = []
    while len(pts) < n:
        dp = RNG.normal(size=3) * 0.4
        fs = []
        for k, par in zip(kinds, params, strict=True):
            if k == KIND_SPHERE:
                fs.append((dp @ dp - par[0] ** 2) / par[0] ** 2)
            elif k == KIND_ELLIPSOID:
                fs.append(np.sum((dp / par) ** 2) - 1.0)
            else:
                j = k - KIND_SLAB_X
                fs.append((dp[j] ** 2 - par[0] ** 2) / par[0] ** 2)
        if max(fs) > 0.05 and min(abs(f) for f in fs) > 0.05:
            pts.append(dp)
    return pts


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_gradient_and_hessian_match_finite_differences(name: str) -> None:
    region = REGIONS[name]
    h = 1e-6
    for dp in _outside_points(region, 20):
        P, de, H = region.terms(dp)
        assert P > 0.0
        grad_fd = np.empty(3)
        hess_fd = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            grad_fd[j] = (region.potential(dp + e) - region.potential(dp - e)) / (2 * h)
            hess_fd[:, j] = (region.error(dp + e) - region.error(dp - e)) / (2 * h)
        scale = max(1.0, np.abs(de).max())
        np.testing.assert_allclose(de, grad_fd, atol=1e-7 * scale)
        np.testing.assert_allclose(H, hess_fd, atol=1e-6 * max(1.0, np.abs(H).max()))
        np.testing.assert_allclose(H, H.T, atol=0)


@pytest.mark.parametrize("name", sorted(REGIONS))
def test_zero_inside_and_potential_nonnegative(name: str) -> None:
    region = REGIONS[name]
    n_inside = 0
    for _ in range(300):
        dp = RNG.normal(size=3) * 0.3
        P, de, H = region.terms(dp)
        if region.contains(dp):
            n_inside += 1
            assert P == 0.0
            np.testing.assert_array_equal(de, 0.0)
            np.testing.assert_array_equal(H, 0.0)
        else:
            assert P > 0.0
            assert np.any(de != 0.0)
            # The region error points outward: moving against it lowers the potential.
            assert region.potential(dp - 1e-4 * de / np.linalg.norm(de)) < P
    assert n_inside > 0
    np.testing.assert_array_equal(region.error(np.zeros(3)), 0.0)


def test_sphere_closed_forms() -> None:
    r, kp = 0.2, 1.5
    region = SphereRegion(radius_m=r, kp=kp)
    for dp in _outside_points(region, 10):
        f = dp @ dp - r * r
        P, de, H = region.terms(dp)
        assert P == pytest.approx(0.5 * kp * f * f, rel=1e-12)
        np.testing.assert_allclose(de, 2 * kp * f * dp, rtol=1e-12)
        np.testing.assert_allclose(H, kp * (2 * f * np.eye(3) + 4 * np.outer(dp, dp)), rtol=1e-12)
    # Near the boundary, Δe ≈ 4 k_p r² ε along the normal (docs/formulation.md §5).
    eps = 1e-4
    de = region.error(np.array([0.0, 0.0, r + eps]))
    assert de[2] == pytest.approx(4 * kp * r * r * eps, rel=1e-3)
    assert region.bounding_radius_m == r


def test_box_is_three_slabs() -> None:
    region = REGIONS["box"]
    kinds, params, kp = region.arrays()
    np.testing.assert_array_equal(kinds, [KIND_SLAB_X, KIND_SLAB_Y, KIND_SLAB_Z])
    assert kinds.dtype == np.int64 and params.dtype == np.float64 and params.shape == (3, 3)
    np.testing.assert_array_equal(kp, [1.0, 2.0, 0.5])
    dp = np.array([0.5, 0.1, -0.3])  # x and z outside, y inside
    half = np.array([0.3, 0.2, 0.1])
    f = dp**2 - half**2
    gains = np.array([1.0, 2.0, 0.5])
    active = f > 0
    P, de, H = region.terms(dp)
    assert P == pytest.approx(np.sum(0.5 * gains * np.maximum(f, 0) ** 2), rel=1e-12)
    np.testing.assert_allclose(de, gains * np.maximum(f, 0) * 2 * dp, rtol=1e-12)
    np.testing.assert_allclose(
        H, np.diag(gains * active * (2 * np.maximum(f, 0) + 4 * dp**2)), rtol=1e-12
    )
    assert de[1] == 0.0
    assert region.bounding_radius_m == pytest.approx(np.linalg.norm(half))


def test_box_with_free_axis_is_eq15() -> None:
    region = REGIONS["box2d"]
    kinds, _, _ = region.arrays()
    np.testing.assert_array_equal(kinds, [KIND_SLAB_X, KIND_SLAB_Y])
    assert region.error(np.array([0.0, 0.0, 100.0]))[2] == 0.0
    assert region.contains(np.array([0.1, -0.1, 50.0]))
    assert region.bounding_radius_m == math.inf


def test_ellipsoid_with_equal_axes_is_scaled_sphere() -> None:
    r = 0.2
    ell = EllipsoidRegion(semi_axes_m=(r, r, r), kp=r**4)
    sph = SphereRegion(radius_m=r, kp=1.0)
    for dp in _outside_points(sph, 5):
        np.testing.assert_allclose(ell.terms(dp)[1], sph.terms(dp)[1], rtol=1e-12)
        np.testing.assert_allclose(ell.terms(dp)[2], sph.terms(dp)[2], rtol=1e-12)
    assert EllipsoidRegion(semi_axes_m=(0.4, 0.2, 0.1)).bounding_radius_m == 0.4


def test_set_is_sum_of_members() -> None:
    a = SphereRegion(radius_m=0.25, kp=2.0)
    b = BoxRegion(half_sizes_m=(0.1, 0.3, 0.3), kp=(0.5, 1.0, 1.5))
    s = RegionSet(regions=(a, b))
    np.testing.assert_array_equal(s.arrays()[2], [2.0, 0.5, 1.0, 1.5])
    nested = RegionSet(regions=(RegionSet(regions=(a,)), b))
    for dp in RNG.normal(size=(20, 3)) * 0.3:
        Ps, des, Hs = s.terms(dp)
        Pa, dea, Ha = a.terms(dp)
        Pb, deb, Hb = b.terms(dp)
        assert Ps == pytest.approx(Pa + Pb, rel=1e-12, abs=0)
        np.testing.assert_allclose(des, dea + deb, rtol=1e-12, atol=0)
        np.testing.assert_allclose(Hs, Ha + Hb, rtol=1e-12, atol=0)
        assert s.contains(dp) == (a.contains(dp) and b.contains(dp))
        np.testing.assert_array_equal(nested.terms(dp)[1], des)
    assert s.bounding_radius_m == pytest.approx(0.25)


def test_contains_tolerance_and_vectorized() -> None:
    region = SphereRegion(radius_m=0.2)
    dp = np.array([[0.0, 0.0, 0.205], [0.1, 0.0, 0.0], [0.3, 0.0, 0.0]])
    np.testing.assert_array_equal(region.contains(dp), [False, True, False])
    np.testing.assert_array_equal(region.contains(dp, tol=0.01), [True, True, False])
    box = BoxRegion(half_sizes_m=(0.2, 0.2, 0.2))
    assert box.contains(np.array([0.2, -0.2, 0.2]))
    assert not box.contains(np.array([0.21, 0.0, 0.0]))
    assert box.contains(np.array([0.21, 0.0, 0.0]), tol=0.01)
    ell = EllipsoidRegion(semi_axes_m=(0.4, 0.2, 0.1))
    np.testing.assert_array_equal(
        ell.contains(np.array([[0.39, 0, 0], [0, 0.21, 0], [0, 0.21, 0]])), [True, False, False]
    )
    assert ell.contains(np.array([0, 0.21, 0]), tol=0.02)


def test_kernel_into_and_unknown_kind() -> None:
    kinds, params, kp = REGIONS["set"].arrays()
    dp = np.array([0.3, -0.4, 0.2])
    de, H = np.full(3, np.nan), np.full((3, 3), np.nan)
    P = region_terms_into(dp, kinds, params, kp, de, H)
    P2, de2, H2 = region_terms(dp, kinds, params, kp)
    assert P == P2
    np.testing.assert_array_equal(de, de2)
    np.testing.assert_array_equal(H, H2)
    with pytest.raises(ValueError, match="unknown region kind"):
        region_terms(dp, np.array([99], dtype=np.int64), np.ones((1, 3)), np.ones(1))


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: SphereRegion(radius_m=0.0), "radius_m"),
        (lambda: SphereRegion(radius_m=-0.2), "radius_m"),
        (lambda: SphereRegion(radius_m=math.nan), "radius_m"),
        (lambda: SphereRegion(radius_m=math.inf), "radius_m"),
        (lambda: SphereRegion(radius_m=0.2, kp=0.0), "kp"),
        (lambda: SphereRegion(radius_m=0.2, kp=math.nan), "kp"),
        (lambda: BoxRegion(half_sizes_m=(0.1, -0.1, 0.1)), "half_sizes_m"),
        (lambda: BoxRegion(half_sizes_m=(0.1, math.nan, 0.1)), "half_sizes_m"),
        (lambda: BoxRegion(half_sizes_m=(0.1, 0.1)), "half_sizes_m"),
        (lambda: BoxRegion(half_sizes_m=(math.inf,) * 3), "half_sizes_m"),
        (lambda: BoxRegion(half_sizes_m=(0.1, 0.1, 0.1), kp=(1.0, -1.0, 1.0)), "kp"),
        (lambda: BoxRegion(half_sizes_m=(0.1, 0.1, 0.1), kp=(1.0, 1.0)), "kp"),
        (lambda: EllipsoidRegion(semi_axes_m=(0.1, 0.0, 0.1)), "semi_axes_m"),
        (lambda: EllipsoidRegion(semi_axes_m=(0.1, math.inf, 0.1)), "semi_axes_m"),
        (lambda: EllipsoidRegion(semi_axes_m=(0.1, 0.1, 0.1), kp=-2.0), "kp"),
        (lambda: RegionSet(regions=()), "regions"),
        (lambda: RegionSet(regions=(SphereRegion(0.2), "sphere")), "regions"),
        (lambda: RegionSet(regions=(SphereRegion(0.2),), kp=(1.0, 2.0)), "kp"),
        (lambda: RegionSet(regions=(SphereRegion(0.2),), kp=0.0), "kp"),
    ],
)
def test_validation_names_the_field(factory, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        factory()


def test_dp_shape_is_checked() -> None:
    with pytest.raises(ValueError, match="dp"):
        REGIONS["sphere"].error(np.zeros(2))
