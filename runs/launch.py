"""The ``odin-sim`` command's entry point: ``compare``'s fork server first, then the CLI.

Importing the CLI (``runs.cli``: numba, MuJoCo, the controllers) takes about a second; so does
the fork server's own start-up (``runs.fork_server``). Started here, before the CLI is
imported, the server imports on the other core meanwhile. Nothing here imports numba: the
server starts about 0.05 s after Python.
"""

from __future__ import annotations

import sys

from odin_sim.runs import headless  # noqa: F401  # isort: skip  (before the server imports MuJoCo)
from odin_sim.runs import fork_server


def main() -> int:
    """``odin-sim``: start ``compare``'s fork server if the command needs one, then run the CLI
    (``runs.cli.main``), which ends the process with the command's status.

    Returns
    -------
    int
        The exit status (``runs.cli.main``; the process ends before it is returned).
    """
    fork_server.start_early(sys.argv[1:])
    from odin_sim.runs.cli import main as cli_main

    return cli_main()
