"""``odin-sim run``: one controller on a scenario (``runs.record_run``), and its summary."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import odin_sim.runs as api
from odin_sim.control import registry
from odin_sim.runs.cli.scenario_options import add_scenario_options, overrides
from odin_sim.runs.cli.summary import print_written, summary


def add_parser(commands: Any) -> None:
    """Register ``run`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``run``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "run",
        help="run one controller on a scenario",
        description="Run one controller on a scenario; write DIR/<controller>.rrd (Rerun) and "
        "DIR/metrics.json, and print a summary of the metrics.",
    )
    add_scenario_options(p)
    p.add_argument(
        "-c",
        "--controller",
        required=True,
        metavar="NAME",
        help=f"controller: {', '.join(registry.installed_names())}, or a plug-in "
        "path/to/file.py:NAME (see README, 'Writing a controller')",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Run the ``run`` command; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 (a failure raises: ``main`` reports it with its status).
    """
    controllers = api.resolve_controllers([args.controller])
    scenario = api.load_scenario(args.scenario, overrides(args))
    done = api.record_run(
        scenario, next(iter(controllers.values())), args.out,
        stream=None if args.quiet else sys.stderr,
    )  # fmt: skip
    if not args.quiet:
        print(summary(done.scenario, next(iter(done.outcomes.values()))))
        print_written(done.written)
    return 0
