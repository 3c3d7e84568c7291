"""One rule for numbers, vectors and choices in every layer (common.validation), and the window
ramp that must fit inside its window."""

from __future__ import annotations

import math
import pickle
from types import SimpleNamespace

import numpy as np
import pytest

from odin_sim.common import validation as check
from odin_sim.control.reference import HelixPath, PaperPath, PointPath
from odin_sim.control.regions import BoxRegion, SphereRegion
from odin_sim.control.registry import make_gains
from odin_sim.hydro.currents import ConstantCurrent, SineNoiseCurrent, WindowedCurrent
from odin_sim.hydro.model import ThrusterParams
from odin_sim.hydro.params import HydroParams
from odin_sim.runs.config.scenario import ScenarioError, load_scenario

# Not numbers, in any layer: booleans (also NumPy's), strings that look like numbers, lists.
NOT_NUMBERS = [True, False, np.bool_(True), "0.2", "1", [0.2]]

# (constructor taking the value, field name in the message), one per layer and variant
SCALAR_FIELDS = [
    (lambda v: HydroParams(water_density=v), "water_density"),
    (lambda v: ThrusterParams(max_thrust=v), "max_thrust"),
    (lambda v: SineNoiseCurrent((0.1, 0, 0), v), "frequency_hz"),
    (lambda v: WindowedCurrent(ConstantCurrent((0.1, 0, 0)), 1.0, 5.0, ramp_s=v), "ramp_s"),
    (lambda v: PaperPath((0, 1, 0), (1, 0, 0), (2, 0, 0), "step", v, 10.0), "approach_dur"),
    (lambda v: HelixPath((0, 0, 0), v, 1.0, 10.0), "radius_m"),
    (lambda v: SphereRegion(v), "radius_m"),
    (lambda v: make_gains("smc", {"K": v}), "K"),
    (lambda v: make_gains("region_stsmc", {"lam_p": v}), "lam_p"),
]


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
@pytest.mark.parametrize(("make", "field"), SCALAR_FIELDS, ids=[f for _, f in SCALAR_FIELDS])
def test_booleans_and_strings_are_not_numbers_anywhere(make, field: str, value: object) -> None:
    with pytest.raises(check.InvalidValueError, match=field) as caught:
        make(value)
    assert caught.value.got is value


VECTOR_FIELDS = [
    (lambda v: ConstantCurrent(v), "velocity_mps"),
    (lambda v: PointPath(v), "position_m"),
    (lambda v: BoxRegion(v), "half_sizes_m"),
    (lambda v: HydroParams(added_inertia_rotational=v), "added_inertia_rotational"),
]


@pytest.mark.parametrize(
    "value",
    [(True, 0.1, 0.1), ("0.1", 0.1, 0.1), np.array([True, True, True]), np.array(["1", "2", "3"])],
    ids=repr,
)
@pytest.mark.parametrize(("make", "field"), VECTOR_FIELDS, ids=[f for _, f in VECTOR_FIELDS])
def test_vectors_of_booleans_or_strings_are_rejected(make, field: str, value: object) -> None:
    with pytest.raises(check.InvalidValueError, match=field):
        make(value)


def test_the_error_carries_field_owner_expectation_and_value() -> None:
    with pytest.raises(check.InvalidValueError) as caught:
        SphereRegion("0.2")
    error = caught.value
    assert (error.owner, error.field, error.path) == (
        "SphereRegion",
        "radius_m",
        "SphereRegion.radius_m",
    )
    assert error.expected == "a finite number > 0" and error.got == "0.2"
    assert str(error) == "SphereRegion.radius_m: expected a finite number > 0, got '0.2' (a string)"
    assert isinstance(error, ValueError)
    copy = pickle.loads(pickle.dumps(error))  # crosses a process pool intact
    assert (copy.field, copy.owner, copy.expected, copy.got) == (
        "radius_m",
        "SphereRegion",
        error.expected,
        "0.2",
    )


@pytest.mark.parametrize(
    ("call", "ok"),
    [
        (lambda: check.real("x", 1), 1.0),
        (lambda: check.real("x", np.float32(0.5)), 0.5),
        (lambda: check.real("x", 3.0, ge=3.0), 3.0),
        (lambda: check.real("x", math.inf, gt=0, allow_inf=True), math.inf),
        (lambda: check.integer("n", np.int64(4), ge=0), 4),
        (lambda: check.choice("k", "box", ("sphere", "box")), "box"),
        (lambda: check.boolean("b", np.bool_(False)), False),
    ],
)
def test_accepted_values_come_back_canonical(call, ok) -> None:
    value = call()
    assert value == ok and type(value) is type(ok)


@pytest.mark.parametrize(
    "call",
    [
        lambda: check.real("x", math.nan),
        lambda: check.real("x", math.inf),
        lambda: check.real("x", -math.inf, allow_inf=True),
        lambda: check.real("x", 3.0, gt=3.0),
        lambda: check.real("x", 5.0, le=4.0),
        lambda: check.real("x", -1.0, ge=0.0),
        lambda: check.real("x", 4.0, lt=4.0),
        lambda: check.integer("n", 2.0),
        lambda: check.integer("n", True),
        lambda: check.integer("n", -1, ge=0),
        lambda: check.choice("k", True, (1, 2)),
        lambda: check.choice("k", "cube", ("sphere", "box")),
        lambda: check.boolean("b", 1),
        lambda: check.vector("v", (1.0, 2.0), 3),
        lambda: check.vector("v", np.zeros((3, 1)), 3),
        lambda: check.vector("v", 1.0, 3),
        lambda: check.vector("v", (1.0, 0.0, 1.0), 3, gt=0.0),
    ],
)
def test_rejected_values(call) -> None:
    with pytest.raises(check.InvalidValueError):
        call()


def test_vectors_are_read_only_float_arrays() -> None:
    v = check.vector("v", [1, 2, 3], 3)
    assert v.dtype == np.float64 and v.shape == (3,) and not v.flags.writeable
    np.testing.assert_array_equal(check.vector("v", 2, 3, broadcast=True), [2.0, 2.0, 2.0])


# --------------------------------------------------------------------------- window ramp


def test_a_ramp_longer_than_its_window_is_rejected() -> None:
    inner = ConstantCurrent((0.05, 0.0, 0.0))
    WindowedCurrent(inner, 10.0, 12.0, ramp_s=2.0)  # exactly fits
    with pytest.raises(check.InvalidValueError, match=r"^ramp_s: expected .* <= 2"):
        WindowedCurrent(inner, 10.0, 12.0, ramp_s=2.5)


@pytest.mark.parametrize(("ramp", "continuous"), [(1.0, True), (2.0, True), (2.5, False)])
def test_the_limit_is_where_the_envelope_stops_being_continuous(ramp: float, continuous: bool):
    """Why ramp_s <= end_s − start_s: beyond it the envelope (and V_c) jumps in one step.

    The envelope is evaluated without the constructor's check, on a 1 ms grid; a continuous
    envelope changes by at most (π / 2 ramp) · dt per step.
    """
    window = SimpleNamespace(start_s=10.0, end_s=12.0, ramp_s=ramp)
    dt = 1e-3
    w, _ = WindowedCurrent.envelope(window, np.arange(0.0, 20.0, dt))  # type: ignore[arg-type]
    largest_step = float(np.max(np.abs(np.diff(w))))
    bound = math.pi / (2.0 * ramp) * dt * 1.0001
    assert (largest_step <= bound) is continuous, largest_step


def test_scenario_ramp_beyond_the_window_names_the_field() -> None:
    # paper-constant's window is 100-200 s
    with pytest.raises(ScenarioError) as caught:
        load_scenario("paper-constant", ["current.window.ramp_s=150"], check_vehicle=False)
    error = caught.value
    assert error.field == "current.window.ramp_s" and "<= 100" in str(error)
    assert "\n" not in str(error)
    load_scenario("paper-constant", ["current.window.ramp_s=100"], check_vehicle=False)


def test_scenario_maps_a_gain_error_by_its_field_not_its_text() -> None:
    with pytest.raises(ScenarioError) as caught:
        load_scenario("paper-constant", ["controllers.common.lam=true"])
    error = caught.value
    assert error.field == "controllers.common.lam" and "true (a boolean)" in str(error)
    with pytest.raises(ScenarioError) as caught:
        load_scenario("paper-constant", ["hydro.net_buoyancy_N=1e6"])
    error = caught.value
    assert error.field == "hydro.net_buoyancy_N" and "trim ballast" in str(error)
