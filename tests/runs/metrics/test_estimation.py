"""The estimation errors' per-row terms (runs.metrics.estimation.squared_errors): a measurement
equal to the truth bit for bit gives the zeros the formulas give, and any other goes through
the formulas."""

import numpy as np

from odin_sim.runs.metrics.estimation import attitude_error_rad, squared_errors
from odin_sim.runs.signals import RunSignals


def _signals(eta: np.ndarray, eta_hat: np.ndarray, nu: np.ndarray, nu_hat: np.ndarray):
    n = eta.shape[0]
    zeros = np.zeros((n, 6))
    return RunSignals(
        time_s=np.arange(n) * 1e-3, eta=eta, nu=nu, position_desired=eta[:, :3],
        position_error=np.zeros((n, 3)), wrench_command=zeros, wrench_realized=zeros,
        thrust_command=np.zeros((n, 8)), thrust=np.zeros((n, 8)), current=np.zeros((n, 3)),
        sliding=zeros, region_radius_m=np.nan, perturbation_window_s=(np.nan, np.nan),
        eta_measured=eta_hat, nu_measured=nu_hat, nu_measured_truth=nu,
    )  # fmt: skip


def _state(seed: int, n: int = 5000) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    eta = np.c_[rng.normal(0.0, 5.0, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 3))]
    return eta, rng.normal(0.0, 0.3, (n, 6))


def test_the_formulas_give_exact_zeros_for_a_measurement_equal_to_the_truth() -> None:
    """The premise of the shortcut: ϑ of R̂ = R is 0 to the last bit, at any attitude."""
    for seed in range(3):
        eta, _ = _state(seed)
        assert np.all(attitude_error_rad(eta.copy(), eta) == 0.0)


def test_a_measurement_equal_to_the_truth_gives_the_formulas_zeros() -> None:
    eta, nu = _state(4)
    terms = squared_errors(_signals(eta, eta.copy(), nu, nu.copy()), slice(100, 4000))
    assert terms is not None
    for term in terms:
        assert term.shape == (3900,)
        assert np.all(term == 0.0)


def test_any_other_measurement_goes_through_the_formulas() -> None:
    eta, nu = _state(5)
    eta_hat, nu_hat = eta.copy(), nu.copy()
    eta_hat[1234, 4] += 1e-9  # one row's pitch, by a nanoradian
    rows = slice(0, 5000)
    dp2, dv2, angle2 = squared_errors(_signals(eta, eta_hat, nu, nu_hat), rows)
    np.testing.assert_array_equal(angle2, attitude_error_rad(eta_hat, eta) ** 2)
    assert angle2[1234] > 0.0 and np.count_nonzero(angle2) == 1
    nu_hat[7, 0] += 1e-6  # and a velocity
    dp2, dv2, angle2 = squared_errors(_signals(eta, eta.copy(), nu, nu_hat), rows)
    np.testing.assert_array_equal(dv2, np.sum((nu_hat[:, :3] - nu[:, :3]) ** 2, axis=1))
    assert dv2[7] > 0.0 and not np.any(dp2) and not np.any(angle2)
