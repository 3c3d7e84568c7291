"""Accuracy under water-relative velocity feedback (the reading of every shipped scenario),
against closed forms, on the real simulator in a constant current V_c = 0.05 m/s on x, y, z.

With ν measured relative to the water, s → 0 holds the water-relative velocity at ν_r, so at
rest (ṗ = 0, water-relative velocity −V_c) the reference must equal −V_c:

- point controllers, ν_r,p = −λΔp: Δp = V_c/λ, |Δp| = |V_c|/λ = 0.0866 m (λ = 1 s⁻¹);
- region controller, λ_p = 0: ν_r,p = −αΔe = −2αk_p(|Δp|² − r²)Δp, so Δp ∥ V_c with
  |Δp| = x the root of 2αk_p(x² − r²)x = |V_c| (Table 2: x = 0.54996 m);
- region controller, printed Eq. 21 (λ_p = 1): λ_pΔp + αΔe = V_c, inside the region Δe = 0,
  so |Δp| = |V_c|/λ_p again (docs/formulation.md §7).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from odin_sim.control.regions import SphereRegion
from odin_sim.hydro.currents import ConstantCurrent, WindowedCurrent
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.loop.closed_loop import run

V_C = np.array([0.05, 0.05, 0.05])  # [m/s] in W
RADIUS = 0.2  # [m]
# The current ramps on over 1 s from t = 1 s, like the paper scenarios' (a step would make the
# (a + ρV)V̇_c force an impulse), and stays on.
CURRENT = WindowedCurrent(ConstantCurrent(tuple(V_C)), start_s=1.0, end_s=1e6, ramp_s=1.0)


@pytest.fixture
def scenario(scenario_factory) -> Callable[..., Scenario]:
    """``scenario(duration_s, **fields)``: water feedback in CURRENT, a sphere of RADIUS."""

    def make(duration_s: float, **overrides: object) -> Scenario:
        values: dict[str, object] = {
            "duration_s": duration_s,
            "velocity_feedback": "water",
            "region": SphereRegion(RADIUS),
            "current": CURRENT,
            "perturbation_window_s": (0.0, duration_s),
        }
        return scenario_factory(**{**values, **overrides})

    return make


def drift_root(alpha: float, kp: float, r: float, speed: float) -> float:
    """The real root x > r of 2αk_p(x² − r²)x = speed [m]."""
    roots = np.roots([2 * alpha * kp, 0.0, -2 * alpha * kp * r**2, -speed])
    real = roots[np.abs(roots.imag) < 1e-12].real
    return float(real[real > r][0])


def late_error(signals, since_s: float) -> np.ndarray:
    return signals.position_error[signals.time_s >= since_s]


@pytest.mark.parametrize("name", ["smc", "fuzzy_smc", "stsmc"])
def test_point_controllers_settle_at_vc_over_lambda(name: str, scenario) -> None:
    result = run(scenario(30.0), name)
    lam = result.gains.lam
    dp = late_error(result.signals, 20.0)
    # measured: within 1.6e-5 m of V_c/λ on every axis after 20 s (switching ripple)
    np.testing.assert_allclose(dp, np.broadcast_to(V_C / lam, dp.shape), rtol=0, atol=1e-4)
    assert np.linalg.norm(V_C) / lam == pytest.approx(0.0866, abs=1e-4)


def test_region_controller_settles_at_the_drift_root(scenario) -> None:
    result = run(scenario(90.0), "region_stsmc")
    g = result.gains
    x = drift_root(g.alpha, 1.0, RADIUS, float(np.linalg.norm(V_C)))
    assert x == pytest.approx(0.54996, abs=1e-5)
    dp = late_error(result.signals, 70.0)
    distance = np.linalg.norm(dp, axis=1)
    np.testing.assert_allclose(distance, x, rtol=0, atol=1e-5)  # measured 4e-7 m
    direction = dp / distance[:, None]
    assert np.min(direction @ (V_C / np.linalg.norm(V_C))) > 0.999  # drifted downstream


def test_printed_eq21_region_controller_settles_at_vc_over_lambda_p(scenario) -> None:
    sc = scenario(90.0, controller_gains={"region_stsmc": {"lam_p": 1.0}})
    result = run(sc, "region_stsmc")
    dp = late_error(result.signals, 70.0)
    # measured within 3e-7 m from t = 70 s
    np.testing.assert_allclose(dp, np.broadcast_to(V_C / 1.0, dp.shape), rtol=0, atol=1e-5)
