"""Controllers of the paper and the kinematics, references and objective regions they share."""

import odin_sim.common.numba_cache  # noqa: F401  (before any kernel is compiled)
