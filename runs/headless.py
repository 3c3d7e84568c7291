"""The command line and the processes it starts use no display: MuJoCo without OpenGL.

Imported first by ``odin_sim.runs.launch`` (the command's entry point, before the fork server
starts) and ``odin_sim.runs.cli``, before anything imports ``mujoco``: with
``MUJOCO_GL=disable`` MuJoCo's import skips its OpenGL context, whose GLFW library search starts
a Python subprocess per candidate library (≈ 0.3 s of wall time in every process measured on
this project's machine) for a renderer no command uses (recordings are Rerun's, figures
matplotlib's Agg). The variable is set only if unset (a user's own choice stands) and is
inherited by the workers the command starts (``runs.run_pool``, Dask's). The library
(``import odin_sim``) does not set it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "disable")
