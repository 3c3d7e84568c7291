"""The environments' options: names, defaults, units and checks, and the one error they raise.

Every keyword of ``gymnasium.make(id, **options)`` is checked here against the option table of
its environment (:data:`COMMON` plus the environment's own). An unknown option or a bad value
raises :class:`EnvOptionError`, one line naming the environment, the option and what was
expected (the rules of ``common.validation``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from odin_sim.common import validation as check


class EnvOptionError(ValueError):
    """An unknown or invalid environment option (``str()``: one line, option and expectation)."""


@dataclass(frozen=True)
class Option:
    """One option: its default, a check ``(name, value) -> canonical value`` and its doc.

    Attributes
    ----------
    default : Any
        The value when the option is not given (in the option's unit).
    check : Callable[[str, Any], Any]
        ``check(name, value)``: the canonical value, or ``common.validation``'s
        ``InvalidValueError``.
    doc : str
        One line: what it means, with its unit.
    """

    default: Any
    check: Callable[[str, Any], Any]
    doc: str


def _real(**bounds: float) -> Callable[[str, Any], float]:
    return lambda name, value: check.real(name, value, **bounds)


def _choice(*options: str) -> Callable[[str, Any], str]:
    return lambda name, value: check.choice(name, value, options)


def _optional_real(**bounds: float) -> Callable[[str, Any], float | None]:
    return lambda name, value: None if value is None else check.real(name, value, **bounds)


def _overrides(name: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = (value,)
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise check.InvalidValueError(
            name, 'a list of "dotted.key=value" strings (a scenario override each)', value
        )
    return tuple(value)


COMMON: dict[str, Option] = {
    "control_period_s": Option(
        0.05, _real(gt=0.0, le=10.0), "agent period [s]: one action per control tick"
    ),
    "timestep_s": Option(
        None, _optional_real(gt=0.0, le=0.1), "physics step [s]; None: the scenario's (1 ms)"
    ),
    "duration_s": Option(None, _optional_real(gt=0.0), "episode length [s]; None: the default"),
    "action": Option(
        "wrench", _choice("wrench", "thrusts"), "normalized body wrench (6) or eight thrusts"
    ),
    "reward_error": Option(
        "region", _choice("region", "point"), "error beyond the region or to the point [m]"
    ),
    "reward_effort": Option(
        "wrench", _choice("wrench", "power"), "normalized wrench² or thrust² (power model)"
    ),
    "error_weight": Option(1.0, _real(ge=0.0), "weight of the error term [1/m]"),
    "effort_weight": Option(0.1, _real(ge=0.0), "weight of the effort term [-]"),
    "max_error_m": Option(2.0, _real(gt=0.0), "terminate beyond this distance to p_d [m]"),
    "sensing": Option(
        None,
        lambda n, v: None if v is None else check.choice(n, v, ("ideal", "realistic")),
        "what the agent measures; None: the scenario's (realistic: IMU and AHRS faster than "
        "the agent sample once per agent tick)",
    ),
    "set": Option((), _overrides, 'scenario overrides, "dotted.key=value" (e.g. faults)'),
}
"""Options of every environment (``envs.env``)."""


def parse_options(env_id: str, table: Mapping[str, Option], given: Mapping[str, Any]) -> dict:
    """The options of ``env_id``: ``table``'s defaults with ``given`` checked and applied.

    Parameters
    ----------
    env_id : str
        The environment's id, for the errors.
    table : Mapping[str, Option]
        Its options.
    given : Mapping[str, Any]
        The options given to ``gymnasium.make``.

    Returns
    -------
    dict
        Every option's value by name (the default where not given).

    Raises
    ------
    EnvOptionError : an unknown option (naming those known) or a value its check rejects
    """
    unknown = sorted(set(given) - set(table))
    if unknown:
        known = ", ".join(sorted(table))
        raise EnvOptionError(f"{env_id}: unknown option {unknown[0]!r}; expected one of {known}")
    options = {name: option.default for name, option in table.items()}
    for name, value in given.items():
        try:
            options[name] = table[name].check(name, value)
        except check.InvalidValueError as exc:
            raise EnvOptionError(f"{env_id}: option {exc}") from None
    return options


def option_table(table: Mapping[str, Option]) -> str:
    """The options as documentation lines: ``name (default): doc``.

    Parameters
    ----------
    table : Mapping[str, Option]
        An option table.

    Returns
    -------
    str
        One indented line per option, in the table's order.
    """
    return "\n".join(
        f"    {name} ({option.default!r}): {option.doc}" for name, option in table.items()
    )
