"""``odin-sim sweep``: its options and its summary; the campaign is ``runs.sweep_campaign``.

::

    odin-sim sweep CAMPAIGN [--out DIR] [--workers N | --scheduler ADDRESS] [--resume]
                   [--record worst=N,best=N] [-q]

Without ``--scheduler`` a ``distributed.LocalCluster`` of N single-threaded worker processes
(default: one per CPU) is started on 127.0.0.1 and stopped at the end; with it, the tasks go
to that existing Dask cluster. SIGINT, SIGTERM and SIGHUP stop the campaign: the rows received
are kept in ``DIR/partial`` for ``--resume``, the cluster this command started is closed, and
the exit status is 128 + the signal's number. Exit status 0: every run ok; 1: a run was
unstable or raised (its row says why); 2: a user mistake (nothing written).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import odin_sim.runs as api
from odin_sim.runs import stopping
from odin_sim.runs.errors import PROG


def add_parser(commands: Any) -> None:
    """Register ``sweep`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``sweep``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "sweep",
        help="run a campaign (Monte Carlo, parameter sweep) on a Dask cluster",
        description="Run every run of a campaign file on a Dask cluster (a local one by "
        "default); write DIR/runs.parquet (one row per run), DIR/summary.json and "
        "DIR/figures/, and print the summary per controller and condition.",
    )
    p.add_argument(
        "campaign",
        metavar="CAMPAIGN",
        help="a shipped campaign name (runs/campaigns/) or a campaign .toml path",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<campaign>)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes, one thread each (default: one per CPU)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="send the runs to an existing Dask cluster, e.g. tcp://127.0.0.1:8786",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted campaign in DIR: run only the missing rows",
    )
    p.add_argument(
        "--record",
        metavar="worst=N,best=N",
        help="rerun the N worst and N best runs of each controller (by the window's "
        "max error) and write their recordings to DIR/recordings/",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress line and no summary")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Run the ``sweep`` command; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0; 1 when a run of the campaign failed (its row says why); 128 + the signal after a
        stop, with the ``--resume`` line printed.
    """
    try:
        done = api.sweep_campaign(
            args.campaign, args.out, workers=args.workers, scheduler=args.scheduler,
            resume=args.resume, record=args.record, stream=None if args.quiet else sys.stderr,
        )  # fmt: skip
    except stopping.ResumableStop as exc:
        kept = "" if exc.kept is None else f"{exc.kept} runs kept in {exc.out / 'partial'}; "
        print(
            f"{PROG}: interrupted ({stopping.signal_name(exc)}): {kept}continue with: {PROG} "
            f"sweep {args.campaign} --out {exc.out} --resume",
            file=sys.stderr,
        )
        return stopping.exit_status(exc)
    result = done.result
    if not args.quiet:
        print(
            f"{done.campaign.name}: {result.table.num_rows} runs ({result.executed} run now, "
            f"{result.reused} from the partial run), {result.failed} failed, "
            f"{done.wall_time_s:.1f} s wall"
        )
        print(api.sweep_summary_table(result.summary))
        for path in done.written:
            print(f"wrote {path}")
    return 1 if result.failed else 0
