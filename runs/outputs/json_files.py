"""JSON output files: a JSON-ready copy of results, written atomically.

Every JSON file odin-sim writes (``metrics.json`` of ``run``/``compare``, ``summary.json`` and
``campaign.json`` of a sweep) goes through :func:`write_json`: arrays become lists, non-finite
floats become ``null`` (JSON has no NaN), paths and other objects their ``str``.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odin_sim.common import atomic


def jsonable(value: Any) -> Any:
    """JSON-ready copy: arrays to lists, non-finite floats to None, paths to strings.

    Parameters
    ----------
    value : Any
        Mappings, sequences, NumPy arrays and scalars, dataclasses, numbers, strings, None;
        anything else is written as its ``str``.

    Returns
    -------
    Any
        Dicts (string keys), lists, bools, ints, finite floats, strings and None.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    return str(value)


def write_json(path: Path, data: object) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically (common.atomic: temporary file,
    fsync, ``os.replace``).

    Parameters
    ----------
    path : Path
        The file (its folder must exist).
    data : object
        Anything :func:`jsonable` takes; NaN and inf are written as null.
    """
    atomic.write_text(path, json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n")
