"""Region metrics for every shape: the distance to the region against hand computations, and
``inside_region_fraction``, ``max_excess_m``, convergence and ``max_axis_error_m`` from it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from odin_sim.control.regions import BoxRegion, EllipsoidRegion, RegionSet, SphereRegion
from odin_sim.runs import cli
from odin_sim.runs.config.scenario import SCENARIO_DIR
from odin_sim.runs.metrics.run_metrics import compute_metrics
from odin_sim.runs.signals import RunSignals

NAN = float("nan")


def signals_of(error: np.ndarray, region: object, rate_hz: float = 10.0) -> RunSignals:
    """Zero signals except the position error (N, 3) [m], at ``rate_hz``, no window."""
    n = error.shape[0]
    radius = NAN if region is None else float(region.bounding_radius_m)  # type: ignore[attr-defined]
    return RunSignals(
        time_s=np.arange(n) / rate_hz,
        eta=np.zeros((n, 6)),
        nu=np.zeros((n, 6)),
        position_desired=np.zeros((n, 3)),
        position_error=np.asarray(error, dtype=float),
        wrench_command=np.zeros((n, 6)),
        wrench_realized=np.zeros((n, 6)),
        thrust_command=np.zeros((n, 8)),
        thrust=np.zeros((n, 8)),
        current=np.zeros((n, 3)),
        sliding=np.zeros((n, 6)),
        region_radius_m=radius,
        perturbation_window_s=(NAN, NAN),
        region=region,  # type: ignore[arg-type]
    )


# --------------------------------------------------------------------------- distances by hand


def test_sphere_distance_is_norm_minus_radius() -> None:
    region = SphereRegion(0.2)
    dp = np.array([[0.3, 0.4, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, -0.2]])
    assert region.distance(dp) == pytest.approx([0.3, 0.0, 0.0], abs=1e-15)
    assert region.distance(np.array([0.0, 0.6, 0.8])) == pytest.approx(0.8)


def test_box_distance_is_euclidean_to_the_nearest_face_edge_or_corner() -> None:
    region = BoxRegion((0.2, 0.3, 0.4))
    dp = np.array(
        [
            [0.5, 0.1, 0.0],  # face: 0.3
            [0.5, -0.7, 0.0],  # edge: hypot(0.3, 0.4) = 0.5
            [-0.3, 0.5, 0.6],  # corner: √(0.1² + 0.2² + 0.2²) = 0.3
            [0.19, -0.29, 0.39],  # inside
        ]
    )
    assert region.distance(dp) == pytest.approx([0.3, 0.5, 0.3, 0.0], abs=1e-15)


def test_a_free_box_axis_adds_nothing_to_the_distance() -> None:
    region = BoxRegion((0.2, 0.2, math.inf))
    assert region.distance(np.array([0.5, 0.6, 1e6])) == pytest.approx(0.5)  # hypot(0.3, 0.4)
    assert region.distance(np.array([0.1, -0.1, -1e9])) == 0.0
    assert region.bounding_radius_m == math.inf


def test_ellipsoid_distance_along_an_outward_normal_is_the_offset() -> None:
    """For a convex set, the nearest point of x₀ + δ n (x₀ on the boundary, n its outward unit
    normal ∝ x₀ / a²) is x₀: the distance is δ. The algebraic f would give something else."""
    a = np.array([0.4, 0.2, 0.1])
    region = EllipsoidRegion(a)
    rng = np.random.default_rng(3)
    u = rng.normal(size=(500, 3))
    x0 = a * u / np.linalg.norm(u, axis=1, keepdims=True)  # on the boundary
    n = x0 / a**2
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    delta = rng.uniform(1e-4, 2.0, size=500)
    d = region.distance(x0 + delta[:, None] * n)
    assert d == pytest.approx(delta, rel=1e-10, abs=1e-12)
    # on an axis: beyond the semi-axis by the offset
    assert region.distance(np.array([0.0, -0.5, 0.0])) == pytest.approx(0.3)
    assert region.distance(0.5 * x0[:10]) == pytest.approx(np.zeros(10))
    # the algebraic value is not a distance: f = (0.5/0.2)² − 1 = 5.25 at 0.3 m
    assert region.distance(np.array([0.0, 0.5, 0.0])) == pytest.approx(0.3)


def test_ellipsoid_distance_is_fast_on_a_paper_length_run() -> None:
    import time

    dp = np.random.default_rng(0).normal(scale=0.5, size=(270_000, 3))
    start = time.process_time()  # CPU time: the machine is shared, wall time is not ours
    EllipsoidRegion((0.4, 0.2, 0.1)).distance(dp)
    assert time.process_time() - start < 2.0  # about 0.2 s of CPU


def test_set_distance_is_the_largest_member_distance_and_a_lower_bound() -> None:
    sphere, box = SphereRegion(0.25), BoxRegion((0.2, 0.2, 0.2))
    both = RegionSet((sphere, box))
    # (0.5, 0, 0): sphere 0.25, box 0.3; the nearest point of the set, (0.2, 0, 0), is 0.3 away
    assert both.distance(np.array([0.5, 0.0, 0.0])) == pytest.approx(0.3)
    # (0.5, 0.5, 0.5): sphere √0.75 − 0.25, box √3 · 0.3
    assert both.distance(np.array([0.5, 0.5, 0.5])) == pytest.approx(math.sqrt(0.75) - 0.25)
    # lower bound: never above the distance to a dense sample of the intersection
    grid = np.stack(np.meshgrid(*[np.linspace(-0.2, 0.2, 21)] * 3), axis=-1).reshape(-1, 3)
    members = grid[np.linalg.norm(grid, axis=1) <= 0.25]
    points = np.random.default_rng(5).uniform(-0.8, 0.8, size=(200, 3))
    brute = np.min(np.linalg.norm(points[:, None, :] - members[None, :, :], axis=2), axis=1)
    d = both.distance(points)
    assert np.all(d <= brute + 1e-12)
    assert np.all((d == 0) == both.contains(points))


# --------------------------------------------------------------------------- metrics


def test_box_metrics_use_the_box_not_its_bounding_sphere() -> None:
    region = BoxRegion((0.2, 0.2, 0.2))
    # 0.3 m on x: 0.1 m beyond the box, inside its bounding sphere (0.346 m); then the corner
    # (0.25, 0.25, 0.25): √3 · 0.05 = 0.0866 m beyond; then inside at (0.205, 0, 0)
    error = np.array([[0.3, 0, 0]] * 4 + [[0.25, 0.25, 0.25]] * 4 + [[0.205, 0, 0]] * 2)
    m = compute_metrics(signals_of(error, region))
    assert m["max_excess_m"] == pytest.approx(0.1)
    assert m["inside_region_fraction"] == pytest.approx(0.2)  # 0.005 m ≤ τ = 0.01 m
    assert m["convergence_time_s"] == pytest.approx(0.8)  # from sample 8 at 10 Hz
    assert m["max_error_m"] == pytest.approx(math.sqrt(3) * 0.25)
    assert m["max_axis_error_m"] == pytest.approx(0.3)


def test_ellipsoid_metrics_use_the_point_to_ellipsoid_distance() -> None:
    region = EllipsoidRegion((0.4, 0.2, 0.1))
    # 0.3 m beyond the y semi-axis, then 0.005 m beyond the z semi-axis (inside with τ)
    error = np.array([[0, 0.5, 0]] * 3 + [[0, 0, 0.105]] * 7)
    m = compute_metrics(signals_of(error, region))
    assert m["max_excess_m"] == pytest.approx(0.3)
    assert m["inside_region_fraction"] == pytest.approx(0.7)
    assert m["convergence_time_s"] == pytest.approx(0.3)
    assert m["convergence_threshold_axis_m"] == pytest.approx({"x": 0.41, "y": 0.21, "z": 0.11})
    assert m["convergence_time_axis_s"]["y"] == pytest.approx(0.3)


def test_set_metrics_use_the_largest_member_distance() -> None:
    region = RegionSet((SphereRegion(0.25), BoxRegion((0.2, 0.2, math.inf))))
    # (0, 0, 0.3): only the sphere is left, by 0.05 m; (0.3, 0, 0): the box by 0.1 m
    error = np.array([[0, 0, 0.3]] * 5 + [[0.3, 0, 0]] * 5)
    m = compute_metrics(signals_of(error, region))
    assert m["max_excess_m"] == pytest.approx(0.1)
    assert m["inside_region_fraction"] == 0.0
    assert m["whole_run"]["max_excess_m"] == pytest.approx(0.1)


def test_max_axis_error_is_the_per_axis_figure_of_a_diagonal_error() -> None:
    """Under the diagonal current the error has three equal components: ‖e‖ = √3 |e_i|."""
    error = np.tile([0.05, -0.05, 0.05], (20, 1)) * np.linspace(0, 1, 20)[:, None]
    m = compute_metrics(signals_of(error, None))
    assert m["max_error_m"] == pytest.approx(math.sqrt(3) * 0.05)
    assert m["max_axis_error_m"] == pytest.approx(0.05)
    assert m["max_error_axis_m"] == pytest.approx({"x": 0.05, "y": 0.05, "z": 0.05})
    assert m["whole_run"]["max_axis_error_m"] == pytest.approx(0.05)


def test_a_box_with_a_free_axis_runs_end_to_end(tmp_path: Path) -> None:
    """The scenario schema allows inf; the run used to die after simulating (exit 1)."""
    text = (SCENARIO_DIR / "station-keeping.toml").read_text()
    text = text.replace('shape = "sphere"\nradius_m = 0.2', 'shape = "box"\n'
                        "half_sizes_m = [0.2, 0.2, inf]")  # fmt: skip
    assert "inf]" in text
    path = tmp_path / "free-z.toml"
    path.write_text(text)
    out = tmp_path / "out"
    argv = ["run", str(path), "-c", "region_stsmc", "--out", str(out), "-q",
            "--set", "duration_s=2", "--set", "current.window.start_s=0.5",
            "--set", "current.window.end_s=1.5", "--set", "current.window.ramp_s=0.2"]  # fmt: skip
    assert cli.main(argv) == 0
    import json

    m = json.loads((out / "metrics.json").read_text())["runs"]["region_stsmc"]
    assert m["region_radius_m"] is None  # unbounded
    assert m["distance_to"] == "region"
    assert m["convergence_threshold_axis_m"]["z"] is None  # free axis
    assert m["max_excess_m"] is not None and m["max_excess_m"] >= 0.0
