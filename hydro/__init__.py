"""ODIN vehicle physics on MuJoCo.

Parameters (``params``), model building (``model``), hydrodynamic forces (``forces``), ocean
currents (``currents``), thruster allocation (``allocation``) and the simulator API
(``simulator``).
"""

import odin_sim.common.numba_cache  # noqa: F401  (before any kernel is compiled)
