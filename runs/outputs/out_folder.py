"""The output folder of a command: checked before any work starts."""

from __future__ import annotations

import os
from pathlib import Path

from odin_sim.runs.errors import UserError


def check_out_dir(out: Path) -> None:
    """Fail now (not after an hour of simulation) if ``out`` cannot be a writable folder.

    Parameters
    ----------
    out : Path
        The output folder (created later, not here).

    Raises
    ------
    UserError
        ``out`` exists and is not a writable directory, or cannot be created.
    """
    try:
        exists = out.exists()
    except (OSError, ValueError) as exc:  # too long a name, a NUL byte, ...
        raise UserError(f"--out {out}: not a usable path ({exc})") from None
    if exists:
        if not out.is_dir():
            raise UserError(f"--out {out}: exists and is not a directory")
        if not os.access(out, os.W_OK | os.X_OK):
            raise UserError(f"--out {out}: directory is not writable")
        return
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"--out {out}: cannot create it ({parent} is not a writable directory)")
