"""Scenarios, the closed-loop runner, metrics, Rerun recordings and the ``odin-sim`` CLI."""
