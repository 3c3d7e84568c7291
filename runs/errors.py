"""The errors the command line reports without a traceback, and its name."""

PROG = "odin-sim"
"""The command's name, as messages print it."""


class UserError(Exception):
    """A mistake of the user's: reported as one line, exit status 2."""


class SimulationUnstableError(RuntimeError):
    """The physics blew up (MuJoCo flagged NaN, Inf or huge values): the run has no result."""
