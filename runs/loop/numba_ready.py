"""Importing this module makes the process ready to run the closed loop from numba's cache.

It imports the modules a run uses (the loop and the streamed metrics; with them MuJoCo and
numba; the record spool, in ``runs.outputs``, which the loop does not import, is light) and
initializes numba's compiler state (``target_context.refresh()``: the typing and lowering
registries), which a process otherwise does at its first kernel call (about 0.3 s of CPU time
on this project's machine). No kernel is compiled or loaded, no MuJoCo model made and no
thread started.

``runs.run_pool``'s fork server imports it (multiprocessing's preload), so that every worker
forked from the server starts with this done once, for all of them.
"""

from numba.core.registry import cpu_target

import odin_sim.runs.loop.closed_loop
import odin_sim.runs.metrics.stream  # noqa: F401  (the modules of a run)

cpu_target.target_context.refresh()
