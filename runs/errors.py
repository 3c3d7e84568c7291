"""The errors the command line reports without a traceback, and its name."""

from odin_sim.hydro import mujoco_log

PROG = "odin-sim"
"""The command's name, as messages print it."""


class UserError(Exception):
    """A mistake of the user's: reported as one line, exit status 2."""


class SimulationUnstableError(RuntimeError):
    """The physics blew up (MuJoCo flagged NaN, Inf or huge values): the run has no result.

    The message ends with MuJoCo's own warnings since the simulator was set up
    (``hydro.mujoco_log``, which keeps them off the terminal and out of ``MUJOCO_LOG.TXT``),
    on the same line: "...; MuJoCo: Nan, Inf or huge value in CTRL at ACTUATOR 1. ...".
    """

    def __init__(self, message: str) -> None:
        warnings = mujoco_log.take()
        if warnings:
            message = f"{message}; MuJoCo: {' | '.join(warnings)}"
        super().__init__(message)
