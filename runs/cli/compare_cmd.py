"""``odin-sim compare``: the controllers on a scenario (``runs.compare``), and the table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import odin_sim.runs as api
from odin_sim.control import registry
from odin_sim.runs.cli.scenario_options import add_scenario_options, overrides
from odin_sim.runs.cli.summary import print_written
from odin_sim.runs.errors import PROG


def add_parser(commands: Any) -> None:
    """Register ``compare`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``compare``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "compare",
        help="run the controllers (default: the paper's four) on a scenario and compare them",
        description="Run the controllers in parallel processes; write DIR/<controller>.rrd "
        "for each, DIR/comparison.rrd (all overlaid) and DIR/metrics.json, and print the "
        "comparison beside the paper's numbers. Several scenarios are compared by the same "
        "processes, all their runs queued at once and each one's figures drawn by the first free "
        "workers once its own runs are back; each folder is written as it is alone, the "
        "summaries in order.",
    )
    add_scenario_options(p, several=True)
    p.add_argument(
        "-c",
        "--controller",
        action="append",
        metavar="NAME",
        help="a controller to compare (repeatable; default: "
        f"{', '.join(registry.PAPER_CONTROLLERS)}); a name or path/to/file.py:NAME",
    )
    p.add_argument(
        "-j",
        "--jobs",
        type=int,
        metavar="N",
        help="parallel processes (default: min(4, CPUs)); 1 runs them in this process",
    )
    p.add_argument(
        "--figures",
        action="store_true",
        help="also write DIR/figures/{paths_3d,error,thrusters}.png (the paper's Fig. 4-6)",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Run the ``compare`` command; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0 (a failure raises: ``main`` reports it with its status).
    """
    controllers = api.resolve_controllers(args.controller or registry.PAPER_CONTROLLERS)
    if args.jobs is not None and args.jobs < 1:
        raise api.UserError(f"--jobs: expected an integer >= 1, got {args.jobs}")
    names = list(args.scenario)
    scenarios = [api.load_scenario(name, overrides(args)) for name in names]
    if len(scenarios) == 1:
        outs = [args.out]
    else:  # each as it is alone: out/<scenario>, or DIR/<scenario> under --out DIR
        outs = [None if args.out is None else Path(args.out) / s.name for s in scenarios]
    done: list[str] = []
    try:
        for comparison in api.compare_many(
            scenarios, list(controllers.values()), outs, jobs=args.jobs, figures=args.figures,
            stream=None if args.quiet else sys.stderr,
        ):  # fmt: skip
            done.append(comparison.scenario.name)
            if not args.quiet:
                _print_summary(comparison)
    except (api.UserError, api.RunFailedError, KeyboardInterrupt):
        if done and len(done) < len(scenarios):  # the message that follows is the next one's
            print(f"{PROG}: {', '.join(done)}: written in full; "
                  f"{scenarios[len(done)].name}: stopped", file=sys.stderr)  # fmt: skip
        raise
    return 0


def _print_summary(done: Any) -> None:
    """One comparison's summary on stdout: its runs' wall times, the table, the files."""
    scenario = done.scenario
    wall = ", ".join(f"{n} {o.wall_time_s:.1f} s" for n, o in done.outcomes.items())
    print(
        f"{scenario.name}: {scenario.duration_s:g} s simulated per controller "
        f"(velocity feedback: {scenario.velocity_feedback}, seed {scenario.seed}; "
        f"wall time {wall})"
    )
    print(api.comparison_table({n: o.metrics for n, o in done.outcomes.items()}))
    print_written(done.written)
