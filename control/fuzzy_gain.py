"""Fuzzy gain :math:`K_f(s, \\dot s)` of the fuzzy sliding-mode controller (Eq. 38).

The fuzzy SMC of Putranti & Ismail (Eq. 38) switches with a gain read from a Mamdani system,

.. math::

    \\tau_i = -K_f(s_i, \\dot s_i)\\,\\operatorname{sgn}(s_i) + k_s \\int \\nu_{r,i}\\,dt,

per DOF :math:`i`. This module is that Mamdani system and nothing else (the control law lives
with the controller). What the paper fixes (Section 3.4.2, Table 1, Fig. 3):

- input :math:`s \\in [-150, 150]`, 7 triangular sets NL NM NS Z PS PM PL;
- input :math:`\\dot s \\in [-10^{10}, 1.5 \\cdot 10^{10}]`, 3 triangular sets N Z P;
- output :math:`K_f \\in [5, 25]`, 3 ``gauss2mf`` sets Small Medium Large;
- the 21 rules of Table 1 (below, :data:`RULE_TABLE`); min for AND and implication, max for
  aggregation (Mamdani); centroid defuzzification.

Our assumptions, where the paper gives no number (each is a named constant below):

- The s sets are evenly spaced: peaks every 50 from −150 to 150, feet at the neighbouring
  peaks (NL and PL are shoulders at the universe's ends).
- The ṡ sets peak at the universe's ends and at ṡ = 0 (:data:`S_DOT_Z_PEAK`): N = (−1e10,
  −1e10, 0), Z = (−1e10, 0, 1.5e10), P = (0, 1.5e10, 1.5e10). "Zero" means ṡ = 0, and the rule
  base's structure (a small gain where s and ṡ have opposite signs, i.e. the state approaches
  the surface) needs it. Evenly spaced peaks (MATLAB's default) would put Z's peak at
  2.5e9 instead; for any realistic ṡ (≪ 1e10) the difference is that the state would sit at
  μ_Z = 0.8, μ_N = 0.2 instead of μ_Z = 1.
- The output sets are ``gauss2mf(x, m1, σ, m2, σ)`` (membership 1 on the plateau [m1, m2],
  Gaussian flanks of standard deviation σ), :data:`K_F_SETS`:
  Small (5, 3, 7, 3), Medium (14, 3, 16, 3), Large (23, 3, 25, 3). The plateaus sit at the
  bottom, middle and top of [5, 25]; σ = 3 makes neighbouring sets cross at membership ≈ 0.5
  midway between plateaus, as the triangular input partitions do. With a single rule fully
  active the centroid gives K_f ≈ 8.2 (Small), 15 (Medium) and 21.8 (Large): a centroid never
  reaches the universe's ends.
- Discretisation (skfuzzy works on sampled universes and interpolates linearly): s every 1,
  ṡ every 1e9, K_f every 0.1 (:data:`S_UNIVERSE_STEP`, ...). Every triangle's corner is a
  sample (the ṡ universe, 25e9 wide, needs only its 26 samples for that), so the input sets
  are represented exactly; the output step keeps the linear interpolation of the Gaussians
  within 2e-4 in membership (h²/8σ²). skfuzzy inserts the points where a set crosses its cut
  level before taking the centroid, so the clipping itself is exact.
- Inputs outside the universes are clipped to them (skfuzzy's ``clip_to_bounds``; the
  interpolating kernel does the same): |s| > 150 acts as |s| = 150.

Run time. One skfuzzy ``ControlSystemSimulation`` evaluation (:func:`fuzzy_gain_direct`, the
reference) costs ~10 ms, hopeless for 6 DOF at 1 kHz. So :func:`fuzzy_gain_surface` tabulates
the surface once per process (~0.3 s) on a tensor grid, by the same inference vectorised
with skfuzzy's primitives (:func:`infer_gain`, ~3 µs a point, equal to the reference to
1e-13), and the ``@njit`` kernel :func:`fuzzy_gain` interpolates it bilinearly. The grid
(:func:`default_grids`, 927 × 237) is non-uniform, hence a bisection for the cell. It holds
every set peak (the surface's kinks at ṡ = 0), is graded towards the peaks, where a vanishing
cut level moves the centroid fastest, and is finest near s = 0 and ṡ = 0, where a vehicle's
sliding variable lives (|s| a few m/s, |ṡ| ≪ 1e10: μ_Z(ṡ) ≈ 1). Measured interpolation
error: at most 0.034 over the domain (on the diagonals where the min of two memberships
switches, which no tensor grid follows), 2e-4 for |s| <= 10, |ṡ| <= 1e4.
"""

from __future__ import annotations

import functools
import itertools
import warnings
from typing import Final

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from odin_sim.control.fuzzy_surface import FuzzyGainSurface, check_grid, fuzzy_gain

__all__ = [
    "GRID_CELL_GROWTH",
    "GRID_CELL_MAX",
    "GRID_CELL_MIN",
    "K_F_LABELS",
    "K_F_MAX",
    "K_F_MIN",
    "K_F_SETS",
    "K_F_SIGMA",
    "K_F_UNIVERSE_STEP",
    "RULE_TABLE",
    "S_DOT_LABELS",
    "S_DOT_MAX",
    "S_DOT_MIN",
    "S_DOT_UNIVERSE_STEP",
    "S_DOT_Z_PEAK",
    "S_GRID_FINE_HALF_WIDTH",
    "S_GRID_FINE_STEP",
    "S_GRID_ZERO_LEVELS",
    "S_LABELS",
    "S_MAX",
    "S_MIN",
    "S_UNIVERSE_STEP",
    "FuzzyGainSurface",
    "build_surface",
    "control_system",
    "default_grids",
    "fuzzy_gain",
    "fuzzy_gain_direct",
    "fuzzy_gain_surface",
    "infer_gain",
    "input_sets",
    "output_activations",
    "universes",
]

# --- Input s (the paper's range, our even spacing) -------------------------------------------
S_MIN: Final[float] = -150.0
"""Lower end of the s universe [m/s or rad/s] (paper, Section 3.4.2)."""
S_MAX: Final[float] = 150.0
"""Upper end of the s universe [m/s or rad/s] (paper)."""
S_LABELS: Final[tuple[str, ...]] = ("NL", "NM", "NS", "Z", "PS", "PM", "PL")
"""The 7 triangular sets of s, evenly spaced from S_MIN to S_MAX (spacing 50)."""
S_UNIVERSE_STEP: Final[float] = 1.0
"""Sampling step of the s universe [same unit as s]; every triangle corner is a sample."""

# --- Input ṡ (the paper's range, Z peaking at 0) ---------------------------------------------
S_DOT_MIN: Final[float] = -1.0e10
"""Lower end of the ṡ universe [m/s² or rad/s²] (paper)."""
S_DOT_MAX: Final[float] = 1.5e10
"""Upper end of the ṡ universe [m/s² or rad/s²] (paper)."""
S_DOT_LABELS: Final[tuple[str, ...]] = ("N", "Z", "P")
"""The 3 triangular sets of ṡ: N = (min, min, Z peak), Z = (min, Z peak, max), P likewise."""
S_DOT_Z_PEAK: Final[float] = 0.0
"""Peak of the ṡ set Z (our assumption, see the module docstring)."""
S_DOT_UNIVERSE_STEP: Final[float] = 1.0e9
"""Sampling step of the ṡ universe; S_DOT_MIN, S_DOT_Z_PEAK and S_DOT_MAX are samples."""

# --- Output K_f (the paper's range, our gauss2mf parameters) ---------------------------------
K_F_MIN: Final[float] = 5.0
"""Lower end of the K_f universe [N or N·m] (paper)."""
K_F_MAX: Final[float] = 25.0
"""Upper end of the K_f universe [N or N·m] (paper)."""
K_F_LABELS: Final[tuple[str, ...]] = ("Small", "Medium", "Large")
"""The 3 gauss2mf output sets."""
K_F_SIGMA: Final[float] = 3.0
"""Standard deviation of every gauss2mf flank [N or N·m] (our assumption)."""
K_F_SETS: Final[dict[str, tuple[float, float, float, float]]] = {
    "Small": (5.0, K_F_SIGMA, 7.0, K_F_SIGMA),
    "Medium": (14.0, K_F_SIGMA, 16.0, K_F_SIGMA),
    "Large": (23.0, K_F_SIGMA, 25.0, K_F_SIGMA),
}
"""``gauss2mf`` parameters (mean1, sigma1, mean2, sigma2) of the output sets (our assumption)."""
K_F_UNIVERSE_STEP: Final[float] = 0.1
"""Sampling step of the K_f universe [N or N·m]."""

# --- Rule base (Table 1) ---------------------------------------------------------------------
RULE_TABLE: Final[dict[str, tuple[str, ...]]] = {
    "N": ("Large", "Large", "Large", "Medium", "Small", "Medium", "Large"),
    "Z": ("Large", "Large", "Medium", "Small", "Medium", "Large", "Large"),
    "P": ("Large", "Medium", "Small", "Medium", "Large", "Large", "Large"),
}
"""Table 1: for each ṡ set (row), the output set for s = NL, NM, NS, Z, PS, PM, PL."""

# --- Interpolation grid (see default_grids) --------------------------------------------------
GRID_CELL_MIN: Final[float] = 0.002
"""Grid cell width at a set's peak, in membership units (0.1 in s, 2e7 / 3e7 in ṡ)."""
GRID_CELL_GROWTH: Final[float] = 0.1
"""Growth of the grid cell width per unit of membership away from the nearest peak."""
GRID_CELL_MAX: Final[float] = 0.01
"""Largest grid cell width, in membership units (0.5 in s, 1e8 / 1.5e8 in ṡ)."""
S_GRID_FINE_HALF_WIDTH: Final[float] = 10.0
"""Half-width of the band around s = 0 sampled at S_GRID_FINE_STEP [m/s or rad/s]."""
S_GRID_FINE_STEP: Final[float] = 0.1
"""Grid step in s on [-S_GRID_FINE_HALF_WIDTH, S_GRID_FINE_HALF_WIDTH] [m/s or rad/s]."""
S_GRID_ZERO_LEVELS: Final[int] = 10
"""Extra s nodes at ±S_GRID_FINE_STEP · 2^-j, j = 1..10: K_f(s, 0) has unbounded curvature at
s = 0, where the Medium cut level (|s| / 50) vanishes."""
_GRID_MERGE_TOL: Final[float] = 1e-9
"""Nodes closer than this fraction of the universe's width to their predecessor are merged."""
_BUILD_CHUNK: Final[int] = 1024
"""Cut triples per vectorised batch in :func:`_gain_from_cuts` (bounds memory, fits caches)."""


def _sampled(lo: float, hi: float, step: float) -> np.ndarray:
    """Samples lo, lo + step, ..., hi, both ends exact (``(hi - lo) / step`` an integer)."""
    return np.linspace(lo, hi, round((hi - lo) / step) + 1)


def universes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sampled universes of s, ṡ and K_f.

    Returns
    -------
    s_universe : (301,) samples [m/s or rad/s]
    s_dot_universe : (26,) samples [m/s² or rad/s²]
    k_f_universe : (201,) samples [N or N·m]
    """
    return (
        _sampled(S_MIN, S_MAX, S_UNIVERSE_STEP),
        _sampled(S_DOT_MIN, S_DOT_MAX, S_DOT_UNIVERSE_STEP),
        _sampled(K_F_MIN, K_F_MAX, K_F_UNIVERSE_STEP),
    )


def input_sets() -> tuple[dict[str, tuple[float, float, float]], dict[str, tuple[float, ...]]]:
    """``trimf`` corners (a, b, c) of the s sets and of the ṡ sets, keyed by label.

    Returns
    -------
    s_sets : dict[str, tuple[float, float, float]]
        The seven s sets (``S_LABELS``, NL … PL), evenly spaced on the s universe, their end
        corners clipped to it [m/s or rad/s].
    s_dot_sets : dict[str, tuple[float, ...]]
        The three ṡ sets (``S_DOT_LABELS``: N, Z, P) [m/s² or rad/s²], Z peaking at
        ``S_DOT_Z_PEAK``.
    """
    spacing = (S_MAX - S_MIN) / (len(S_LABELS) - 1)
    s_sets = {}
    for k, label in enumerate(S_LABELS):
        peak = S_MIN + k * spacing
        s_sets[label] = (max(peak - spacing, S_MIN), peak, min(peak + spacing, S_MAX))
    z = S_DOT_Z_PEAK
    corners = [(S_DOT_MIN, S_DOT_MIN, z), (S_DOT_MIN, z, S_DOT_MAX), (z, S_DOT_MAX, S_DOT_MAX)]
    return s_sets, dict(zip(S_DOT_LABELS, corners, strict=True))


@functools.lru_cache(maxsize=1)
def _membership_arrays() -> tuple[dict[str, np.ndarray], ...]:
    """Sampled membership functions of the s, ṡ and K_f sets on their universes (read-only)."""
    s_u, s_dot_u, k_u = universes()
    s_sets, s_dot_sets = input_sets()
    s_mf = {label: fuzz.trimf(s_u, list(abc)) for label, abc in s_sets.items()}
    s_dot_mf = {label: fuzz.trimf(s_dot_u, list(abc)) for label, abc in s_dot_sets.items()}
    k_mf = {label: fuzz.gauss2mf(k_u, *p) for label, p in K_F_SETS.items()}
    for table in (s_mf, s_dot_mf, k_mf):
        for mf in table.values():
            mf.flags.writeable = False
    return s_mf, s_dot_mf, k_mf


@functools.lru_cache(maxsize=1)
def _output_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, list]:
    """K_f universe, (3, U) sampled sets, polyline area/moment weights, and the sets' flanks.

    The flanks are, per set, the samples up to its first 1 (increasing) and, reversed, the
    samples from its last 1 on (increasing); :func:`_centroid_of_cuts` relies on their strict
    monotonicity and on positive samples, checked here.
    """
    _, _, x = universes()
    _, _, k_mf = _membership_arrays()
    mfs = np.stack([k_mf[label] for label in K_F_LABELS])
    h = np.diff(x)
    w_area = np.zeros(x.size)
    w_area[:-1] += 0.5 * h
    w_area[1:] += 0.5 * h
    w_moment = np.zeros(x.size)
    w_moment[:-1] += 0.5 * h * x[:-1] + h * h / 6.0
    w_moment[1:] += 0.5 * h * x[:-1] + h * h / 3.0
    flanks = []
    for label, mf in zip(K_F_LABELS, mfs, strict=True):
        top = np.flatnonzero(mf == 1.0)
        rise, fall_reversed = mf[: top[0] + 1], mf[top[-1] :][::-1].copy()
        if not (
            np.all(mf > 0.0)
            and np.all(mf[top[0] : top[-1] + 1] == 1.0)
            and np.all(np.diff(rise) > 0.0)
            and np.all(np.diff(fall_reversed) > 0.0)
        ):
            raise ValueError(
                f"K_F_SETS[{label!r}] must sample as positive, rising, a plateau of ones, falling"
            )
        flanks.append((rise, fall_reversed))
    for arr in (mfs, w_area, w_moment):
        arr.flags.writeable = False
    return x, mfs, w_area, w_moment, flanks


@functools.lru_cache(maxsize=1)
def control_system() -> ctrl.ControlSystem:
    """The skfuzzy Mamdani ``ControlSystem`` (antecedents ``s``, ``s_dot``; consequent ``K_f``).

    Returns
    -------
    skfuzzy.control.ControlSystem
        Table 1's rules on the sampled universes, centroid defuzzification; built once per
        process (cached).
    """
    s_u, s_dot_u, k_u = universes()
    s_mf, s_dot_mf, k_mf = _membership_arrays()
    s = ctrl.Antecedent(s_u, "s")
    s_dot = ctrl.Antecedent(s_dot_u, "s_dot")
    k_f = ctrl.Consequent(k_u, "K_f", defuzzify_method="centroid")
    for label, mf in s_mf.items():
        s[label] = mf
    for label, mf in s_dot_mf.items():
        s_dot[label] = mf
    for label, mf in k_mf.items():
        k_f[label] = mf
    rules = [
        ctrl.Rule(s[s_label] & s_dot[row], k_f[out], label=f"{row}/{s_label}")
        for row, outputs in RULE_TABLE.items()
        for s_label, out in zip(S_LABELS, outputs, strict=True)
    ]
    return ctrl.ControlSystem(rules)


@functools.lru_cache(maxsize=1)
def _simulation() -> ctrl.ControlSystemSimulation:
    return ctrl.ControlSystemSimulation(control_system(), clip_to_bounds=True, cache=False)


def fuzzy_gain_direct(s: float, s_dot: float) -> float:
    """K_f by skfuzzy's ``ControlSystemSimulation`` itself: the reference, ~10 ms a call.

    One simulation object is shared (cached); not thread-safe.

    Parameters
    ----------
    s : sliding variable of one DOF [m/s or rad/s]; clipped to [S_MIN, S_MAX]
    s_dot : its rate [m/s² or rad/s²]; clipped to [S_DOT_MIN, S_DOT_MAX]

    Returns
    -------
    K_f : switching gain [N or N·m], within [K_F_MIN, K_F_MAX]
    """
    if np.isnan(s) or np.isnan(s_dot):
        raise ValueError("s and s_dot must not be NaN (±inf is clipped like any input)")
    sim = _simulation()
    sim.input["s"] = float(s)
    sim.input["s_dot"] = float(s_dot)
    with warnings.catch_warnings():
        # skfuzzy 0.5 calls np.maximum(a, b, out) positionally, deprecated by NumPy 2.4
        warnings.filterwarnings("ignore", "Passing more than 2 positional", DeprecationWarning)
        sim.compute()
    return float(sim.output["K_f"])


def _fuzzify(s: np.ndarray, s_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Memberships (..., 7) of s in S_LABELS and (..., 3) of ṡ in S_DOT_LABELS, after clipping.

    As skfuzzy: ``interp_membership`` on the sampled sets, inputs clipped to the universes.
    """
    s_u, s_dot_u, _ = universes()
    s_mf, s_dot_mf, _ = _membership_arrays()
    s = np.clip(s, S_MIN, S_MAX)
    s_dot = np.clip(s_dot, S_DOT_MIN, S_DOT_MAX)
    mu_s = np.stack([fuzz.interp_membership(s_u, s_mf[lab], s) for lab in S_LABELS], axis=-1)
    mu_s_dot = np.stack(
        [fuzz.interp_membership(s_dot_u, s_dot_mf[lab], s_dot) for lab in S_DOT_LABELS], axis=-1
    )
    return mu_s, mu_s_dot


def _cuts(mu_s: np.ndarray, mu_s_dot: np.ndarray) -> np.ndarray:
    """Cut level of each output set, max over its rules of min(μ_s, μ_ṡ); broadcasts."""
    shape = np.broadcast_shapes(mu_s.shape[:-1], mu_s_dot.shape[:-1])
    cut = np.zeros((*shape, len(K_F_LABELS)))
    for r, (row, outputs) in enumerate(RULE_TABLE.items()):
        if row != S_DOT_LABELS[r]:
            raise ValueError(f"RULE_TABLE rows must follow S_DOT_LABELS {S_DOT_LABELS}")
        for c, out in enumerate(outputs):
            j = K_F_LABELS.index(out)
            np.fmax(cut[..., j], np.fmin(mu_s[..., c], mu_s_dot[..., r]), out=cut[..., j])
    return cut


def _finite_inputs(s: np.ndarray, s_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.asarray(s, dtype=np.float64)
    s_dot = np.asarray(s_dot, dtype=np.float64)
    if s.shape != s_dot.shape:
        raise ValueError(f"s and s_dot must have one shape, got {s.shape} and {s_dot.shape}")
    if np.isnan(s).any() or np.isnan(s_dot).any():
        raise ValueError("s and s_dot must not be NaN (±inf is clipped like any input)")
    return s, s_dot


def output_activations(s: np.ndarray, s_dot: np.ndarray) -> np.ndarray:
    """Cut level of each output set: the max over its rules of min(μ_s(s), μ_ṡ(ṡ)).

    Parameters
    ----------
    s, s_dot : inputs of one shape; clipped to their universes as skfuzzy does

    Returns
    -------
    (*s.shape, 3) cut levels in [0, 1], last axis in the order of :data:`K_F_LABELS`
    """
    return _cuts(*_fuzzify(*_finite_inputs(s, s_dot)))


def _centroid_of_cuts(cut: np.ndarray) -> np.ndarray:
    """Centroid of max_k min(cut_k, μ_k) exactly as skfuzzy computes it, for many cut triples.

    skfuzzy (``CrispValueCalculator.find_memberships``, ``defuzz.centroid``) adds to the sampled
    K_f universe the points where each set crosses its cut level (``_interp_universe_fast``),
    evaluates the aggregated membership there by linear interpolation, and integrates that
    polyline exactly. Here the same, one row per cut triple, without building the upsampled
    universe: the node polyline's area and moment are linear in its values (two dot products);
    each universe cell that holds inserted points then swaps its trapezoid for the pieces of
    the polyline through them. Each output set rises, has a plateau of exact ones and falls, so
    a cut level 0 < c crosses it at most once on each flank (none at c = 0: every sample is
    positive, so ``mf > 0`` never changes sign), found by bisection.

    Parameters
    ----------
    cut : (n, 3) cut levels in [0, 1], columns in the order of :data:`K_F_LABELS`

    Returns
    -------
    (n,) centroids [N or N·m]
    """
    x, mfs, w_area, w_moment, flanks = _output_tables()
    n_nodes = x.size
    y = np.minimum(cut[:, 0:1], mfs[0])
    clipped = np.empty_like(y)
    for j in range(1, len(K_F_LABELS)):
        np.minimum(cut[:, j : j + 1], mfs[j], out=clipped)
        np.maximum(y, clipped, out=y)
    area = y @ w_area
    moment = y @ w_moment

    # Cells holding inserted points: cell i of a rising flank has mf[i] < c <= mf[i + 1],
    # cell i of a falling flank has mf[i] >= c > mf[i + 1] (skfuzzy's sign change of mf >= c).
    cells, terms = [], []
    for j, (rise, fall_reversed) in enumerate(flanks):
        c = cut[:, j]
        i_rise = np.searchsorted(rise, c, side="left") - 1
        cells.append(np.where((c > 0.0) & (i_rise >= 0), i_rise, n_nodes))
        n_below = np.searchsorted(fall_reversed, c, side="left")
        cells.append(np.where((c > 0.0) & (n_below >= 1), n_nodes - 1 - n_below, n_nodes))
        terms += [j, j]
    cell = np.stack(cells, axis=1)
    term = np.array(terms)
    valid = cell < n_nodes
    i0 = np.minimum(cell, n_nodes - 2)
    x0, x1 = x[i0], x[i0 + 1]
    mf0, mf1 = mfs[term, i0], mfs[term, i0 + 1]
    level = cut[:, term]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(valid, x0 + (level - mf0) * (x1 - x0) / (mf1 - mf0), x0)
    # order the inserted points by cell, then abscissa
    order = np.lexsort((p, cell), axis=-1)
    cell = np.take_along_axis(cell, order, axis=1)
    p = np.take_along_axis(p, order, axis=1)
    valid = np.take_along_axis(valid, order, axis=1)
    i0 = np.minimum(cell, n_nodes - 2)
    y_p = np.minimum(cut[:, 0:1], fuzz.interp_membership(x, mfs[0], p))
    for j in range(1, len(K_F_LABELS)):
        np.maximum(
            y_p, np.minimum(cut[:, j : j + 1], fuzz.interp_membership(x, mfs[j], p)), out=y_p
        )
    rows = np.arange(cut.shape[0])[:, None]
    y0, y1 = y[rows, i0], y[rows, i0 + 1]
    same_prev = np.zeros_like(valid)
    same_prev[:, 1:] = valid[:, :-1] & (cell[:, :-1] == cell[:, 1:])
    same_next = np.zeros_like(valid)
    same_next[:, :-1] = same_prev[:, 1:]
    # piece ending at each inserted point, from the previous point of its cell
    xa = np.where(same_prev, np.roll(p, 1, axis=1), x[i0])
    ya = np.where(same_prev, np.roll(y_p, 1, axis=1), y0)
    d_area, d_moment = _piece(xa, ya, p, y_p)
    # piece from the last inserted point of a cell to the cell's right node
    last = valid & ~same_next
    a_last, m_last = _piece(p, y_p, x[i0 + 1], y1)
    # the cell's own trapezoid, once per cell
    first = valid & ~same_prev
    a_cell, m_cell = _piece(x[i0], y0, x[i0 + 1], y1)
    area += (
        np.where(valid, d_area, 0.0) + np.where(last, a_last, 0.0) - np.where(first, a_cell, 0.0)
    ).sum(axis=1)
    moment += (
        np.where(valid, d_moment, 0.0) + np.where(last, m_last, 0.0) - np.where(first, m_cell, 0.0)
    ).sum(axis=1)
    return moment / np.fmax(area, np.finfo(float).eps)


def _piece(
    xa: np.ndarray, ya: np.ndarray, xb: np.ndarray, yb: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Area and first moment of the segment (xa, ya)-(xb, yb) of a polyline (exact)."""
    h = xb - xa
    return 0.5 * h * (ya + yb), 0.5 * h * xa * (ya + yb) + h * h * (yb + 0.5 * ya) / 3.0


def _gain_from_cuts(cut: np.ndarray) -> np.ndarray:
    """Centroids for (n, 3) cut triples, each distinct triple computed once, in batches."""
    order = np.lexsort(cut.T[::-1])
    ordered = cut[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    distinct = ordered[new]
    gains = np.empty(len(distinct))
    for start in range(0, len(distinct), _BUILD_CHUNK):
        part = slice(start, start + _BUILD_CHUNK)
        gains[part] = _centroid_of_cuts(distinct[part])
    out = np.empty(len(order))
    out[order] = gains[np.cumsum(new) - 1]
    return out


def infer_gain(s: np.ndarray, s_dot: np.ndarray) -> np.ndarray:
    """K_f by the same Mamdani inference as :func:`fuzzy_gain_direct`, vectorised.

    Equal to skfuzzy's ``ControlSystemSimulation`` to rounding (~1e-13), about 3 µs a point.

    Parameters
    ----------
    s : sliding variables [m/s or rad/s], any shape; clipped to [S_MIN, S_MAX]
    s_dot : their rates [m/s² or rad/s²], shape of ``s``; clipped to [S_DOT_MIN, S_DOT_MAX]

    Returns
    -------
    K_f [N or N·m], shape of ``s``

    Raises
    ------
    ValueError : shapes differ, or an input is NaN
    """
    cut = output_activations(s, s_dot)
    return _gain_from_cuts(cut.reshape(-1, len(K_F_LABELS))).reshape(cut.shape[:-1])


def _graded_unit_nodes() -> np.ndarray:
    """Nodes on [0, 1], symmetric about 1/2, with cell width
    min(GRID_CELL_MAX, GRID_CELL_MIN + GRID_CELL_GROWTH · distance to the nearer end)."""
    half = [0.0]
    while half[-1] < 0.5:
        half.append(half[-1] + min(GRID_CELL_MAX, GRID_CELL_MIN + GRID_CELL_GROWTH * half[-1]))
    left = np.array(half[:-1])
    left = left[left < 0.5 - 0.5 * GRID_CELL_MIN]  # no sliver cell at the middle
    return np.concatenate([left, [0.5], (1.0 - left)[::-1]])


def _merged(parts: list[np.ndarray], tol: float) -> np.ndarray:
    """Sorted union of node arrays, nodes closer than ``tol`` to their predecessor dropped."""
    nodes = np.unique(np.concatenate(parts))
    keep = np.ones(nodes.size, dtype=bool)
    keep[1:] = np.diff(nodes) > tol
    return nodes[keep]


def default_grids() -> tuple[np.ndarray, np.ndarray]:
    """Interpolation nodes in s and in ṡ (increasing, spanning the universes).

    Between two neighbouring set peaks (where exactly two sets of the input are active and
    memberships are linear), the nodes sit at peak + u · (next peak − peak) for the graded
    fractions u of :func:`_graded_unit_nodes`: cells of GRID_CELL_MIN membership at the peaks,
    where a vanishing cut level moves the centroid fastest (about 40 N per unit of membership),
    growing to GRID_CELL_MAX. Every peak (the kinks of the surface at ṡ = 0) is a node, so are
    0 and the universe ends. s is also sampled every S_GRID_FINE_STEP on |s| <= 10 and at
    ±S_GRID_FINE_STEP · 2^-j near 0.

    Returns
    -------
    s_grid : (927,) nodes [m/s or rad/s]
    s_dot_grid : (237,) nodes [m/s² or rad/s²]
    """
    u = _graded_unit_nodes()
    s_sets, s_dot_sets = input_sets()
    s_peaks = [abc[1] for abc in s_sets.values()]
    k = round(S_GRID_FINE_HALF_WIDTH / S_GRID_FINE_STEP)
    s_parts = [lo + (hi - lo) * u for lo, hi in itertools.pairwise(s_peaks)]
    s_parts.append(S_GRID_FINE_STEP * np.arange(-k, k + 1, dtype=np.float64))
    zero = S_GRID_FINE_STEP * 0.5 ** np.arange(1, S_GRID_ZERO_LEVELS + 1)
    s_parts += [zero, -zero]
    s_dot_peaks = [abc[1] for abc in s_dot_sets.values()]
    s_dot_parts = [lo + (hi - lo) * u for lo, hi in itertools.pairwise(s_dot_peaks)]
    return (
        _merged(s_parts, _GRID_MERGE_TOL * (S_MAX - S_MIN)),
        _merged(s_dot_parts, _GRID_MERGE_TOL * (S_DOT_MAX - S_DOT_MIN)),
    )


def build_surface(s_grid: np.ndarray, s_dot_grid: np.ndarray) -> FuzzyGainSurface:
    """Tabulate K_f by the inference of :func:`infer_gain` on the grid ``s_grid × s_dot_grid``.

    Parameters
    ----------
    s_grid : (m,) increasing nodes [m/s or rad/s]
    s_dot_grid : (n,) increasing nodes [m/s² or rad/s²]

    Returns
    -------
    FuzzyGainSurface with ``table[i, j] = K_f(s_grid[i], s_dot_grid[j])`` [N or N·m]
    """
    s_grid = np.array(s_grid, dtype=np.float64)
    s_dot_grid = np.array(s_dot_grid, dtype=np.float64)
    check_grid("s_grid", s_grid)
    check_grid("s_dot_grid", s_dot_grid)
    mu_s, mu_s_dot = _fuzzify(s_grid, s_dot_grid)
    cut = _cuts(mu_s[:, None, :], mu_s_dot[None, :, :])
    table = _gain_from_cuts(cut.reshape(-1, len(K_F_LABELS))).reshape(cut.shape[:-1])
    for arr in (s_grid, s_dot_grid, table):
        arr.flags.writeable = False
    return FuzzyGainSurface(s_grid, s_dot_grid, table)


@functools.lru_cache(maxsize=1)
def fuzzy_gain_surface() -> FuzzyGainSurface:
    """The surface on :func:`default_grids`, built once per process (cached).

    Returns
    -------
    FuzzyGainSurface
        K_f [N or N m] on the default grids of s [m/s or rad/s] and ṡ [m/s² or rad/s²].
    """
    return build_surface(*default_grids())
