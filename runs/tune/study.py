"""The tuning engine: Optuna asks trials in batches, the campaign engine's Dask client runs them.

:func:`run_tuning` opens (or, with ``resume``, reloads) the Optuna study stored in
``DIR/study.sqlite3`` (``optuna.storages.RDBStorage``, SQLite), then repeats until the trial
budget is spent: ask ``tuning.batch`` trials (each gain from its float distribution, log or
linear), send one run per trial and seed to the cluster with the sweep's own
:func:`odin_sim.runs.sweep.engine.submit_task` / :func:`~odin_sim.runs.sweep.engine.take_row`
(so each run is
:func:`odin_sim.runs.sweep.task.run_task`, one row of metrics), wait for the whole batch, then
tell the trials back in trial-number order. The batch is fixed and told in order, and each
batch's sampler is seeded from (the tuning's seed, the trials asked before it), so the same
tuning file and seed give the same trials whatever the number of workers, in one session or
resumed.

Scores: each objective's metric is aggregated over the seeds, ``mean`` or ``worst`` (the
largest of a minimized metric, the smallest of a maximized one, the largest violation of a
constraint). Constraints go to Optuna through ``Trial.set_constraint`` (value <= 0:
feasible), which both samplers read. A trial one of whose runs is unstable or raises, or whose
metric is null, is told ``FAIL`` with its message in the user attribute ``message``; it counts
against the budget and the study goes on.

Resume: the trials told are kept; trials asked but not told when the last session stopped
(state ``RUNNING``) are run again with their stored gains, and the loop continues. Nothing
else is repeated.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from odin_sim.runs.config.campaign import Task
from odin_sim.runs.config.tuning import Tuning
from odin_sim.runs.errors import UserError

STUDY_FILE = "study.sqlite3"
KEPT_METRICS = (
    "max_error_m", "max_excess_m", "force_rms_N", "force_norm_N", "moment_norm_Nm",
    "inside_region_fraction", "chattering", "thruster_effort",
)  # fmt: skip
"""Metrics kept per seed in every trial (besides the objectives' and constraints')."""


@dataclass(frozen=True)
class TuningResult:
    """A finished (or resumed and finished) tuning.

    Attributes
    ----------
    study : Any
        The ``optuna.Study``.
    executed : int
        Trials run in this session [-].
    failed : int
        Failed trials, whole study [-].
    wall_time_s : float
        This session's wall time [s].
    """

    study: Any
    executed: int
    failed: int
    wall_time_s: float


def storage_url(out: Path) -> str:
    """The study's SQLite URL in ``out``.

    Parameters
    ----------
    out : Path
        The output folder.

    Returns
    -------
    str
        ``sqlite:///<out>/study.sqlite3`` (absolute).
    """
    return f"sqlite:///{(out / STUDY_FILE).resolve()}"


def check_study_file(out: Path, resume: bool) -> None:
    """UserError if ``--resume`` does not match the folder (before a cluster starts).

    Parameters
    ----------
    out : Path
        The output folder.
    resume : bool
        ``--resume``: the study file must exist (else it must not).
    """
    path = out / STUDY_FILE
    if resume and not path.is_file():
        raise UserError(f"--resume: no study to continue ({path} does not exist)")
    if not resume and path.exists():
        raise UserError(
            f"--out {out}: {path} holds a study; continue it with --resume or choose another --out"
        )


def _sampler(tuning: Tuning, asked: int = 0) -> Any:
    """The sampler of the batch that starts after ``asked`` trials: seeded from (the tuning's
    seed, ``asked``), so that a resumed session neither replays the first session's random
    draws (repeated gains) nor differs from an uninterrupted one."""
    import optuna

    seed = int(np.random.SeedSequence([tuning.seed, asked]).generate_state(1)[0])
    if tuning.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(population_size=tuning.batch, seed=seed)
    return optuna.samplers.TPESampler(seed=seed, multivariate=True)


def open_study(tuning: Tuning, out: Path, resume: bool) -> Any:
    """Create the study (``resume`` False) or reload it and check it is this tuning's.

    Parameters
    ----------
    tuning : Tuning
        The tuning (its name, objectives, sampler, SHA-256).
    out : Path
        The output folder of ``study.sqlite3``.
    resume : bool
        Reload the stored study.

    Returns
    -------
    optuna.Study
        The study.

    Raises
    ------
    UserError
        A resumed study made from another version of the tuning file.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(storage_url(out))
    if resume:
        study = optuna.load_study(study_name=tuning.name, storage=storage, sampler=_sampler(tuning))
        stored = study.user_attrs.get("tuning_sha256")
        if stored != tuning.sha256:
            raise UserError(
                f"--resume: {out / STUDY_FILE} was made by another version of {tuning.source} "
                "(its sha256 differs); rerun without --resume into another --out"
            )
        return study
    study = optuna.create_study(
        study_name=tuning.name,
        storage=storage,
        sampler=_sampler(tuning),
        directions=list(tuning.objectives.values()),
    )
    study.set_user_attr("tuning_sha256", tuning.sha256)
    study.set_user_attr("tuning_file", str(tuning.source))
    return study


def distributions(tuning: Tuning) -> dict[str, Any]:
    """The search space of the tuning's gains.

    Parameters
    ----------
    tuning : Tuning
        The tuning.

    Returns
    -------
    dict[str, Any]
        Gain name to ``optuna.distributions.FloatDistribution(low, high, log)``.
    """
    from optuna.distributions import FloatDistribution

    return {g.name: FloatDistribution(g.low, g.high, log=g.log) for g in tuning.gains}


def trial_tasks(tuning: Tuning, number: int, params: Mapping[str, float] | None) -> list[Task]:
    """One campaign task per seed of trial ``number``; ``params`` None: the default gains
    (the controller's, or its scenario table's: Table 2), as trial -1, the reference.

    Parameters
    ----------
    tuning : Tuning
        The tuning.
    number : int
        The trial's number (-1: the reference).
    params : Mapping[str, float] or None
        The trial's gains, by name, in their units.

    Returns
    -------
    list[Task]
        One task per seed, in the tuning's seed order.
    """
    base = [*tuning.base_overrides(), *(tuning.gain_overrides(params) if params else [])]
    return [
        Task(
            index=number * len(tuning.seeds) + j,
            key=f"trial={number}|seed={s}" if params is not None else f"reference|seed={s}",
            scenario=tuning.scenario,
            controller=tuning.controller,
            overrides=(*base, f"seed={s}"),
            columns={"trial": number, "seed": s},
        )
        for j, s in enumerate(tuning.seeds)
    ]


def _metric(row: Mapping[str, object], name: str) -> float | None:
    value = row.get(f"metrics.{name}")
    if value is None or isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(float(value)) else None


def aggregate(values: Sequence[float], how: str, larger_is_worse: bool) -> float:
    """Mean, or the worst value over the seeds.

    Parameters
    ----------
    values : Sequence[float]
        One value per seed, in the metric's unit.
    how : str
        ``"mean"`` or ``"worst"``.
    larger_is_worse : bool
        Which end is the worst.

    Returns
    -------
    float
        The aggregate, in the metric's unit.
    """
    if how == "mean":
        return float(sum(values) / len(values))
    return float(max(values) if larger_is_worse else min(values))


def score(tuning: Tuning, rows: Sequence[Mapping[str, object]]) -> dict[str, Any]:
    """A trial's outcome from its per-seed rows: state, message, per-seed metrics, scores.

    Parameters
    ----------
    tuning : Tuning
        The tuning (objectives, constraints, aggregate).
    rows : Sequence[Mapping[str, object]]
        The trial's rows, one per seed.

    Returns
    -------
    dict[str, Any]
        ``failed``, ``message``, ``per_seed`` metrics and, unless failed, ``values`` (the
        aggregated objectives) and ``constraints`` (aggregated violations, <= 0 when met).
    """
    names = dict.fromkeys(
        [*tuning.objectives, *(b.metric for b in tuning.constraints), *KEPT_METRICS]
    )
    per_seed = {str(r["seed"]): {n: _metric(r, n) for n in names} for r in rows}
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        r = bad[0]
        return {
            "failed": True,
            "message": f"seed {r['seed']}: {r['status']}: {r['message']}",
            "per_seed": per_seed,
        }
    for n in [*tuning.objectives, *(b.metric for b in tuning.constraints)]:
        missing = [s for s, m in per_seed.items() if m[n] is None]
        if missing:
            return {
                "failed": True,
                "message": f"seed {missing[0]}: {n} is null",
                "per_seed": per_seed,
            }
    values = [
        aggregate([m[n] for m in per_seed.values()], tuning.aggregate, d == "minimize")
        for n, d in tuning.objectives.items()
    ]
    constraints = {
        b.metric: aggregate(
            [b.violation(m[b.metric]) for m in per_seed.values()], tuning.aggregate, True
        )
        for b in tuning.constraints
    }
    return {
        "failed": False,
        "message": "",
        "per_seed": per_seed,
        "values": values,
        "constraints": constraints,
    }


def _tell(study: Any, trial: Any, outcome: Mapping[str, Any], wall_s: float) -> None:
    from optuna.trial import TrialState

    trial.set_user_attr("per_seed", outcome["per_seed"])
    trial.set_user_attr("message", outcome["message"])
    trial.set_user_attr("wall_time_s", wall_s)
    if outcome["failed"]:
        study.tell(trial, state=TrialState.FAIL)
        return
    for name, value in outcome["constraints"].items():
        trial.set_constraint(name, value)
    study.tell(trial, outcome["values"])


def _pending(study: Any) -> list[Any]:
    """Trials asked but never told (an interrupted session), as live Trial objects."""
    import optuna
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    return [optuna.trial.Trial(study, t._trial_id) for t in sorted(stale, key=lambda t: t.number)]


def _finished(study: Any) -> int:
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.FAIL)))


def evaluate_batch(
    client: Any, tuning: Tuning, trials: Sequence[tuple[int, Mapping[str, float] | None]]
) -> dict[int, list[dict]]:
    """Run every seed of every (trial number, gains) on the cluster; rows per trial number.

    Parameters
    ----------
    client : Any
        A ``distributed.Client``.
    tuning : Tuning
        The tuning.
    trials : Sequence[tuple[int, Mapping[str, float] or None]]
        (trial number, gains) pairs; None gains: the reference.

    Returns
    -------
    dict[int, list[dict]]
        Each trial's rows, in the tuning's seed order.
    """
    from distributed import as_completed

    from odin_sim.runs.sweep.engine import session_token, submit_task, take_row, task_key

    pending: dict[Any, Task] = {}
    session = session_token()
    for number, params in trials:
        for task in trial_tasks(tuning, number, params):
            key = task_key("tune", tuning.sha256, session, task.index)
            pending[submit_task(client, task, key)] = task
    rows: dict[int, list[dict]] = {number: [] for number, _ in trials}
    try:
        for future in as_completed(list(pending)):
            task = pending.pop(future)
            rows[int(task.columns["trial"])].append(take_row(future, task))
    finally:
        for future in pending:
            future.cancel()
    for trial_rows in rows.values():
        trial_rows.sort(key=lambda r: tuning.seeds.index(int(r["seed"])))
    return rows


def run_tuning(
    tuning: Tuning,
    out: Path,
    client: Any,
    *,
    budget: int | None = None,
    resume: bool = False,
    stream: TextIO | None = None,
    on_batch: Callable[[int], None] | None = None,
) -> TuningResult:
    """Run (or continue) the study until ``budget`` trials (default: the file's) are told.

    Parameters
    ----------
    tuning : a validated tuning (``runs.config.tuning.load_tuning``)
    out : output folder (exists); the study is ``out/study.sqlite3``
    client : a connected ``distributed.Client``
    budget : trials in the whole study, failed ones included [-]
    resume : reload the stored study instead of creating it
    stream : where one line per batch goes (None: nowhere)
    on_batch : called with the number of trials told so far after each batch (tests)

    Returns
    -------
    TuningResult
        The study and this session's counts.
    """
    from optuna.trial import TrialState

    start = time.perf_counter()
    budget = tuning.trials if budget is None else budget
    study = open_study(tuning, out, resume)
    if "reference" not in study.user_attrs:  # the default gains, once per study
        outcome = score(tuning, evaluate_batch(client, tuning, [(-1, None)])[-1])
        study.set_user_attr("reference", outcome)
    executed = 0
    while True:
        batch = _pending(study)
        if not batch:
            n = min(tuning.batch, budget - _finished(study))
            if n <= 0:
                break
            space = distributions(tuning)
            study.sampler = _sampler(tuning, len(study.trials))
            batch = [study.ask(space) for _ in range(n)]
        t0 = time.perf_counter()
        rows = evaluate_batch(client, tuning, [(t.number, t.params) for t in batch])
        wall = time.perf_counter() - t0
        for trial in batch:  # in trial-number order: the sampler's state does not depend on timing
            _tell(study, trial, score(tuning, rows[trial.number]), wall / len(batch))
        executed += len(batch)
        done = _finished(study)
        if stream is not None:
            failed = len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,)))
            print(f"{tuning.name}: {done}/{budget} trials, {failed} failed, "
                  f"{time.perf_counter() - start:.1f} s", file=stream, flush=True)  # fmt: skip
        if on_batch is not None:
            on_batch(done)
    failed = len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,)))
    return TuningResult(study, executed, failed, time.perf_counter() - start)
