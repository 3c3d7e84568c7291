"""The ``odin-sim`` command line: list scenarios, run one controller or compare all four, view.

::

    odin-sim list
    odin-sim run SCENARIO --controller NAME [--out DIR] [--seed N] [--overrides FILE]
                 [--set KEY=VALUE ...] [-q]
    odin-sim compare SCENARIO [--out DIR] [--jobs N] [--seed N] [--overrides FILE]
                     [--set KEY=VALUE ...] [-q]
    odin-sim sweep CAMPAIGN [--out DIR] [--workers N | --scheduler ADDRESS] [--resume] [-q]
    odin-sim tune TUNING [--out DIR] [--trials N] [--workers N | --scheduler ADDRESS]
                  [--resume] [-q]
    odin-sim view PATH [--web] [--port P] [--web-viewer-port W]

A user mistake (a bad scenario field, an unknown controller, a missing file, a malformed
``--set``) prints one line ``odin-sim: error: <message>`` on stderr and exits with status 2;
everything is validated before a run starts, and no output file appears unless every run
succeeded. Results are staged in a hidden folder inside the output folder and moved into place
(``os.replace``) at the end, under the folder's writer lock (common.atomic: a second writer is
refused with status 2). Ctrl-C, SIGTERM and SIGHUP stop cleanly with status 128 + the signal
number (runs.stopping); a run too long to be run (steps, or recordings beyond the free disk)
is refused before it starts.

Each command is one module here (``list_cmd``, ``run_cmd``, ``compare_cmd``, ``sweep_cmd``,
``tune_cmd``, ``view_cmd``) that parses its options and prints; what it does is a function of
the Python API (``odin_sim.runs``: ``record_run``, ``compare``, ``sweep_campaign``,
``tune_gains``), reached through that package's lazy names so that ``odin-sim --help`` and
``odin-sim list`` import no more than they need. No module outside this package imports it.
"""

from __future__ import annotations

from odin_sim.runs import headless  # noqa: F401  # isort: skip  (before MuJoCo is imported)

import argparse
import sys
from collections.abc import Sequence

from odin_sim.runs import stopping
from odin_sim.runs.cli import compare_cmd, list_cmd, run_cmd, sweep_cmd, tune_cmd, view_cmd
from odin_sim.runs.config.scenario import ScenarioError
from odin_sim.runs.errors import PROG, RunFailedError, UserError, one_line
from odin_sim.runs.version import package_version


class _UsageError(UserError):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with errors reported like every other user mistake (one line, status 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests).

    Returns
    -------
    argparse.ArgumentParser
        ``odin-sim`` with ``--version`` and its sub-commands; a usage error raises the
        one-line user error (status 2), not argparse's exit.
    """
    parser = _Parser(
        prog=PROG,
        description="MuJoCo simulation of the ODIN AUV: SMC, fuzzy SMC, STSMC and the "
        "region-boundary STSMC under ocean currents (Putranti & Ismail).",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {package_version()}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in (list_cmd, run_cmd, compare_cmd, sweep_cmd, tune_cmd, view_cmd):
        command.add_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``odin-sim``: the exit status (0 ok, 1 a run failed, 2 usage).

    ``argv`` None is the console command (its arguments from ``sys.argv``): once the command is
    done, the process ends with the status (``runs.stopping.end_process``: output flushed, exit
    handlers run, no interpreter teardown). With ``argv`` given, the status is returned.

    Parameters
    ----------
    argv : Sequence[str] or None
        The arguments after the program's name; None: ``sys.argv``, and the process ends.

    Returns
    -------
    int
        The exit status: 0, 1 (a run failed), 2 (a user mistake), 128 + a stop signal.
    """
    status = _main(argv)
    if argv is None:
        stopping.end_process(status)
    return status


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        with stopping.handling():  # SIGTERM and SIGHUP like Ctrl-C
            return int(args.func(args))
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except (UserError, ScenarioError) as exc:
        print(f"{PROG}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except RunFailedError as exc:
        if not exc.has_traceback:
            print(f"{PROG}: error: {one_line(exc.detail)}; no output was written", file=sys.stderr)
            return 1
        print(exc.detail.rstrip(), file=sys.stderr)
        print(
            f"{PROG}: error: the {exc.controller} run failed (traceback above); no output "
            "was written",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM / SIGHUP (runs.stopping)
        name = stopping.signal_name(exc)
        print(f"{PROG}: interrupted ({name}); no output was written", file=sys.stderr)
        return stopping.exit_status(exc)
