"""Gymnasium environments of ODIN in the project's closed loop (issue 21).

``import odin_sim.envs`` registers three ids (``gymnasium.register_envs(odin_sim.envs)`` is the
same import, spelled for linters):

- ``odin_sim/StationKeeping-v0``: hold a point in a current drawn per episode;
- ``odin_sim/PaperTrack-v0``: the paper's path and current window, ``case="a"`` or ``"b"``;
- ``odin_sim/Scenario-v0``: any scenario (``scenario=NAME_OR_FILE``, ``set=[...]``).

Spaces, reward, termination and info: ``envs.env``; options: ``envs.options`` and
``envs.sources``; the agent in the loop: ``envs.agent`` and ``envs.kernels``; N vehicles in
one compiled call: ``envs.vector`` (``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")``).
"""

from __future__ import annotations

import gymnasium

IDS = ("odin_sim/StationKeeping-v0", "odin_sim/PaperTrack-v0", "odin_sim/Scenario-v0")
"""The registered environment ids."""

_CLASSES = {
    "odin_sim/StationKeeping-v0": "StationKeeping",
    "odin_sim/PaperTrack-v0": "PaperTrack",
    "odin_sim/Scenario-v0": "Scenario",
}


def _register() -> None:
    for env_id, name in _CLASSES.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"odin_sim.envs.env:{name}Env",
            vector_entry_point=f"odin_sim.envs.vector:{name}VectorEnv",
        )


_register()
