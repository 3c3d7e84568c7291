"""MuJoCo's warnings kept in the process instead of on stdout and in ``MUJOCO_LOG.TXT``.

MuJoCo's default warning handler prints ``WARNING: ...`` to the terminal and appends the text
to ``MUJOCO_LOG.TXT`` in the current folder, which a command line tool must not do (an unstable
run would litter the user's folder and break the one-line error contract of ``odin-sim``).
:func:`install` replaces the handler (``mujoco.set_mju_user_warning``, one slot per process)
with one that keeps the last few messages in memory; :func:`take` returns them and forgets
them, so that the error which reports the instability can quote MuJoCo's own words. The
handler also receives warnings raised inside the compiled loop (numba calls ``mj_step`` in the
same library). A handler that someone else installed first is left alone.
"""

from __future__ import annotations

import collections
import threading

import mujoco

MAX_MESSAGES = 8
"""Messages kept; MuJoCo warns once per kind and run, so a few suffice."""

_messages: collections.deque[str] = collections.deque(maxlen=MAX_MESSAGES)
_lock = threading.Lock()
_handler_installed = False


def _keep(message: str) -> None:
    with _lock:
        _messages.append(" ".join(str(message).split()))  # one line


def install() -> None:
    """Route MuJoCo's warnings to this module (idempotent; keeps a foreign handler)."""
    global _handler_installed
    if _handler_installed:
        return
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_keep)
    _handler_installed = True


def take() -> list[str]:
    """The warnings kept since the last call, oldest first, each one line; then forgets them.

    Returns
    -------
    list[str]
        MuJoCo's warning messages (empty when there were none).
    """
    with _lock:
        messages = list(_messages)
        _messages.clear()
    return messages
