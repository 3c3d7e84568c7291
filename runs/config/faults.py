"""Scenario fields for thruster faults and the allocator, read from the raw TOML table.

Schema (read by :func:`read_fault_fields`, called once by ``runs.config.scenario.load_scenario``)::

    [thrusters] allocator  "pseudo_inverse" | "box_qp"   "pseudo_inverse"
        pseudo_inverse: the weighted pseudo-inverse scaled as a whole at a limit, blind to
        faults; box_qp: box-constrained least squares / least norm, fault-aware
        (``hydro.fault_allocation``)
    [[faults]]  (any number, at most one per thruster)
        thruster          int 1–8                        required
        kind              "dead" | "stuck" | "degraded" | "reversed"   required
        at_s              float [s], 0 <= at_s < duration_s           required
        detected_after_s  float [s] >= 0, or "never"     required  (the allocator's delay)
        value_N           float [N], |value_N| <= thrusters.max_thrust_N  stuck only, required
        efficiency        float [-] in [0, 1]            degraded only, required

Errors are the scenario's own (``error(field, reason)`` returns a ``ScenarioError``), with the
dotted path, e.g. ``faults[1].efficiency``; the rules for numbers, integers and choices are
``common.validation``'s. The loader reads these fields after the ``--set`` overrides, so
``--set faults.0.at_s=60`` and a campaign's ``"faults.0.at_s" = [...]`` are checked here too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

from odin_sim.common import validation as check
from odin_sim.hydro.fault_allocation import ALLOCATORS
from odin_sim.hydro.thruster_faults import KINDS, N_THRUSTERS, ThrusterFault

ErrorFactory = Callable[[str | None, str], Exception]
_EXTRA = {"stuck": "value_N", "degraded": "efficiency"}


@dataclass(frozen=True)
class FaultSetup:
    """The allocator's name and the faults of a run (none by default).

    Attributes
    ----------
    allocator : str
        ``"pseudo_inverse"`` (blind) or ``"box_qp"`` (fault-tolerant).
    faults : tuple[ThrusterFault, ...]
        At most one per thruster; onsets [s] within the run.
    """

    allocator: str = "pseudo_inverse"
    faults: tuple[ThrusterFault, ...] = ()

    @property
    def first_fault_s(self) -> float:
        """Onset of the earliest fault [s]; nan without faults."""
        return min((f.at_s for f in self.faults), default=math.nan)


def _finite(
    entry: Mapping, key: str, path: str, error: ErrorFactory, expected: str = "", **bounds: float
) -> float:
    """A required finite number (``bounds``: ge, le, ...: common.validation.real); ``expected``
    says it in words instead of the rule's phrase."""
    if key not in entry:
        raise error(f"{path}.{key}", "missing (required)")
    try:
        return check.real(key, entry[key], **bounds)
    except check.InvalidValueError as exc:
        reason = f"expected {expected}, got {check.describe(exc.got)}" if expected else exc.reason
        raise error(f"{path}.{key}", reason) from None


def _limit(value: object) -> float | None:
    """A bound taken from another field when it is a usable number (else the loader reports it)."""
    try:
        return check.real("limit", value, gt=0)
    except check.InvalidValueError:
        return None


def _read_fault(
    entry: object, path: str, duration_s: float | None, max_thrust_N: float | None,
    error: ErrorFactory,
) -> ThrusterFault:  # fmt: skip
    if not isinstance(entry, dict):
        raise error(path, f"expected a table ([[faults]]), got {entry!r}")
    if "thruster" not in entry:
        raise error(f"{path}.thruster", "missing (required)")
    try:
        thruster = check.integer("thruster", entry["thruster"], ge=1, le=N_THRUSTERS)
        kind = check.choice("kind", entry.get("kind"), KINDS)
    except check.InvalidValueError as exc:
        expected = f"an integer 1–{N_THRUSTERS}" if exc.field == "thruster" else exc.expected
        reason = f"expected {expected}, got {check.describe(exc.got)}"
        raise error(f"{path}.{exc.field}", reason) from None
    at_s = _finite(entry, "at_s", path, error)
    if at_s < 0 or (duration_s is not None and at_s >= duration_s):
        limit = f" and < duration_s = {duration_s:g} s" if duration_s is not None else ""
        raise error(f"{path}.at_s", f"expected a time >= 0 s{limit}, got {at_s!r}")
    if "detected_after_s" not in entry:
        raise error(f"{path}.detected_after_s", 'missing (required: a delay [s] or "never")')
    delay = entry["detected_after_s"]
    if delay == "never":
        detected_after_s = math.inf
    else:
        try:
            detected_after_s = check.real("detected_after_s", delay, ge=0)
        except check.InvalidValueError:
            raise error(
                f"{path}.detected_after_s",
                f'expected a delay >= 0 s or "never", got {check.describe(delay)}',
            ) from None
    value = 0.0
    if kind == "stuck":
        value = _finite(entry, "value_N", path, error)
        if max_thrust_N is not None and abs(value) > max_thrust_N:
            raise error(
                f"{path}.value_N",
                f"expected |value_N| <= thrusters.max_thrust_N = {max_thrust_N:g} N, got {value!r}",
            )
    elif kind == "degraded":
        value = _finite(entry, "efficiency", path, error, "a number in [0, 1]", ge=0.0, le=1.0)
    allowed = {"thruster", "kind", "at_s", "detected_after_s"} | (
        {_EXTRA[kind]} if kind in _EXTRA else set()
    )
    for key in entry:
        if key not in allowed:
            raise error(
                f"{path}.{key}",
                f'unknown key for kind "{kind}" (expected one of: {", ".join(sorted(allowed))})',
            )
    return ThrusterFault(thruster, kind, at_s, detected_after_s, value)


def read_fault_fields(raw: Mapping, error: ErrorFactory) -> tuple[FaultSetup, dict]:
    """The FaultSetup of a raw scenario table, and the table without the fields it read.

    ``raw`` is the TOML table after the ``--set`` overrides; the returned copy lacks
    ``faults`` and ``thrusters.allocator`` so that the rest of the loader sees only its own.
    ``duration_s`` and ``thrusters.max_thrust_N`` bound ``at_s`` and ``value_N`` when they
    are numbers (else the loader reports them).

    Parameters
    ----------
    raw : Mapping
        The scenario's TOML table, overrides applied.
    error : ErrorFactory
        The scenario's ``error(field, reason)``.

    Returns
    -------
    tuple[FaultSetup, dict]
        The setup, and a copy of ``raw`` without those fields.
    """
    rest = dict(raw)
    thrusters = rest.get("thrusters")
    allocator = "pseudo_inverse"
    max_thrust_N = None
    if isinstance(thrusters, dict):
        thrusters = dict(thrusters)
        try:
            allocator = check.choice("allocator", thrusters.pop("allocator", allocator), ALLOCATORS)
        except check.InvalidValueError as exc:
            raise error("thrusters.allocator", exc.reason) from None
        rest["thrusters"] = thrusters
        max_thrust_N = _limit(thrusters.get("max_thrust_N"))
    duration_s = _limit(raw.get("duration_s"))
    entries = rest.pop("faults", [])
    if not isinstance(entries, list):
        raise error("faults", f"expected an array of tables ([[faults]]), got {entries!r}")
    faults: list[ThrusterFault] = []
    for i, entry in enumerate(entries):
        fault = _read_fault(entry, f"faults[{i}]", duration_s, max_thrust_N, error)
        if any(f.thruster == fault.thruster for f in faults):
            raise error(
                f"faults[{i}].thruster",
                f"expected at most one fault per thruster, thruster {fault.thruster} repeats",
            )
        faults.append(fault)
    return FaultSetup(allocator, tuple(faults)), rest
