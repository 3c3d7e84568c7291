"""The box-constrained, fault-aware allocator (``hydro.box_allocation``, ``fault_allocation``).

Laws: stage 1 is the bounded least-squares optimum (against scipy's BVLS), stage 2 the
least-norm command that realizes an attainable wrench exactly (against SLSQP); a known dead
thruster is never commanded and every attainable wrench is reproduced to 1e-9; no command
exceeds its limit; a wrench the blind pseudo-inverse scales down is realized exactly.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

from odin_sim.hydro.allocation import allocate
from odin_sim.hydro.box_allocation import box_allocate
from odin_sim.hydro.fault_allocation import REPORT_SIZE, allocation_slot, allocation_stage
from odin_sim.hydro.simulator import Simulator
from odin_sim.hydro.thruster_faults import ThrusterFault, fault_table

LIMIT_N = 50.0


@pytest.fixture(scope="module")
def vehicle():
    sim = Simulator()
    return sim.vehicle.configuration_matrix, sim.allocation


def _slot(vehicle, allocator: str, faults: tuple[ThrusterFault, ...] = ()):
    B, pinv = vehicle
    return allocation_slot(allocator, B, pinv, np.full(8, LIMIT_N), fault_table(faults))


def _brute_force_least_norm(
    B: np.ndarray, tau: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> float:
    """min ½‖u‖² s.t. B u = τ, lo ≤ u ≤ hi, by trying every face of the box (3^n of them).

    The optimum lies in the relative interior of some face (each variable free, at its lower
    or at its upper bound); there it is the least-norm solution of the free variables.
    """
    n = B.shape[1]
    best = np.inf
    for face in itertools.product((0, 1, 2), repeat=n):
        if any(lo[k] == hi[k] and face[k] == 0 for k in range(n)):
            continue
        u = np.where(np.array(face) == 1, lo, hi)
        free = np.array(face) == 0
        if free.any():
            u[free] = np.linalg.lstsq(B[:, free], tau - B[:, ~free] @ u[~free], rcond=None)[0]
        if np.all(u >= lo - 1e-9) and np.all(u <= hi + 1e-9) and np.abs(B @ u - tau).max() < 1e-8:
            best = min(best, 0.5 * u @ u)
    return best


def test_stages_are_the_bounded_least_squares_and_least_norm_optima(vehicle) -> None:
    B, _ = vehicle
    rng = np.random.default_rng(7)
    attainable_seen = unattainable_seen = brute_forced = 0
    for trial in range(90):
        removed = trial % 9  # 8: none removed
        lo, hi = np.full(8, -LIMIT_N), np.full(8, LIMIT_N)
        if removed < 8:
            lo[removed] = hi[removed] = 0.0
        if trial % 2:
            tau = rng.normal(size=6) * rng.choice([20.0, 60.0, 150.0])
        else:  # attainable, and often only with commands at their limits
            tau = B @ np.clip(rng.normal(size=8) * 70.0, lo, hi)
        u = np.empty(8)
        attainable, iterations = box_allocate(B, tau, np.ones(8), lo, hi, u)
        assert iterations < 40
        assert np.all(u <= hi) and np.all(u >= lo)
        bvls = lsq_linear(B, tau, bounds=(lo, hi + (lo == hi) * 1e-12), method="bvls", tol=1e-13)
        residual, best = np.linalg.norm(B @ u - tau), np.linalg.norm(B @ bvls.x - tau)
        assert residual <= best + 1e-9, (trial, residual, best)
        assert attainable == (best <= 1e-7), (trial, best)
        if not attainable:
            unattainable_seen += 1
            continue
        attainable_seen += 1
        assert np.abs(B @ u - tau).max() <= 1e-9
        on_bound = np.any((np.abs(np.abs(u) - LIMIT_N) < 1e-12) & (lo < hi))
        if on_bound and brute_forced < 6:  # the brute force is 3^8 least-squares solves
            brute_forced += 1
            assert 0.5 * u @ u <= _brute_force_least_norm(B, tau, lo, hi) + 1e-7, trial
    assert attainable_seen > 10 and unattainable_seen > 10 and brute_forced == 6


@pytest.mark.parametrize("dead", range(1, 9))
def test_a_known_dead_thruster_is_never_commanded_and_attainable_wrenches_are_exact(
    vehicle, dead: int
) -> None:
    B, _ = vehicle
    slot = _slot(vehicle, "box_qp", (ThrusterFault(dead, "dead", 1.0, 0.5),))
    rng = np.random.default_rng(dead)
    command, report = np.empty(8), np.empty(REPORT_SIZE)
    for _ in range(40):
        feasible = rng.uniform(-LIMIT_N, LIMIT_N, 8)
        feasible[dead - 1] = 0.0
        tau = B @ feasible  # attainable by construction
        allocation_stage(1.6, tau, slot, command, report)
        assert command[dead - 1] == 0.0
        assert np.all(np.abs(command) <= LIMIT_N)
        assert np.abs(B @ command - tau).max() <= 1e-9
        assert report[6] == 1.0 and np.abs(report[:6] - B @ command).max() <= 1e-12
    # before it is known the allocator uses all eight
    allocation_stage(1.2, B @ np.full(8, 5.0), slot, command, report)
    assert command[dead - 1] != 0.0


def test_no_command_exceeds_its_limit_and_the_unattainable_flag_is_set(vehicle) -> None:
    rng = np.random.default_rng(3)
    for allocator in ("pseudo_inverse", "box_qp"):
        slot = _slot(vehicle, allocator, (ThrusterFault(5, "stuck", 0.0, 0.0, 10.0),))
        command, report = np.empty(8), np.empty(REPORT_SIZE)
        flags = []
        for _ in range(200):
            allocation_stage(1.0, rng.normal(size=6) * 200.0, slot, command, report)
            assert np.all(np.abs(command) <= LIMIT_N * (1 + 1e-15))
            flags.append(report[6])
        assert 0.0 in flags


def test_a_wrench_the_pseudo_inverse_scales_down_is_realized_exactly(vehicle) -> None:
    """README's worked example: τ = [63.6, −14.1, 0, 0, 0, 44.0] [N, N m]."""
    B, pinv = vehicle
    tau = np.array([63.6, -14.1, 0.0, 0.0, 0.0, 44.0])
    blind = np.empty(8)
    scale = allocate(tau, pinv, np.full(8, LIMIT_N), blind)
    assert scale < 0.95  # the pseudo-inverse asks 54.97 N of thruster 3 and scales all
    assert np.abs(B @ blind - tau).max() > 1.0
    command, report = np.empty(8), np.empty(REPORT_SIZE)
    allocation_stage(0.0, tau, _slot(vehicle, "box_qp"), command, report)
    assert report[6] == 1.0
    assert np.all(np.abs(command) <= LIMIT_N)
    assert np.abs(B @ command - tau).max() <= 1e-9
    print("pseudo-inverse", pinv @ tau, "scaled", blind, "realized", B @ blind)
    print("box", command)


def test_known_faults_are_modelled_stuck_degraded_reversed(vehicle) -> None:
    """The allocator's model u_k = g c_k + o: its expected wrench equals B·(actual thrust)."""
    B, _ = vehicle
    faults = (
        ThrusterFault(2, "reversed", 0.0, 0.0),
        ThrusterFault(6, "degraded", 0.0, 0.0, 0.5),
        ThrusterFault(7, "stuck", 0.0, 0.0, -5.0),
    )
    slot = _slot(vehicle, "box_qp", faults)
    command, report = np.empty(8), np.empty(REPORT_SIZE)
    tau = np.array([10.0, -5.0, 5.0, 0.5, -0.5, 3.0])
    allocation_stage(1.0, tau, slot, command, report)
    actual = command.copy()
    actual[1], actual[5], actual[6] = -command[1], 0.5 * command[5], -5.0
    assert command[6] == 0.0
    assert report[6] == 1.0
    assert np.abs(B @ actual - tau).max() <= 1e-9
    assert np.abs(report[:6] - tau).max() <= 1e-9


def test_the_thruster_stage_applies_each_fault_from_its_onset() -> None:
    """ctrl_k = g c_k + o: dead 0, stuck v, degraded e c, reversed −c; identity before onset."""
    from odin_sim.hydro.thruster_faults import apply_faults

    table = fault_table((
        ThrusterFault(1, "dead", 2.0, 0.0),
        ThrusterFault(2, "stuck", 2.0, 0.0, 7.5),
        ThrusterFault(3, "degraded", 2.0, 0.0, 0.4),
        ThrusterFault(4, "reversed", 2.0, 0.0),
    ))  # fmt: skip
    command = np.array([10.0, -20.0, 30.0, -40.0, 1.0, 2.0, 3.0, 4.0])
    ctrl = np.empty(8)
    apply_faults(1.999, command, table, ctrl)
    assert np.array_equal(ctrl, command)
    apply_faults(2.0, command, table, ctrl)
    assert np.array_equal(ctrl, [0.0, 7.5, 0.4 * 30.0, 40.0, 1.0, 2.0, 3.0, 4.0])


def test_stage_two_is_the_weighted_least_norm_optimum_in_general_position() -> None:
    """Random A (6, 8) and weights, where stage 1's point is not always the least-norm one.

    (For ODIN's B stage 1 already lands on the optimum in every case tried, 3000 of them;
    here, with seed 5, 2 of the first 300 attainable cases need stage 2.) The reference is
    SLSQP on min Σ w u² s.t. A u = τ, |u| ≤ 1.
    """
    rng = np.random.default_rng(5)
    compared = 0
    for _ in range(300):
        A, w = rng.normal(size=(6, 8)), rng.uniform(0.5, 2.0, 8)
        lo, hi = np.full(8, -1.0), np.full(8, 1.0)
        tau = A @ np.clip(rng.normal(size=8) * 1.5, lo, hi)
        u = np.empty(8)
        attainable, _ = box_allocate(A, tau, w, lo, hi, u)
        assert attainable and np.abs(A @ u - tau).max() <= 1e-9
        qp = minimize(
            lambda x, w=w: x @ (w * x), np.clip(np.linalg.pinv(A) @ tau, lo, hi),
            jac=lambda x, w=w: 2 * w * x, method="SLSQP", bounds=list(zip(lo, hi, strict=True)),
            constraints=[{"type": "eq", "fun": lambda x, A=A, t=tau: A @ x - t,
                          "jac": lambda x, A=A: A}],
            options={"ftol": 1e-15, "maxiter": 1000},
        )  # fmt: skip
        if qp.success and np.abs(A @ qp.x - tau).max() < 1e-8:
            compared += 1
            assert u @ (w * u) <= qp.x @ (w * qp.x) + 1e-8
    assert compared > 250
