"""Checks shared by the controllers' gain objects: one clear message naming the field."""

from __future__ import annotations

import math


def require_positive(owner: str, name: str, value: object) -> float:
    """``value`` as a float if it is a finite number > 0, else ValueError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name}: expected a finite number > 0, got {value!r}")
    if value <= 0:
        raise ValueError(f"{owner}.{name}: expected a finite number > 0, got {value!r}")
    return float(value)


def require_nonnegative(owner: str, name: str, value: object) -> float:
    """``value`` as a float if it is a finite number >= 0, else ValueError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{owner}.{name}: expected a finite number >= 0, got {value!r}")
    if value < 0:
        raise ValueError(f"{owner}.{name}: expected a finite number >= 0, got {value!r}")
    return float(value)
