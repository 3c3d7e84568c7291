"""Where the tests find the checkout: the repository root and the tests' data folder."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
"""The repository root (the checkout the tests run from)."""
DATA = REPO / "tests" / "data"
"""Input files written for the tests (scenarios, campaigns)."""
