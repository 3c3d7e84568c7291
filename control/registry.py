"""The four controllers by name: descriptions, gain objects, and the ids the compiled loop uses."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from odin_sim.control.fuzzy_smc import FuzzySMCGains
from odin_sim.control.region_stsmc import RegionSTSMCGains
from odin_sim.control.smc import SMCGains
from odin_sim.control.stsmc import STSMCGains

CONTROLLER_NAMES: tuple[str, ...] = ("smc", "fuzzy_smc", "stsmc", "region_stsmc")
"""The paper's four controllers, in the order of its tables."""

DESCRIPTIONS: dict[str, str] = {
    "smc": "conventional sliding-mode control, Eq. 34 (K = 20 N, k_s = 0.01)",
    "fuzzy_smc": "fuzzy SMC, Eq. 38 and Table 1 (K_f from a Mamdani system, 5-25 N)",
    "stsmc": "super-twisting SMC, Eq. 39 (kappa = 25, K = 5)",
    "region_stsmc": "proposed: super-twisting SMC with a region boundary, Eq. 19-26 "
    "(kappa = 14.5, K = 0.5, alpha = 0.3)",
}

GAIN_CLASSES: dict[str, type] = {
    "smc": SMCGains,
    "fuzzy_smc": FuzzySMCGains,
    "stsmc": STSMCGains,
    "region_stsmc": RegionSTSMCGains,
}

CONTROLLER_IDS: dict[str, int] = {name: i for i, name in enumerate(CONTROLLER_NAMES)}
"""Integer ids for the compiled closed loop's dispatch."""

REGION_CONTROLLERS: frozenset[str] = frozenset({"region_stsmc"})
"""Controllers that track a region instead of a point."""


def check_name(name: str) -> str:
    """``name`` if it is a known controller, else ValueError listing the known ones."""
    if name not in GAIN_CLASSES:
        raise ValueError(f"controller: expected one of {', '.join(CONTROLLER_NAMES)}, got {name!r}")
    return name


def make_gains(name: str, overrides: Mapping[str, object] | None = None) -> object:
    """The gain object of controller ``name``: Table 2's values with ``overrides`` applied.

    Raises
    ------
    ValueError
        For an unknown controller or gain name, or an invalid value (the message names it).
    """
    cls = GAIN_CLASSES[check_name(name)]
    overrides = dict(overrides or {})
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(
            f"{name}.{unknown[0]}: unknown gain; expected one of {', '.join(sorted(known))}"
        )
    return cls(**overrides)
