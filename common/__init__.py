"""Infrastructure shared by every layer: validation, atomic files, the numba cache and kernel
decorators, MuJoCo's C glue, log and timers, frames, input limits.

It imports no other odin_sim package.
"""

import odin_sim.common.numba_cache  # noqa: F401  (before any kernel is compiled)
