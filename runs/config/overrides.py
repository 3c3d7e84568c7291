"""``--overrides FILE``: a TOML file of scenario overrides, the keys of ``--set``.

::

    "controllers.region_stsmc.K" = 2.0      # dotted key (quoted) = TOML value
    velocity_feedback = "water"
    [controllers.stsmc]                     # or nested tables: the same dotted keys
    kappa = 12.0

:func:`read_overrides_file` turns it into ``"dotted.key=value"`` strings, applied before any
``--set`` (``odin-sim run``/``compare``) or a campaign's ``[set]``. The scenario validates the
values when it loads them; this module only checks the file: readable TOML, a table whose
leaves are scalars or arrays. A mistake is one line naming the file and the key (exit 2).

:func:`override_table` reads the same kind of table inside another file (a campaign's or a
tuning's ``[set]``), with that file's errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from odin_sim.common.validation import describe
from odin_sim.runs.config.scenario import ScenarioError, is_override_key, parse_override
from odin_sim.runs.config.toml import ErrorFactory, InputFileError, flatten, read_file, toml_value
from odin_sim.runs.errors import is_file


class OverridesFileError(InputFileError):
    """An overrides file is wrong: ``<file>: <key>: <expectation>``."""


def _leaves(table: Mapping, prefix: str, source: Path) -> list[str]:
    out: list[str] = []
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out += _leaves(value, f"{name}.", source)
        elif isinstance(value, bool | int | float | str | list):
            if isinstance(value, list) and any(isinstance(v, Mapping | list) for v in value):
                raise OverridesFileError(source, name, "expected a scalar or a flat array")
            out.append(f"{name}={toml_value(value)}")
        else:
            raise OverridesFileError(source, name, f"expected a TOML value, got {value!r}")
    return out


def read_overrides_file(path: str | Path) -> list[str]:
    """The overrides of ``path`` as ``dotted.key=value`` strings, in file order.

    Parameters
    ----------
    path : str or Path
        A TOML overrides file (``odin-sim tune``'s ``best.toml``): nested tables are dotted
        keys, values scalars or flat arrays.

    Returns
    -------
    list[str]
        One ``key=value`` per leaf, each valid for ``--set``.

    Raises
    ------
    OverridesFileError : missing or unreadable file, invalid TOML, an empty file, a bad key
    """
    source = Path(path)

    def error(key: str | None, reason: str) -> OverridesFileError:
        return OverridesFileError(source, key, reason)

    if not is_file(source):
        raise error(None, "no such file (expected a TOML overrides file)")
    raw, _ = read_file(source, error)
    overrides = _leaves(raw, "", source)
    if not overrides:
        raise error(None, "expected at least one key = value")
    for text in overrides:
        try:
            parse_override(text, source)
        except ScenarioError as exc:
            raise error(text.partition("=")[0], exc.reason) from None
    return overrides


def override_table(
    table: object, error: ErrorFactory, reserved: Mapping[str, str], section: str = "set"
) -> dict[str, object]:
    """A table of scenario overrides (a campaign's or a tuning's ``[set]``) as dotted keys.

    Each key is a ``--set`` key (``runs.config.scenario.is_override_key``), not one of
    ``reserved`` (key -> who sets it, in words), and each value has a TOML literal.

    Parameters
    ----------
    table : object
        The raw ``[set]`` value.
    error : ErrorFactory
        The file's ``error(field, reason)``.
    reserved : Mapping[str, str]
        Keys the file may not set, and why (the message).
    section : str
        The table's name in the messages.

    Returns
    -------
    dict[str, object]
        Dotted keys to values, in file order.

    Raises
    ------
    error(field, reason) : not a table, a malformed or reserved key, a value with no literal
    """
    if not isinstance(table, dict):
        raise error(section, f"expected a table of overrides, got {describe(table)}")
    flat = flatten(table)
    for key, value in flat.items():
        check_override_key(section, key, error, reserved)
        try:
            toml_value(value)
        except TypeError:
            raise error(
                f"{section}.{key}",
                f"expected a TOML value (number, string, boolean or array), got {describe(value)}",
            ) from None
    return flat


def check_override_key(
    section: str, key: str, error: ErrorFactory, reserved: Mapping[str, str]
) -> None:
    """Refuse ``key`` of ``section`` unless it is a ``--set`` key that is not ``reserved``.

    Parameters
    ----------
    section : str
        The table's name (``set``, ``grid``, ``sample``).
    key : str
        The dotted key.
    error : ErrorFactory
        The file's ``error(field, reason)``, raised at ``section.key``.
    reserved : Mapping[str, str]
        Keys the file may not set, and why.
    """
    if not is_override_key(key):  # the scenario's --set rule, said at the file's key
        raise error(
            f"{section}.{key}",
            "expected a scenario key (letters, digits, _ and - parts joined by dots)",
        )
    if key in reserved:
        raise error(f"{section}.{key}", reserved[key])
