"""The user-mistake error of the command line, and its name."""

PROG = "odin-sim"
"""The command's name, as messages print it."""


class UserError(Exception):
    """A mistake of the user's: reported as one line, exit status 2."""
