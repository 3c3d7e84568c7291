"""``odin-sim tune``: its options and its summary; the study is ``runs.tune_gains``.

::

    odin-sim tune TUNING [--out DIR] [--trials N] [--workers N | --scheduler ADDRESS]
                  [--resume] [-q]

The Dask client is the sweep's (``runs.sweep.cluster.dask_client``: a LocalCluster on 127.0.0.1,
or ``--scheduler``), the runs are the sweep's tasks. SIGINT, SIGTERM and SIGHUP (through
``runs.stopping``, as ``main`` installs it) stop the tuning: the trials told are in
``DIR/study.sqlite3``, the cluster this command started is closed, and ``--resume`` continues;
the exit status is 128 + the signal's number. Exit status 0: done (failed trials are part of a
study, see ``trials.parquet``); 2: a user mistake (nothing written).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import odin_sim.runs as api
from odin_sim.runs import stopping
from odin_sim.runs.errors import PROG


def add_parser(commands: Any) -> None:
    """Register ``tune`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``tune``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "tune",
        help="tune a controller's gains (multi-objective Optuna study) on a Dask cluster",
        description="Tune the gains a tuning file names: Optuna trials in batches, each run "
        "on every seed on the Dask cluster of 'sweep'; write DIR/study.sqlite3, "
        "DIR/trials.parquet, DIR/pareto.csv, DIR/best.toml and DIR/figures/pareto.png.",
    )
    p.add_argument(
        "tuning", metavar="TUNING", help="a shipped tuning (runs/tuning/) or a .toml path"
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/tune-<tuning>)")
    p.add_argument("--trials", type=int, metavar="N", help="trial budget (default: the file's)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: one per CPU)"
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask cluster, e.g. tcp://127.0.0.1:8786"
    )
    p.add_argument("--resume", action="store_true", help="continue the study stored in DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines and no summary")
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Run the ``tune`` command; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        0; 128 + the signal after a stop, with the ``--resume`` line printed.
    """
    try:
        done = api.tune_gains(
            args.tuning, args.out, trials=args.trials, workers=args.workers,
            scheduler=args.scheduler, resume=args.resume,
            stream=None if args.quiet else sys.stderr,
        )  # fmt: skip
    except stopping.ResumableStop as exc:
        print(
            f"{PROG}: interrupted ({stopping.signal_name(exc)}): the trials told are kept in "
            f"{exc.out / 'study.sqlite3'}; continue with: {PROG} tune {args.tuning} --out "
            f"{exc.out} --resume",
            file=sys.stderr,
        )
        return stopping.exit_status(exc)
    tuning, result = done.tuning, done.result
    if done.unchosen is not None:  # a result, not progress: said even with -q
        print(f"{PROG}: {tuning.name}: {done.unchosen}; best.toml not written (pareto.csv has "
              "no row, see trials.parquet)", file=sys.stderr)  # fmt: skip
    if not args.quiet:
        n = len(result.study.trials)
        print(f"{tuning.name}: {n} trials ({result.executed} run now), {result.failed} failed, "
              f"{result.wall_time_s:.1f} s wall ({done.engine.get('engine')})")  # fmt: skip
        for path in done.written:
            print(f"wrote {path}")
    return 0
