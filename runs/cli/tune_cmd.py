"""``odin-sim tune``: its options, the study's folder, signals and the summary.

::

    odin-sim tune TUNING [--out DIR] [--trials N] [--workers N | --scheduler ADDRESS]
                  [--resume] [-q]

The Dask client is the sweep's (``runs.cli.sweep_cmd.dask_client``: a LocalCluster on 127.0.0.1,
or ``--scheduler``), the runs are the sweep's tasks. SIGINT, SIGTERM and SIGHUP (through
``runs.stopping``, as ``main`` installs it) stop the tuning: the trials told are in
``DIR/study.sqlite3``, the cluster this command started is closed, and ``--resume`` continues;
the exit status is 128 + the signal's number. Exit status 0: done (failed trials are part of a
study, see ``trials.parquet``); 2: a user mistake (nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from odin_sim.runs import stopping
from odin_sim.runs.errors import PROG, UserError


def add_parser(commands: Any) -> None:
    """Register ``tune`` on the CLI's sub-command parsers."""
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
    """Run the ``tune`` command; returns the exit status."""
    from odin_sim.common.atomic import FolderBusyError, output_lock
    from odin_sim.runs.cli import _check_out_dir
    from odin_sim.runs.cli.sweep_cmd import check_engine_options, dask_client, warm_up_workers
    from odin_sim.runs.config.tuning import check_budget, load_tuning
    from odin_sim.runs.loop.kernel_needs import tuning_needs
    from odin_sim.runs.tune.outputs import trial_rows, why_no_choice, write_outputs
    from odin_sim.runs.tune.study import check_study_file, run_tuning

    check_engine_options(args.workers, args.scheduler)
    if args.trials is not None and args.trials < 1:
        raise UserError(f"--trials: expected an integer >= 1, got {args.trials}")
    tuning = load_tuning(args.tuning)
    if args.trials is not None:
        check_budget(lambda _f, reason: UserError(f"--trials: {reason}"), "--trials",
                     args.trials, len(tuning.seeds))  # fmt: skip
    out = Path(args.out) if args.out is not None else Path("out") / f"tune-{tuning.name}"
    _check_out_dir(out)
    check_study_file(out, args.resume)
    out.mkdir(parents=True, exist_ok=True)
    try:
        with output_lock(out), dask_client(args.workers, args.scheduler) as (client, engine):
            stream = None if args.quiet else sys.stderr
            warm_up_workers(client, tuning_needs(tuning), stream, "this tuning needs")
            result = run_tuning(
                tuning,
                out,
                client,
                budget=args.trials,
                resume=args.resume,
                stream=stream,
            )
            with stopping.deferred():  # the result files move into place together
                written = write_outputs(
                    tuning, result.study, out, result.study.user_attrs.get("reference")
                )
            unchosen = why_no_choice(tuning, trial_rows(tuning, result.study))
    except FolderBusyError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt as exc:
        print(
            f"{PROG}: interrupted ({stopping.signal_name(exc)}): the trials told are kept in "
            f"{out / 'study.sqlite3'}; continue with: {PROG} tune {args.tuning} --out {out} "
            "--resume",
            file=sys.stderr,
        )
        return stopping.exit_status(exc)
    if unchosen is not None:  # a result, not progress: said even with -q
        print(f"{PROG}: {tuning.name}: {unchosen}; best.toml not written (pareto.csv has no "
              "row, see trials.parquet)", file=sys.stderr)  # fmt: skip
    if not args.quiet:
        n = len(result.study.trials)
        print(f"{tuning.name}: {n} trials ({result.executed} run now), {result.failed} failed, "
              f"{result.wall_time_s:.1f} s wall ({engine.get('engine')})")  # fmt: skip
        for path in written:
            print(f"wrote {path}")
    return 0
