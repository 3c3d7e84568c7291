"""The errors the command line reports without a traceback, and its name."""

import re
from pathlib import Path

from odin_sim.common import mujoco_log

PROG = "odin-sim"
"""The command's name, as messages print it."""

MESSAGE_CHARS = 1000
"""Longest error message [characters]: a longer one (a huge value echoed) is cut in the middle."""

_LINE_BREAKING = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def one_line(text: str) -> str:
    """``text`` with every character that would break or garble the line escaped: control
    characters and the separators ``str.splitlines`` splits at (``\\n``, ``\\x0b``,
    ``\\x85``, ``\\u2028``, ...), as Python writes them in a string literal, and cut to
    :data:`MESSAGE_CHARS`. A file's key or value is echoed in an error message; the message
    must stay one readable line.

    Parameters
    ----------
    text : str
        A message.

    Returns
    -------
    str
        One line; past :data:`MESSAGE_CHARS` characters its first 450 and last 500 are kept
        around ``… [n characters cut] …``.
    """
    text = _LINE_BREAKING.sub(lambda m: repr(m.group())[1:-1], text)
    if len(text) > MESSAGE_CHARS:  # a very long name or value echoed: keep both ends
        head, tail = 450, 500  # the file and field, the expectation (and what was found)
        text = f"{text[:head]} … [{len(text) - head - tail} characters cut] … {text[-tail:]}"
    return text


def is_file(path: Path) -> bool:
    """``path.is_file()``, False for a path the system cannot look up at all (too long, a NUL
    byte: ``OSError``, ``ValueError``), which the callers report like a missing file.

    Parameters
    ----------
    path : Path
        Any path.

    Returns
    -------
    bool
        Whether it is an existing regular file (links followed).
    """
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def expand_user(path: Path) -> Path:
    """``path.expanduser()``, or ``path`` itself when the home folder it names is unknown
    (``~nosuchuser/x``: a RuntimeError), which the callers then report as a missing file.

    Parameters
    ----------
    path : Path
        Any path.

    Returns
    -------
    Path
        ``~`` and ``~user`` expanded where they can be.
    """
    try:
        return path.expanduser()
    except RuntimeError:
        return path


def is_dir(path: Path) -> bool:
    """``path.is_dir()``, False for a path that cannot be looked up (see :func:`is_file`).

    Parameters
    ----------
    path : Path
        Any path.

    Returns
    -------
    bool
        Whether it is an existing folder.
    """
    try:
        return path.is_dir()
    except (OSError, ValueError):
        return False


class UserError(Exception):
    """A mistake of the user's: reported as one line, exit status 2."""


class RunFailedError(Exception):
    """A run raised: ``detail`` is its traceback, or its message alone when it is unstable.

    Parameters
    ----------
    controller : str
        The run's controller (the exception's message).
    detail : str
        The traceback, or the message.
    has_traceback : bool
        Whether ``detail`` is a traceback.

    Each is kept as the attribute of the same name.
    """

    def __init__(self, controller: str, detail: str, has_traceback: bool = True) -> None:
        super().__init__(controller)
        self.controller = controller
        self.detail = detail
        self.has_traceback = has_traceback


class SimulationUnstableError(RuntimeError):
    """The physics blew up (MuJoCo flagged NaN, Inf or huge values): the run has no result.

    The message ends with MuJoCo's own warnings since the simulator was set up
    (``common.mujoco_log``, which keeps them off the terminal and out of ``MUJOCO_LOG.TXT``),
    on the same line: "...; MuJoCo: Nan, Inf or huge value in CTRL at ACTUATOR 1. ...".

    Parameters
    ----------
    message : str
        What became unstable, and when; MuJoCo's warnings are appended (and forgotten).
    """

    def __init__(self, message: str) -> None:
        warnings = mujoco_log.take()
        if warnings:
            message = f"{message}; MuJoCo: {' | '.join(warnings)}"
        super().__init__(message)
