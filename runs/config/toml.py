"""The one TOML reader of the input files (scenarios, campaigns, tunings, overrides files).

Every input file is read the same way and every mistake in one is said the same way:

- :func:`read_file` reads a file: bounded in size (``common.limits``), UTF-8, TOML; it returns
  the table and the file's bytes (their SHA-256 is a result's provenance);
- :class:`Table` reads one TOML table with the rules of ``common.validation`` (numbers with
  their bounds, integers, choices, booleans, 3-vectors, sub-tables) and refuses the keys
  nobody read (:meth:`Table.finish`) or that are not known (:meth:`Table.only`);
- :class:`InputFileError` is the one message style: ``<file>: <field>: <expectation>``, one
  line (``runs.errors.one_line``), exit 2 from the CLI. ``ScenarioError``, ``CampaignError``,
  ``TuningError`` and ``OverridesFileError`` are its kinds;
- :func:`flatten` turns nested tables into dotted keys and :func:`toml_value` writes a value
  back as a TOML literal (the ``--set`` strings a campaign or a tuning hands to a scenario).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TypeVar

from odin_sim.common import validation as check
from odin_sim.common.limits import file_size_reason
from odin_sim.runs.errors import UserError, one_line

__all__ = [
    "REQUIRED",
    "ErrorFactory",
    "InputFileError",
    "Table",
    "flatten",
    "read_file",
    "toml_value",
]

T = TypeVar("T")
ErrorFactory = Callable[[str | None, str], Exception]
"""``error(field, reason)``: the exception to raise for ``field`` (None: the whole file)."""

REQUIRED = object()
"""The default of a field that has none: reading it when absent is 'missing (required)'."""


class InputFileError(UserError):
    """A mistake in an input file: ``str()`` is one line, ``<file>: <field>: <expectation>``.

    Parameters
    ----------
    source : the file (or the name given for it) concerned
    field : dotted path of the offending field, or None for whole-file problems
    reason : what was expected and what was found

    Each is kept as the attribute of the same name (``source`` as a str).
    """

    def __init__(self, source: str | Path, field: str | None, reason: str) -> None:
        self.source = str(source)
        self.field = field
        self.reason = reason
        where = f"{self.source}: {field}" if field else self.source
        super().__init__(one_line(f"{where}: {reason}"))

    def __reduce__(self) -> tuple:  # picklable across process pools, like InvalidValueError
        return (type(self), (self.source, self.field, self.reason))


def read_file(source: Path, error: ErrorFactory) -> tuple[dict, bytes]:
    """The TOML table of ``source`` and the file's bytes.

    The text is UTF-8 with universal newlines (as ``Path.read_text`` reads it). A file past
    ``common.limits.MAX_FILE_BYTES``, one that cannot be read or decoded and one that is
    not TOML are ``error(None, reason)``.

    Parameters
    ----------
    source : Path
        The input file.
    error : ErrorFactory
        The file kind's error factory, ``error(field, reason)``.

    Returns
    -------
    tuple[dict, bytes]
        The top-level table and the file's bytes as read (for its SHA-256).
    """
    too_big = file_size_reason(source)
    if too_big:
        raise error(None, too_big)
    try:
        data = source.read_bytes()
        text = data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
        return tomllib.loads(text), data
    except tomllib.TOMLDecodeError as exc:
        raise error(None, f"invalid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(None, f"cannot read the file: {exc}") from None


class Table:
    """Typed access to one TOML table; ``finish()`` rejects the keys nobody read.

    Parameters
    ----------
    error : ErrorFactory
        ``error(field, reason)`` makes the exception for a dotted field (the file's error
        kind).
    data : Mapping[str, object]
        The table as TOML read it.
    prefix : str
        The table's own dotted path ("" for the file's top level).
    """

    def __init__(self, error: ErrorFactory, data: Mapping[str, object], prefix: str = "") -> None:
        self.make_error = error
        self.data = data
        self.prefix = prefix
        self.read: set[str] = set()

    def path(self, key: str) -> str:
        """The dotted path of ``key`` in the file.

        Parameters
        ----------
        key : str
            A key of this table.

        Returns
        -------
        str
            ``prefix.key``, or ``key`` at the top level.
        """
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str | None, reason: str) -> Exception:
        """The file kind's exception for ``key`` (not raised here).

        Parameters
        ----------
        key : str or None
            A key of this table; None: the table itself.
        reason : str
            What was expected and what was found.

        Returns
        -------
        Exception
            ``error(path, reason)``.
        """
        return self.make_error(self.path(key) if key is not None else self.prefix or None, reason)

    def has(self, key: str) -> bool:
        """Whether the table holds ``key`` (it is not marked read).

        Parameters
        ----------
        key : str
            A key.

        Returns
        -------
        bool
            ``key in data``.
        """
        return key in self.data

    def get(self, key: str, default: object = REQUIRED) -> object:
        """The raw value of ``key`` (marked read), ``default`` if absent, or 'missing'.

        Parameters
        ----------
        key : str
            A key.
        default : object
            The value when absent; :data:`REQUIRED`: absent is an error.

        Returns
        -------
        object
            The value as TOML read it.
        """
        self.read.add(key)
        if key in self.data:
            return self.data[key]
        if default is REQUIRED:
            raise self.error(key, "missing (required)")
        return default

    def checked(self, key: str, rule: Callable[..., T], value: object, **bounds: object) -> T:
        """``rule(key, value, **bounds)`` (a common.validation check), its error made ours.

        A ``note`` in ``bounds`` says what the value is for, in words; the rule's expectation
        follows it in brackets.

        Parameters
        ----------
        key : str
            The key (named by the error).
        rule : Callable[..., T]
            A ``common.validation`` checker, ``rule(name, value, **bounds)``.
        value : object
            The value to check.
        **bounds : object
            The rule's keyword arguments, and ``note``.

        Returns
        -------
        T
            The rule's value.
        """
        note = bounds.pop("note", "")
        try:
            return rule(key, value, **bounds)
        except check.InvalidValueError as exc:
            reason = (
                f"expected {note} ({exc.expected}), got {check.describe(exc.got)}"
                if note
                else exc.reason
            )
            raise self.error(key, reason) from None

    def number(self, key: str, default: object = REQUIRED, **bounds: object) -> float:
        """A finite real number; ``bounds``: gt, ge, lt, le, note (see common.validation.real).

        A default of None is returned as is (the field is optional).

        Parameters
        ----------
        key : str
            The key.
        default : object
            The value when absent (None: optional; :data:`REQUIRED`: required).
        **bounds : object
            gt, ge, lt, le (in the field's unit), allow_inf, note.

        Returns
        -------
        float
            The number, in the field's unit (None for an absent optional one).
        """
        value = self.get(key, default)
        if value is None and default is None:
            return None  # type: ignore[return-value]
        return self.checked(key, check.real, value, **bounds)

    def integer(
        self, key: str, default: object = REQUIRED, *, ge: int = 0, le: int | None = None
    ) -> int:
        """An integer >= ``ge`` (and <= ``le``; not a float, not a boolean).

        Parameters
        ----------
        key : str
            The key.
        default : object
            The value when absent (:data:`REQUIRED`: required).
        ge, le : int or None
            Bounds (``ge`` defaults to 0).

        Returns
        -------
        int
            The integer.
        """
        return self.checked(key, check.integer, self.get(key, default), ge=ge, le=le)

    def string(self, key: str, default: object = REQUIRED) -> str:
        """A string (any, the empty one too).

        Parameters
        ----------
        key : str
            The key.
        default : object
            The value when absent (:data:`REQUIRED`: required).

        Returns
        -------
        str
            The string.
        """
        value = self.get(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {check.describe(value)}")
        return value

    def choice(self, key: str, choices: Sequence[str], default: object = REQUIRED) -> str:
        """One of ``choices``.

        Parameters
        ----------
        key : str
            The key.
        choices : Sequence[str]
            The allowed strings.
        default : object
            The value when absent (:data:`REQUIRED`: required).

        Returns
        -------
        str
            The choice.
        """
        return self.checked(key, check.choice, self.get(key, default), options=choices)

    def boolean(self, key: str, default: object = REQUIRED) -> bool:
        """true or false.

        Parameters
        ----------
        key : str
            The key.
        default : object
            The value when absent (:data:`REQUIRED`: required).

        Returns
        -------
        bool
            The value.
        """
        return self.checked(key, check.boolean, self.get(key, default))

    def vector3(
        self,
        key: str,
        default: object = REQUIRED,
        *,
        scalar_ok: bool = False,
        **bounds: object,
    ) -> tuple[float, float, float]:
        """Three numbers [x, y, z] (or one number broadcast, if ``scalar_ok``); ``bounds``:
        gt, ge, lt, le, allow_inf (see common.validation.vector).

        Parameters
        ----------
        key : str
            The key.
        default : object
            The value when absent (:data:`REQUIRED`: required).
        scalar_ok : bool
            Accept one number for the three.
        **bounds : object
            Bounds on each component, in the field's unit, and note.

        Returns
        -------
        tuple[float, float, float]
            The components, in the field's unit (e.g. [m] in W for a position).
        """
        array = self.checked(
            key, check.vector, self.get(key, default), length=3, broadcast=scalar_ok, **bounds
        )
        x, y, z = array.tolist()
        return (x, y, z)

    def table(self, key: str, *, required: bool = False) -> Table | None:
        """The sub-table ``key`` (marked read), with its dotted path.

        Parameters
        ----------
        key : str
            The key.
        required : bool
            Whether an absent table is an error.

        Returns
        -------
        Table or None
            The sub-table, or None when absent and not required.
        """
        self.read.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "missing table (required)")
            return None
        value = self.data[key]
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, got {check.describe(value)}")
        return Table(self.make_error, value, self.path(key))

    def only(self, keys: Sequence[str]) -> None:
        """Refuse the first key that is not one of ``keys`` (listed in this order).

        Parameters
        ----------
        keys : Sequence[str]
            The known keys, as the message lists them.
        """
        for key in self.data:
            if key not in keys:
                raise self.error(key, f"unknown key (expected one of: {', '.join(keys)})")

    def require(self, keys: Sequence[str]) -> None:
        """Refuse a table that lacks one of ``keys`` (the first missing one is named).

        Parameters
        ----------
        keys : Sequence[str]
            The required keys.
        """
        for key in keys:
            if key not in self.data:
                raise self.error(key, "missing (required)")

    def finish(self, what: str = "") -> None:
        """Refuse the first key nobody read (``what`` says for which kind of table).

        Parameters
        ----------
        what : str
            E.g. ``"(expected [controllers.common] or a controller name)"``; empty: nothing
            said.
        """
        unknown = [k for k in self.data if k not in self.read]
        if unknown:
            allowed = ", ".join(sorted(self.read)) or "none"
            scope = f" {what}" if what else ""
            raise self.error(unknown[0], f"unknown key{scope} (expected one of: {allowed})")


def flatten(table: Mapping, prefix: str = "", leaf=lambda _v: False) -> dict[str, object]:
    """Nested TOML tables as dotted keys (``a.b = 1`` and ``"a.b" = 1`` are the same key);
    a table for which ``leaf(table)`` is true is kept as a value.

    Parameters
    ----------
    table : Mapping
        A TOML table.
    prefix : str
        The dotted path of ``table`` ("" at the top).
    leaf : Callable[[dict], bool]
        Which sub-tables are values (by default none).

    Returns
    -------
    dict[str, object]
        Dotted keys to values, in the table's order.
    """
    flat: dict[str, object] = {}
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and not leaf(value):
            flat.update(flatten(value, name, leaf))
        else:
            flat[name] = value
    return flat


_CONTROL = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")
"""The characters a TOML basic string cannot hold as they are (tab can): written \\uXXXX."""


def toml_value(value: object) -> str:
    """``value`` as a TOML literal, for ``--set``-style overrides (TypeError if it has none).

    Parameters
    ----------
    value : bool, int, float, str, or a list or tuple of them
        A leaf of a TOML table (a table itself has no literal here: an override is a leaf).

    Returns
    -------
    str
        Its literal, which ``tomllib`` reads back equal: NaN and ±inf as ``nan``/``inf``, a
        string's backslash and quote escaped, its control characters as ``\\uXXXX``.
    """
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
        escaped = value.replace("\\", "\\\\").replace('"', '\\"')
        return '"' + _CONTROL.sub(lambda m: f"\\u{ord(m.group()):04x}", escaped) + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML literal for {value!r}")
