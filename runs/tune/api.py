"""The library behind ``odin-sim tune``: a gain-tuning study on a Dask cluster, start to end.

:func:`tune_gains` checks everything first (the engine options, the trial budget, the tuning
file, the output folder and its study file), then holds the folder's writer lock, starts or
connects to the sweep's cluster (``runs.sweep.cluster``), compiles the kernels the workers
lack, runs the Optuna study in batches (``runs.tune.study.run_tuning``) and writes its result
files together (``runs.tune.outputs``). A stop signal keeps the trials told in
``out/study.sqlite3`` for ``resume``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from odin_sim.common.atomic import FolderBusyError, output_lock
from odin_sim.runs import stopping
from odin_sim.runs.config.tuning import Tuning, check_budget, load_tuning
from odin_sim.runs.errors import UserError
from odin_sim.runs.loop.kernel_needs import tuning_needs
from odin_sim.runs.outputs.out_folder import check_out_dir
from odin_sim.runs.sweep import cluster
from odin_sim.runs.tune.outputs import trial_rows, why_no_choice, write_outputs
from odin_sim.runs.tune.study import TuningResult, check_study_file, run_tuning


@dataclass(frozen=True)
class TuneOutcome:
    """What :func:`tune_gains` did.

    Attributes
    ----------
    tuning : Tuning
        The tuning run.
    out : pathlib.Path
        Its output folder.
    result : TuningResult
        The Optuna study, the trials run now and failed, and this session's wall time [s].
    written : list[pathlib.Path]
        The result files written (``trials.parquet``, ``pareto.csv``, ``best.toml``,
        ``figures/pareto.png``; ``study.sqlite3`` is the study's storage).
    unchosen : str or None
        Why no trial could be chosen for ``best.toml`` (then not written), else None.
    engine : dict
        The cluster that ran it.
    """

    tuning: Tuning
    out: Path
    result: TuningResult
    written: list[Path]
    unchosen: str | None
    engine: dict[str, object]


def tune_gains(
    tuning: Tuning | str | os.PathLike,
    out: str | os.PathLike | None = None,
    *,
    trials: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    stream: TextIO | None = None,
) -> TuneOutcome:
    """Tune the gains a tuning file names and write the study's results.

    What ``odin-sim tune`` does: Optuna trials in batches, each run on every seed on the Dask
    cluster of ``sweep``; writes ``study.sqlite3``, ``trials.parquet``, ``pareto.csv``,
    ``best.toml`` and ``figures/pareto.png`` into ``out``.

    Parameters
    ----------
    tuning : Tuning, str or path
        A loaded tuning, a shipped tuning's name or a tuning .toml file.
    out : str or path, optional
        Output folder (default ``out/tune-<tuning name>``).
    trials : int, optional
        The trial budget [-] (default: the file's).
    workers : int, optional
        Local worker processes (default: one per CPU); not with ``scheduler``.
    scheduler : str, optional
        The address of an existing Dask cluster, e.g. ``tcp://127.0.0.1:8786``.
    resume : bool
        Continue the study stored in ``out``.
    stream : text stream, optional
        Where the progress lines and the kernel-compilation notice go (None: quiet).

    Returns
    -------
    TuneOutcome

    Raises
    ------
    UserError, TuningError
        A user mistake (bad option or tuning file, unusable ``out``, a study file that does
        not match ``resume``, ``out`` held by another writer); nothing is written.
    runs.stopping.ResumableStop
        A stop signal or Ctrl-C after the checks: the trials told are kept in
        ``out/study.sqlite3`` for ``resume``; the cluster started here is closed.
    """
    cluster.check_engine_options(workers, scheduler)
    if trials is not None and trials < 1:
        raise UserError(f"--trials: expected an integer >= 1, got {trials}")
    if not isinstance(tuning, Tuning):
        tuning = load_tuning(tuning)
    if trials is not None:
        check_budget(lambda _f, reason: UserError(f"--trials: {reason}"), "--trials",
                     trials, len(tuning.seeds))  # fmt: skip
    folder = Path(out) if out is not None else Path("out") / f"tune-{tuning.name}"
    check_out_dir(folder)
    check_study_file(folder, resume)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        with output_lock(folder), cluster.dask_client(workers, scheduler) as (client, engine):
            cluster.warm_up_workers(client, tuning_needs(tuning), stream, "this tuning needs")
            result = run_tuning(tuning, folder, client, budget=trials, resume=resume, stream=stream)
            with stopping.deferred():  # the result files move into place together
                written = write_outputs(
                    tuning, result.study, folder, result.study.user_attrs.get("reference")
                )
            unchosen = why_no_choice(tuning, trial_rows(tuning, result.study))
    except FolderBusyError as exc:
        raise UserError(str(exc)) from None
    except KeyboardInterrupt as exc:
        raise stopping.resumable(exc, folder) from exc
    return TuneOutcome(tuning, folder, result, written, unchosen, engine)
