"""Scenarios, the closed-loop runner, metrics, Rerun recordings and the ``odin-sim`` CLI."""

import odin_sim.common.numba_cache  # noqa: F401  (before any kernel is compiled)
