"""The ``odin-sim`` command's entry point: ``compare``'s fork server first, then the CLI.

Importing the CLI (``runs.cli``: numba, MuJoCo, the controllers) takes about a second; so does
the fork server's own start-up (``runs.fork_server``). Started here, before the CLI is
imported, the server imports on the other core meanwhile. Nothing here imports numba: the
server starts about 0.05 s after Python.

A stop (Ctrl-C, SIGTERM, SIGHUP) during those imports, before the CLI handles stops itself,
ends the command once they are done, with the CLI's one line, 128 + the signal's number and
no traceback (the server ignores SIGINT: ``runs.fork_server``).
"""

from __future__ import annotations

import sys

from odin_sim.runs import headless  # noqa: F401  # isort: skip  (before the server imports MuJoCo)
from odin_sim.runs import fork_server, stopping

PROG = "odin-sim"
"""The command's name in its messages (``runs.cli.PROG``, not imported before the stop
handlers are in place)."""


def main() -> int:
    """``odin-sim``: start ``compare``'s fork server if the command needs one, then run the CLI
    (``runs.cli.main``), which ends the process with the command's status.

    Returns
    -------
    int
        The exit status (``runs.cli.main``; the process ends before it is returned).
    """
    try:
        # A stop during the imports is raised once they are done: raised inside one, it
        # could be turned into an ImportError and swallowed by a library's optional import.
        # The handlers stay until the CLI installs its own (``runs.cli``, once it has read
        # its arguments).
        with stopping.handling():
            with stopping.deferred():
                fork_server.start_early(sys.argv[1:])
                from odin_sim.runs.cli import main as cli_main
            return cli_main()
    except KeyboardInterrupt as exc:  # a stop before the CLI handles stops itself
        name = stopping.signal_name(exc)
        print(f"{PROG}: interrupted ({name}); no output was written", file=sys.stderr)
        stopping.end_process(stopping.exit_status(exc))
