"""The odin-sim version written into recordings and results."""

from __future__ import annotations

import tomllib
from importlib import metadata
from pathlib import Path


def package_version() -> str:
    """The installed odin-sim version, else the one in the source tree's pyproject.toml.

    Returns
    -------
    str
        E.g. ``"0.9.0"``; ``"unknown"`` when neither can be read.
    """
    try:
        return metadata.version("odin-sim")
    except metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    try:
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"
