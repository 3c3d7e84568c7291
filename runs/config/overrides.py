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
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

from odin_sim.common.limits import file_size_reason
from odin_sim.runs.config.scenario import ScenarioError, parse_override
from odin_sim.runs.errors import UserError, is_file, one_line


class OverridesFileError(UserError):
    """An overrides file is wrong: ``<file>: <key>: <expectation>``."""

    def __init__(self, source: str | Path, key: str | None, reason: str) -> None:
        where = f"{source}: {key}" if key else str(source)
        super().__init__(one_line(f"{where}: {reason}"))


def toml_value(value: object) -> str:
    """``value`` as a TOML literal, for ``--set``-style overrides."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML literal for {value!r}")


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

    Raises
    ------
    OverridesFileError : missing or unreadable file, invalid TOML, an empty file, a bad key
    """
    source = Path(path)
    if not is_file(source):
        raise OverridesFileError(source, None, "no such file (expected a TOML overrides file)")
    too_big = file_size_reason(source)
    if too_big:
        raise OverridesFileError(source, None, too_big)
    try:
        raw = tomllib.loads(source.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise OverridesFileError(source, None, f"invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OverridesFileError(source, None, f"cannot read the file: {exc}") from None
    overrides = _leaves(raw, "", source)
    if not overrides:
        raise OverridesFileError(source, None, "expected at least one key = value")
    for text in overrides:
        try:
            parse_override(text, source)
        except ScenarioError as exc:
            raise OverridesFileError(source, text.partition("=")[0], exc.reason) from None
    return overrides
