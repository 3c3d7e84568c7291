"""One set of rules for checking numbers, vectors, flags and choices, shared by every layer.

hydro is the lowest layer (control and runs import it), so the rules live here. Every check
returns the value in its canonical type (``float``, ``int``, a read-only float64 array, the
chosen string) or raises :class:`InvalidValueError`, a ``ValueError`` that carries the field's name
and the expectation as attributes, so a caller that knows where the value came from (the
scenario loader knows the file and the dotted field) can say so without parsing the message.

The rules, the same everywhere:

- a *real number* is an ``int`` or ``float`` (NumPy's too), never a ``bool`` and never a
  string: ``True`` and ``"0.2"`` are rejected;
- it is finite unless ``allow_inf`` (then +inf only) is given; NaN is never accepted;
- bounds are ``gt``, ``ge``, ``lt``, ``le``; an *integer* is an ``int`` (not a float, not a
  bool);
- a *vector* is a list, tuple or 1-D array of real numbers of the stated length (a NumPy array
  of booleans, strings or objects is rejected); with ``broadcast`` one real number stands for
  all components;
- a *choice* is one of a fixed set of options, compared by equality (``1 == True`` is not
  allowed to sneak in: bools only match bools).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TypeVar

import numpy as np

__all__ = [
    "InvalidValueError",
    "boolean",
    "choice",
    "describe",
    "integer",
    "is_real",
    "nonnegative",
    "positive",
    "real",
    "require_nonnegative",
    "require_positive",
    "vector",
]

T = TypeVar("T")


class InvalidValueError(ValueError):
    """A value that breaks its field's rule.

    ``str()`` is one line: ``"<owner>.<field>: expected <expected>, got <value>"``.

    Parameters
    ----------
    field : the field's name as the checker was given it (e.g. ``"radius_m"``)
    owner : the object or table the field belongs to (e.g. ``"SphereRegion"``), or None
    expected : what was expected, a phrase (e.g. ``"a finite number > 0"``)
    got : the offending value, as given

    Each is kept as the attribute of the same name.
    """

    def __init__(self, field: str, expected: str, got: object, *, owner: str | None = None) -> None:
        self.field = field
        self.owner = owner
        self.expected = expected
        self.got = got
        super().__init__(f"{self.path}: {self.reason}")

    @property
    def path(self) -> str:
        """``owner.field``, or ``field`` without an owner."""
        return f"{self.owner}.{self.field}" if self.owner else self.field

    @property
    def reason(self) -> str:
        """``"expected …, got …"``: the message without the field."""
        return f"expected {self.expected}, got {describe(self.got)}"

    def __reduce__(self) -> tuple:  # picklable across process pools
        return (_rebuild, (self.field, self.expected, self.got, self.owner))


def _rebuild(field: str, expected: str, got: object, owner: str | None) -> InvalidValueError:
    return InvalidValueError(field, expected, got, owner=owner)


DESCRIBE_CHARS = 200
"""Longest description of a value in a message [characters] (a longer repr is cut: …)."""


def describe(value: object) -> str:
    """A value for an error message, with its type where a bare repr would mislead (at most
    about :data:`DESCRIBE_CHARS` characters of its repr).

    Parameters
    ----------
    value : object
        Any value (a TOML value, a NumPy array, None …).

    Returns
    -------
    str
        E.g. ``'true (a boolean)'``, ``"'abc' (a string)"``, ``'0.5'``, ``'a table'``,
        ``'nothing (None)'``; at most :data:`DESCRIBE_CHARS` characters, cut with ``…``.
    """
    text = _describe(value)
    return text if len(text) <= DESCRIBE_CHARS else f"{text[: DESCRIBE_CHARS - 1]}…"


def _describe(value: object) -> str:
    if isinstance(value, bool | np.bool_):
        return f"{str(bool(value)).lower()} (a boolean)"
    if isinstance(value, str):
        return f"{value!r} (a string)"
    if is_real(value):
        return repr(float(value)) if isinstance(value, np.floating) else repr(value)
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, np.ndarray):
        return f"{value.tolist()!r} (an array of shape {value.shape})"
    if isinstance(value, list | tuple):
        return f"{value!r} (an array)" if isinstance(value, list) else repr(value)
    if value is None:
        return "nothing (None)"
    return f"{value!r} (a {type(value).__name__})"


def is_real(value: object) -> bool:
    """True for an int or float (NumPy's too), False for bools, strings and everything else.

    Parameters
    ----------
    value : object
        Any value.

    Returns
    -------
    bool
        Whether it is a real number (NaN and inf included: finiteness is :func:`real`'s).
    """
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def _bounds(gt: float | None, ge: float | None, lt: float | None, le: float | None) -> str:
    parts = []
    for symbol, bound in ((">", gt), (">=", ge), ("<", lt), ("<=", le)):
        if bound is not None:
            parts.append(f"{symbol} {bound:g}")
    return " and ".join(parts)


def _within(
    x: float, gt: float | None, ge: float | None, lt: float | None, le: float | None
) -> bool:
    return (
        (gt is None or x > gt)
        and (ge is None or x >= ge)
        and (lt is None or x < lt)
        and (le is None or x <= le)
    )


def _number_phrase(
    allow_inf: bool, gt: float | None, ge: float | None, lt: float | None, le: float | None
) -> str:
    bounds = _bounds(gt, ge, lt, le)
    base = "a number" if allow_inf else "a finite number"
    phrase = f"{base} {bounds}" if bounds else base
    return f"{phrase} (inf allowed)" if allow_inf else phrase


def real(
    name: str,
    value: object,
    *,
    owner: str | None = None,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    allow_inf: bool = False,
) -> float:
    """``value`` as a float if it is a real number within the bounds, else InvalidValueError.

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate; an int or float (NumPy's too), not a bool or a string.
    owner : str or None
        The object or table the field belongs to, for the error (None: the field alone).
    gt, ge, lt, le : float or None
        Bounds, in the value's unit: > gt, >= ge, < lt, <= le (None: no bound).
    allow_inf : bool
        Admit +inf (never NaN, never −inf).

    Returns
    -------
    float
        The value.

    Raises
    ------
    InvalidValueError
        When it is not a real number, is not finite (unless +inf is allowed), or breaks a
        bound.
    """
    if is_real(value):
        x = float(value)  # type: ignore[arg-type]
        finite_ok = math.isfinite(x) or (allow_inf and x == math.inf)
        if finite_ok and _within(x, gt, ge, lt, le):
            return x
    raise InvalidValueError(name, _number_phrase(allow_inf, gt, ge, lt, le), value, owner=owner)


def positive(name: str, value: object, *, owner: str | None = None) -> float:
    """A finite real number > 0 (see :func:`real`).

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate.
    owner : str or None
        The field's object or table, for the error.

    Returns
    -------
    float
        The value, > 0 (else :class:`InvalidValueError`).
    """
    return real(name, value, owner=owner, gt=0.0)


def nonnegative(name: str, value: object, *, owner: str | None = None) -> float:
    """A finite real number >= 0 (see :func:`real`).

    Parameters
    ----------
    name, owner : str, str or None
        The field and its object or table, for the error.
    value : object
        The candidate.

    Returns
    -------
    float
        The value, >= 0 (else :class:`InvalidValueError`).
    """
    return real(name, value, owner=owner, ge=0.0)


def integer(
    name: str,
    value: object,
    *,
    owner: str | None = None,
    ge: int | None = None,
    le: int | None = None,
) -> int:
    """``value`` as an int if it is an integer (not a bool, not a float) within the bounds.

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate: an int or a NumPy integer (``2.0`` is refused).
    owner : str or None
        The field's object or table, for the error.
    ge, le : int or None
        Bounds: >= ge, <= le (None: no bound).

    Returns
    -------
    int
        The value.

    Raises
    ------
    InvalidValueError
        When it is not an integer or breaks a bound.
    """
    if isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_):
        if _within(int(value), None, ge, None, le):
            return int(value)
    bounds = _bounds(None, ge, None, le)
    raise InvalidValueError(name, f"an integer {bounds}".rstrip(), value, owner=owner)


def boolean(name: str, value: object, *, owner: str | None = None) -> bool:
    """``value`` if it is a bool (``True``/``False``; not 0, 1 or a string).

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate (a NumPy bool too).
    owner : str or None
        The field's object or table, for the error.

    Returns
    -------
    bool
        The value (else :class:`InvalidValueError`).
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    raise InvalidValueError(name, "true or false", value, owner=owner)


def vector(
    name: str,
    value: object,
    length: int = 3,
    *,
    owner: str | None = None,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    allow_inf: bool = False,
    broadcast: bool = False,
) -> np.ndarray:
    """``value`` as a read-only float64 array of shape (length,), else InvalidValueError.

    Every component obeys the rules and bounds of :func:`real`; with ``broadcast`` a single
    real number is repeated ``length`` times.

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate: a list, a tuple or a 1-D numeric NumPy array of ``length`` real
        numbers (or one number, with ``broadcast``).
    length : int
        The number of components.
    owner : str or None
        The field's object or table, for the error.
    gt, ge, lt, le : float or None
        Bounds on every component, in the value's unit (None: no bound).
    allow_inf : bool
        Admit +inf components (never NaN, never −inf).
    broadcast : bool
        Accept one number for all the components.

    Returns
    -------
    ndarray, shape (length,)
        The components, float64, read-only.

    Raises
    ------
    InvalidValueError
        On another length or kind, or a component that breaks the rules.
    """
    items: list[object] | None
    if broadcast and is_real(value):
        items = [value] * length
    elif isinstance(value, np.ndarray):
        ok_dtype = value.dtype.kind in "iuf" and value.ndim == 1
        items = list(value) if ok_dtype else None
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        items = None
    ok = items is not None and len(items) == length
    if ok:
        out = np.empty(length)
        for i, item in enumerate(items):  # type: ignore[arg-type]
            if not is_real(item):
                ok = False
                break
            x = float(item)  # type: ignore[arg-type]
            if not (math.isfinite(x) or (allow_inf and x == math.inf)):
                ok = False
                break
            if not _within(x, gt, ge, lt, le):
                ok = False
                break
            out[i] = x
        if ok:
            out.setflags(write=False)
            return out
    bounds = _bounds(gt, ge, lt, le)
    phrase = f"{length} {'numbers' if allow_inf else 'finite numbers'}"
    if bounds:
        phrase += f" {bounds}"
    if allow_inf:
        phrase += " (inf allowed)"
    if broadcast:
        phrase += " or one such number"
    raise InvalidValueError(name, phrase, value, owner=owner)


def choice(name: str, value: object, options: Iterable[T], *, owner: str | None = None) -> T:
    """``value`` if it equals one of ``options`` (same bool-ness), else InvalidValueError.

    Parameters
    ----------
    name : str
        The field's name, for the error.
    value : object
        The candidate (an array never matches).
    options : Iterable[T]
        The allowed values, e.g. ``("step", "smooth")``.
    owner : str or None
        The field's object or table, for the error.

    Returns
    -------
    T
        The option equal to ``value``.
    """
    options = tuple(options)
    for option in options:
        same_kind = isinstance(option, bool) == isinstance(value, bool)
        if same_kind and type(value) is not np.ndarray and value == option:
            return option
    listed = " | ".join(f'"{o}"' if isinstance(o, str) else repr(o) for o in options)
    raise InvalidValueError(name, f"one of {listed}", value, owner=owner)


def require_positive(owner: str, name: str, value: object) -> float:
    """:func:`positive` in the owner-first form the controllers' gain objects call.

    Parameters
    ----------
    owner : str
        The gains' owner, e.g. ``"smc"``.
    name : str
        The gain's name, e.g. ``"K"``.
    value : object
        The gain, in its unit.

    Returns
    -------
    float
        The value, a finite number > 0 (else :class:`InvalidValueError`).
    """
    return positive(name, value, owner=owner)


def require_nonnegative(owner: str, name: str, value: object) -> float:
    """:func:`nonnegative` in the owner-first form the controllers' gain objects call.

    Parameters
    ----------
    owner, name : str
        The gains' owner (``"stsmc"``) and the gain's name (``"k_s"``), for the error.
    value : object
        The gain, in its unit.

    Returns
    -------
    float
        The value, a finite number >= 0 (else :class:`InvalidValueError`).
    """
    return nonnegative(name, value, owner=owner)
