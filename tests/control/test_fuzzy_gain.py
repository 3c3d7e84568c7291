"""Tests of the fuzzy gain K_f(s, ṡ) of the fuzzy SMC (Eq. 38, Table 1, Fig. 3).

What is known without the code: Table 1 (copied here from the paper, not from the module),
the universes, the shapes of the sets, and what follows from them: a partition of unity by the
triangular input sets, one rule alone firing at each rule centre, and the mirror symmetries of
Table 1. The reference for every number is skfuzzy's own ``ControlSystemSimulation``
(``fuzzy_gain_direct``), ~10 ms a call, so it is called a few hundred times only.
"""

from __future__ import annotations

import numpy as np
import pytest
import skfuzzy as fuzz
from numba import njit

from odin_sim.control import fuzzy_gain as fg

# Table 1 of the paper: rows ṡ = N, Z, P; columns s = NL, NM, NS, Z, PS, PM, PL.
TABLE_1 = {
    "N": ("Large", "Large", "Large", "Medium", "Small", "Medium", "Large"),
    "Z": ("Large", "Large", "Medium", "Small", "Medium", "Large", "Large"),
    "P": ("Large", "Medium", "Small", "Medium", "Large", "Large", "Large"),
}
S_PEAKS = {"NL": -150.0, "NM": -100.0, "NS": -50.0, "Z": 0.0, "PS": 50.0, "PM": 100.0, "PL": 150.0}
S_DOT_PEAKS = {"N": -1e10, "Z": 0.0, "P": 1.5e10}

INTERPOLATION_TOL = 0.05
"""Bilinear interpolation error bound [N]. The surface is continuous with kinks where the min
of two memberships switches (diagonals u = t, u = 1 − t in membership coordinates), which a
tensor grid cannot follow: the error is about cell width × slope jump / 4. Cells are at most
0.01 in membership and the slope jumps by up to ~15 N per unit membership, so ~0.04; measured
0.034 at points placed on those diagonals. 0.05 is the requirement of the design."""

NEAR_TOL = 1e-3
"""Error bound [N] for a vehicle's range, |s| <= 10, |ṡ| <= 1e4 (measured 2e-4)."""


@pytest.fixture(scope="module")
def surface() -> fg.FuzzyGainSurface:
    return fg.fuzzy_gain_surface()


def _triangle(x: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Closed-form triangle with corners a <= b <= c (a == b or b == c: a shoulder)."""
    rising = np.ones_like(x) if a == b else (x - a) / (b - a)
    falling = np.ones_like(x) if b == c else (c - x) / (c - b)
    return np.clip(np.minimum(rising, falling), 0.0, 1.0)


def _membership(label: str, k_f: float) -> float:
    return float(fuzz.gauss2mf(np.array([k_f]), *fg.K_F_SETS[label])[0])


def test_rule_base_is_table_1() -> None:
    assert fg.RULE_TABLE == TABLE_1
    rules = list(fg.control_system().rules)
    assert len(rules) == 21
    wired = {}
    for rule in rules:
        terms = {t.parent.label: t.label for t in rule.antecedent_terms}
        assert len(rule.consequent) == 1
        wired[terms["s_dot"], terms["s"]] = rule.consequent[0].term.label
    expected = {
        (row, s_label): out
        for row, outputs in TABLE_1.items()
        for s_label, out in zip(S_PEAKS, outputs, strict=True)
    }
    assert wired == expected


def test_input_sets_are_exact_partitions_of_unity() -> None:
    """Evenly spaced triangles whose corners are universe samples: memberships are exactly
    piecewise linear, sum to one everywhere, and are 1 at their own peak, 0 at the others."""
    rng = np.random.default_rng(0)
    s = np.concatenate([rng.uniform(-150, 150, 500), list(S_PEAKS.values())])
    s_dot = np.concatenate([rng.uniform(-1e10, 1.5e10, 500), list(S_DOT_PEAKS.values())])
    s_sets, s_dot_sets = fg.input_sets()
    s_u, s_dot_u, _ = fg.universes()
    for sets, universe, x in ((s_sets, s_u, s), (s_dot_sets, s_dot_u, s_dot)):
        assert all(np.isin(abc, universe).all() for abc in sets.values())
        mu = np.array(
            [
                fuzz.interp_membership(universe, fuzz.trimf(universe, abc), x)
                for abc in sets.values()
            ]
        )
        np.testing.assert_allclose(mu.sum(axis=0), 1.0, atol=1e-12)
        for k, (a, b, c) in enumerate(sets.values()):
            np.testing.assert_allclose(mu[k], _triangle(x, a, b, c), atol=1e-12)
    assert {k: v[1] for k, v in s_sets.items()} == S_PEAKS
    assert {k: v[1] for k, v in s_dot_sets.items()} == S_DOT_PEAKS


def test_output_sets_lie_in_the_universe() -> None:
    for mean1, sigma1, mean2, sigma2 in fg.K_F_SETS.values():
        assert fg.K_F_MIN <= mean1 <= mean2 <= fg.K_F_MAX
        assert sigma1 > 0 and sigma2 > 0
    plateaus = [(p[0], p[2]) for p in (fg.K_F_SETS[k] for k in ("Small", "Medium", "Large"))]
    assert plateaus[0][1] < plateaus[1][0] and plateaus[1][1] < plateaus[2][0]


@pytest.mark.parametrize("row", TABLE_1)
@pytest.mark.parametrize("column", range(7))
def test_table_1_at_rule_centres(row: str, column: int) -> None:
    """At a rule centre (s and ṡ at the peaks of their sets) every other rule has an antecedent
    of membership 0, so this rule alone fires, at strength 1: the aggregated output is exactly
    the table's set (cut 1, the others cut 0). Defuzzified by skfuzzy, the crisp K_f must then
    belong most to that same set: a label is only meaningful if the centroid of its set does not
    drift into a neighbour. Both are checked; the second is the end-to-end skfuzzy system."""
    s_label = list(S_PEAKS)[column]
    expected = TABLE_1[row][column]
    s, s_dot = S_PEAKS[s_label], S_DOT_PEAKS[row]
    cut = fg.output_activations(np.array([s]), np.array([s_dot]))[0]
    np.testing.assert_array_equal(cut, [label == expected for label in fg.K_F_LABELS])
    k_f = fg.fuzzy_gain_direct(s, s_dot)
    memberships = {label: _membership(label, k_f) for label in fg.K_F_LABELS}
    assert max(memberships, key=memberships.get) == expected
    assert memberships[expected] > 0.9


def test_rule_centre_gains_depend_only_on_the_label() -> None:
    """With one set alone active, K_f is that set's centroid: three values, ordered, the
    Small and Large ones mirror images about the universe's middle (the sets mirror, 5+25)."""
    values: dict[str, list[float]] = {"Small": [], "Medium": [], "Large": []}
    for row, outputs in TABLE_1.items():
        for s_label, out in zip(S_PEAKS, outputs, strict=True):
            values[out].append(fg.fuzzy_gain_direct(S_PEAKS[s_label], S_DOT_PEAKS[row]))
    for v in values.values():
        np.testing.assert_allclose(v, v[0], atol=1e-9)
    small, medium, large = (values[k][0] for k in ("Small", "Medium", "Large"))
    assert fg.K_F_MIN < small < medium < large < fg.K_F_MAX
    assert medium == pytest.approx(15.0, abs=1e-9)
    assert small + large == pytest.approx(fg.K_F_MIN + fg.K_F_MAX, abs=1e-9)


def test_gain_stays_between_single_set_centroids_on_a_dense_grid() -> None:
    """K_f on a dense grid (in, at and beyond the universes) within [5, 25], and indeed within
    the Small and Large centroids, the extremes with one set alone active."""
    s = np.linspace(-200, 200, 801)
    s_dot = np.concatenate([np.linspace(-2e10, 2e10, 201), np.linspace(-1e4, 1e4, 41)])
    k_f = fg.infer_gain(*np.meshgrid(s, s_dot, indexing="ij"))
    assert np.all((k_f >= fg.K_F_MIN) & (k_f <= fg.K_F_MAX))
    low, high = fg.fuzzy_gain_direct(0.0, 0.0), fg.fuzzy_gain_direct(150.0, 0.0)
    assert k_f.min() >= low - 1e-9 and k_f.max() <= high + 1e-9


def test_gain_in_range_at_random_points_including_out_of_range(surface) -> None:
    rng = np.random.default_rng(1)
    s = rng.uniform(-400, 400, 40)
    s_dot = rng.uniform(-4e10, 4e10, 40)
    s_dot[:10] = [np.inf, -np.inf, 1e30, -1e30, 0, 0, 0, 0, 0, 0]
    s[10:14] = [np.inf, -np.inf, 1e6, -1e6]
    direct = np.array([fg.fuzzy_gain_direct(a, b) for a, b in zip(s, s_dot, strict=True)])
    for k_f in (direct, surface(s, s_dot), fg.infer_gain(s, s_dot)):
        assert np.all((k_f >= fg.K_F_MIN) & (k_f <= fg.K_F_MAX))


def test_inputs_outside_the_universes_are_clipped(surface) -> None:
    cases = [
        (-1e3, 0.0, -150.0, 0.0),
        (400.0, 3e10, 150.0, 1.5e10),
        (7.0, -5e10, 7.0, -1e10),
        (-30.0, np.inf, -30.0, 1.5e10),
        (np.inf, -np.inf, 150.0, -1e10),
    ]
    for s, s_dot, s_in, s_dot_in in cases:
        assert fg.fuzzy_gain_direct(s, s_dot) == pytest.approx(
            fg.fuzzy_gain_direct(s_in, s_dot_in), abs=1e-12
        )
        assert surface(s, s_dot) == surface(s_in, s_dot_in)


def test_vectorised_inference_equals_control_system_simulation() -> None:
    """infer_gain re-implements skfuzzy's inference (cut-point insertion, polyline centroid);
    it must agree with ControlSystemSimulation to rounding, also at the special places: set
    peaks and feet, ṡ = 0 and the universe ends, where cuts are exactly 0 or 1."""
    rng = np.random.default_rng(2)
    s = np.concatenate(
        [
            rng.uniform(-160, 160, 40),
            rng.uniform(-3, 3, 10),
            [0, 0, 50, -100, 150, -150, 25, 12.5, 149.9, 0.01],
        ]
    )
    s_dot = np.concatenate(
        [
            rng.uniform(-1.2e10, 1.6e10, 40),
            rng.uniform(-1e3, 1e3, 10),
            [0, 1.5e10, -1e10, 0, 7.5e9, -5e9, 0, 1e-3, -1e9, 3e9],
        ]
    )
    direct = np.array([fg.fuzzy_gain_direct(a, b) for a, b in zip(s, s_dot, strict=True)])
    np.testing.assert_allclose(fg.infer_gain(s, s_dot), direct, rtol=0, atol=1e-9)


def test_surface_nodes_equal_direct_inference(surface) -> None:
    rng = np.random.default_rng(3)
    i = rng.integers(0, surface.s_grid.size, 40)
    j = rng.integers(0, surface.s_dot_grid.size, 40)
    j[:10] = int(np.flatnonzero(surface.s_dot_grid == 0.0)[0])  # the row a vehicle lives on
    direct = [
        fg.fuzzy_gain_direct(surface.s_grid[a], surface.s_dot_grid[b])
        for a, b in zip(i, j, strict=True)
    ]
    np.testing.assert_allclose(surface.table[i, j], direct, rtol=0, atol=1e-9)
    # the kernel reproduces the table at every node
    ss, dd = np.meshgrid(surface.s_grid, surface.s_dot_grid, indexing="ij")
    np.testing.assert_allclose(surface(ss, dd), surface.table, rtol=0, atol=1e-12)


def test_interpolation_agrees_with_direct_at_random_points(surface) -> None:
    rng = np.random.default_rng(4)
    s = np.concatenate([rng.uniform(-150, 150, 140), rng.uniform(-10, 10, 60)])
    s_dot = np.concatenate([rng.uniform(-1e10, 1.5e10, 140), rng.uniform(-1e4, 1e4, 60)])
    direct = np.array([fg.fuzzy_gain_direct(a, b) for a, b in zip(s, s_dot, strict=True)])
    error = np.abs(surface(s, s_dot) - direct)
    assert error.max() < INTERPOLATION_TOL
    assert error[140:].max() < NEAR_TOL


def test_interpolation_error_on_the_kinks_and_near_zero(surface) -> None:
    """Many points against the vectorised inference (itself tested equal to skfuzzy): uniform,
    on the min-switching diagonals (the worst places), and in a vehicle's range."""
    rng = np.random.default_rng(5)
    n = 20_000
    band = rng.integers(0, 6, n)
    u = rng.random(n)
    t = np.clip(np.where(rng.random(n) < 0.5, u, 1 - u) + rng.normal(0, 1e-4, n), 0, 1)
    s_kink = -150 + 50 * band + 50 * u
    s_dot_kink = np.where(rng.random(n) < 0.5, 1.5e10 * t, -1e10 * t)
    s = np.concatenate([rng.uniform(-150, 150, n), s_kink])
    s_dot = np.concatenate([rng.uniform(-1e10, 1.5e10, n), s_dot_kink])
    assert np.abs(surface(s, s_dot) - fg.infer_gain(s, s_dot)).max() < INTERPOLATION_TOL
    s_near = rng.uniform(-10, 10, n)
    s_dot_near = rng.choice([-1, 1], n) * 10 ** rng.uniform(-3, 4, n)
    error = np.abs(surface(s_near, s_dot_near) - fg.infer_gain(s_near, s_dot_near))
    assert error.max() < NEAR_TOL


def test_symmetries_of_table_1(surface) -> None:
    """Row Z of Table 1 is a palindrome and row P is row N reversed. With s sets symmetric about
    0 and the ṡ sets peaking at -1e10, 0, 1.5e10 this gives K_f(s, 0) = K_f(−s, 0) and, for
    ṡ <= 0, K_f(s, ṡ) = K_f(−s, −1.5 ṡ) (that map takes μ_N to μ_P and keeps μ_Z)."""
    assert TABLE_1["Z"] == TABLE_1["Z"][::-1]
    assert TABLE_1["P"] == TABLE_1["N"][::-1]
    rng = np.random.default_rng(6)
    s = rng.uniform(-150, 150, 2000)
    s_dot = rng.uniform(-1e10, 0, 2000)
    zero = np.zeros_like(s)
    np.testing.assert_allclose(fg.infer_gain(s, zero), fg.infer_gain(-s, zero), atol=1e-9)
    np.testing.assert_allclose(
        fg.infer_gain(s, s_dot), fg.infer_gain(-s, -1.5 * s_dot), rtol=0, atol=1e-9
    )
    for a, b in zip(s[:5], s_dot[:5], strict=True):
        assert fg.fuzzy_gain_direct(a, b) == pytest.approx(
            fg.fuzzy_gain_direct(-a, -1.5 * b), abs=1e-9
        )
    # the grid mirrors too, so the interpolated surface keeps both symmetries
    np.testing.assert_allclose(surface(s, zero), surface(-s, zero), rtol=0, atol=1e-9)
    np.testing.assert_allclose(surface(s, s_dot), surface(-s, -1.5 * s_dot), rtol=0, atol=1e-9)


def test_surface_object(surface) -> None:
    assert fg.fuzzy_gain_surface() is surface
    for arr in (surface.s_grid, surface.s_dot_grid, surface.table):
        assert not arr.flags.writeable
    assert surface.s_grid[0] == fg.S_MIN and surface.s_grid[-1] == fg.S_MAX
    assert surface.s_dot_grid[0] == fg.S_DOT_MIN and surface.s_dot_grid[-1] == fg.S_DOT_MAX
    assert {0.0, *S_PEAKS.values()} <= set(surface.s_grid)
    assert set(S_DOT_PEAKS.values()) <= set(surface.s_dot_grid)
    s = np.array([[0.3, -4.0], [120.0, 1e3]])
    s_dot = np.array([1.0, -2e9])
    vector = surface(s, s_dot)
    assert vector.shape == (2, 2)
    assert vector[1, 0] == fg.fuzzy_gain(
        120.0, 1.0, surface.s_grid, surface.s_dot_grid, surface.table
    )
    assert np.isnan(surface(np.nan, 0.0)) and np.isnan(surface(0.0, np.nan))
    with pytest.raises(ValueError, match="table has shape"):
        fg.FuzzyGainSurface(surface.s_grid, surface.s_dot_grid, surface.table[:-1])
    with pytest.raises(ValueError, match="strictly increasing"):
        fg.build_surface(np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="NaN"):
        fg.infer_gain(np.array([np.nan]), np.array([0.0]))
    with pytest.raises(ValueError, match="one shape"):
        fg.infer_gain(np.zeros(2), np.zeros(3))


def test_kernel_runs_inside_a_compiled_loop(surface) -> None:
    """The closed loop calls the kernel from numba code, per DOF per step."""

    @njit
    def six_dof(s, s_dot, s_grid, s_dot_grid, table):
        out = np.empty(6)
        for i in range(6):
            out[i] = fg.fuzzy_gain(s[i], s_dot[i], s_grid, s_dot_grid, table)
        return out

    s = np.array([0.0, 1.0, 5.0, -5.0, 60.0, -200.0])
    s_dot = np.array([0.0, 0.0, 0.0, 1e2, -3e9, 2e10])
    gains = six_dof(s, s_dot, surface.s_grid, surface.s_dot_grid, surface.table)
    np.testing.assert_array_equal(gains, surface(s, s_dot))
