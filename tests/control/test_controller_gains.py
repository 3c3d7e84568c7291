"""Controller gains: Table 2 defaults, and a clear ValueError naming the field for bad values."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from odin_sim.control.fuzzy_smc import FuzzySMCGains
from odin_sim.control.interface import gain_vector
from odin_sim.control.region_stsmc import RegionSTSMCGains
from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
from odin_sim.control.registry import PAPER_CONTROLLERS, load_controller, make_gains
from odin_sim.control.smc import SMCGains
from odin_sim.control.stsmc import STSMCGains

# ------------------------------------------------------------------ Table 2


def test_table_2_defaults():
    smc = make_gains("smc")
    assert isinstance(smc, SMCGains)
    assert (smc.K, smc.k_s) == (20.0, 0.01)
    stsmc = make_gains("stsmc")
    assert isinstance(stsmc, STSMCGains)
    assert (stsmc.kappa, stsmc.K, stsmc.k_s) == (25.0, 5.0, 0.01)
    region = make_gains("region_stsmc")
    assert isinstance(region, RegionSTSMCGains)
    assert (region.kappa, region.K, region.alpha) == (14.5, 0.5, 0.3)
    fuzzy = make_gains("fuzzy_smc")
    assert isinstance(fuzzy, FuzzySMCGains)
    assert fuzzy.k_s == 0.01


def test_formulation_defaults():
    """λ = 1 s⁻¹ everywhere (the paper's implicit unit gain); λ_p = 0 (docs/formulation.md §5)."""
    for name in PAPER_CONTROLLERS:
        assert make_gains(name).lam == 1.0
    assert make_gains("region_stsmc").lam_p == 0.0


def test_region_default_kp_is_table_2():
    assert SphereRegion(0.2).kp == 1.0
    np.testing.assert_array_equal(BoxRegion((0.2, 0.2, 0.2)).kp, [1.0, 1.0, 1.0])


def test_gain_vector_order():
    """The kernels read gains by position: the declaration order each kernel documents."""
    np.testing.assert_array_equal(gain_vector(SMCGains(K=3, k_s=0.5, lam=2)), [3, 0.5, 2])
    np.testing.assert_array_equal(
        gain_vector(STSMCGains(kappa=7, K=3, k_s=0.5, lam=2)), [7, 3, 0.5, 2]
    )
    np.testing.assert_array_equal(gain_vector(FuzzySMCGains(k_s=0.5, lam=2)), [0.5, 2])
    np.testing.assert_array_equal(
        gain_vector(RegionSTSMCGains(kappa=7, K=3, alpha=0.2, lam=2, lam_p=0.5)),
        [7, 3, 0.2, 2, 0.5],
    )


def test_overrides_apply():
    gains = make_gains("region_stsmc", {"kappa": 10, "lam_p": 1.0})
    assert (gains.kappa, gains.lam_p, gains.K) == (10.0, 1.0, 0.5)


# ------------------------------------------------------------------ bad values

POSITIVE_FIELDS = {
    "smc": ["K", "lam"],
    "fuzzy_smc": ["lam"],
    "stsmc": ["kappa", "K", "lam"],
    "region_stsmc": ["kappa", "K", "alpha", "lam"],
}
NONNEGATIVE_FIELDS = {
    "smc": ["k_s"],
    "fuzzy_smc": ["k_s"],
    "stsmc": ["k_s"],
    "region_stsmc": ["lam_p"],
}
NOT_NUMBERS = [math.nan, math.inf, -math.inf, True, False, "20", None, [1.0]]


def _cases(fields: dict[str, list[str]], values: list[object]):
    return [
        pytest.param(name, field, value, id=f"{name}.{field}={value!r}")
        for name, names in fields.items()
        for field in names
        for value in values
    ]


def _message(name: str, field: str) -> str:
    return rf"^{re.escape(name)}\.{re.escape(field)}: "


@pytest.mark.parametrize(
    ("name", "field", "value"), _cases(POSITIVE_FIELDS, [0, 0.0, -1.0, -1e-12, *NOT_NUMBERS])
)
def test_positive_gain_rejected(name, field, value):
    with pytest.raises(ValueError, match=_message(name, field)):
        make_gains(name, {field: value})
    with pytest.raises(ValueError, match=_message(name, field)):
        load_controller(name).gains(**{field: value})


@pytest.mark.parametrize(
    ("name", "field", "value"), _cases(NONNEGATIVE_FIELDS, [-1.0, -1e-12, *NOT_NUMBERS])
)
def test_nonnegative_gain_rejected(name, field, value):
    with pytest.raises(ValueError, match=_message(name, field)):
        make_gains(name, {field: value})


@pytest.mark.parametrize(
    ("name", "field"), [(n, f) for n, fields in NONNEGATIVE_FIELDS.items() for f in fields]
)
def test_nonnegative_gain_accepts_zero(name, field):
    """k_s = 0 drops the integral term; λ_p = 0 is the default (docs/formulation.md §8 item 3)."""
    assert getattr(make_gains(name, {field: 0.0}), field) == 0.0


def test_message_states_the_bad_value():
    with pytest.raises(ValueError, match=r"stsmc\.kappa: expected a finite number > 0, got -2"):
        make_gains("stsmc", {"kappa": -2})


@pytest.mark.parametrize("name", PAPER_CONTROLLERS)
def test_unknown_gain_name_rejected(name):
    with pytest.raises(ValueError, match=rf"^{name}\.gamma: unknown gain; expected one of"):
        make_gains(name, {"gamma": 1.0})


def test_gain_of_another_controller_rejected():
    """k_s belongs to SMC/STSMC, not to the region controller (which has none)."""
    with pytest.raises(ValueError, match=r"^region_stsmc\.k_s: unknown gain"):
        make_gains("region_stsmc", {"k_s": 0.01})
    with pytest.raises(ValueError, match=r"^smc\.kappa: unknown gain"):
        make_gains("smc", {"kappa": 25.0})


@pytest.mark.parametrize("bad", ["pid", "SMC", "region", "nofile.py:PID"])
def test_unknown_controller_rejected(bad):
    expected = "no such file" if bad.endswith(":PID") else r"expected one of: smc, fuzzy_smc"
    with pytest.raises(ValueError, match=rf"^(unknown )?controller '{bad}'.*{expected}"):
        make_gains(bad)


def test_empty_controller_name_rejected():
    with pytest.raises(ValueError, match=r"^controller: expected a name or path/to/file.py:NAME"):
        make_gains("")


@pytest.mark.parametrize("radius", [0.0, -0.2, math.nan, math.inf, True, "0.2", None])
def test_sphere_region_rejects_bad_radius(radius):
    with pytest.raises(ValueError, match=r"^SphereRegion\.radius_m: "):
        SphereRegion(radius)


@pytest.mark.parametrize("kp", [0.0, -1.0, math.nan, math.inf, True])
def test_sphere_region_rejects_bad_kp(kp):
    with pytest.raises(ValueError, match=r"^SphereRegion\.kp: "):
        SphereRegion(0.2, kp=kp)


def test_other_regions_reject_nonpositive_sizes():
    with pytest.raises(ValueError, match=r"^BoxRegion\.half_sizes_m: "):
        BoxRegion((0.2, 0.0, 0.2))
    with pytest.raises(ValueError, match=r"^EllipsoidRegion\.semi_axes_m: "):
        EllipsoidRegion((0.2, -0.1, 0.2))
