"""The library behind ``odin-sim run`` and ``odin-sim compare``: runs on a scenario, recorded.

:func:`compare` runs several controllers on one scenario (in parallel spawn processes,
``runs.run_pool``) and writes ``<controller>.rrd`` for each, ``comparison.rrd`` (all
overlaid), ``metrics.json`` and optionally the paper's figures; :func:`record_run` runs one
controller and writes ``<controller>.rrd`` and ``metrics.json``. Both validate everything
before a run starts and move the outputs into place only when every run succeeded.

Results are staged in a hidden folder inside the output folder and moved into place
(``os.replace``) at the end, under the folder's writer lock (common.atomic: a second writer is
refused with a UserError). A run too long to be run (recordings beyond the free disk) is
refused before it starts.

Each worker runs one simulation at a time in bounded memory
(``runs.loop.closed_loop.run_streaming``): the metrics are computed as the run goes, and the
rows at the record rate are written as it goes to a spool file in the staging folder
(``runs.outputs.record_spool``). The workers hand back the metrics, the spool's handle and a
bounded overview; this process writes the recordings from the spools, chunk by chunk (each
run's own as soon as it is back, while the others run; ``comparison.rrd`` at the end), while
the workers draw the figures from the overviews. The runs are handed to the pool the longest
first (:data:`RUNS_BY_COST`). No step holds a whole run. When numba's
cache lacks a kernel the runs need, one line on the progress stream says so, with the
expected time and the cache folder (``runs.loop.kernel_needs``), and the pool compiles each
missing kernel once before the runs.

The Rerun SDK and matplotlib are imported only where recordings and figures are written
(never in a worker that only runs: memory per run).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import math
import os
import shutil
import traceback
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from odin_sim.common import atomic
from odin_sim.control import registry
from odin_sim.control.interface import ControllerError, ControllerRaisedError
from odin_sim.runs import stopping
from odin_sim.runs.config.scenario import SCENARIO_DIR, Scenario, ScenarioError, load_scenario
from odin_sim.runs.errors import RunFailedError, SimulationUnstableError, UserError
from odin_sim.runs.loop import closed_loop, kernel_needs
from odin_sim.runs.outputs.figures import FIGURE_NAMES, write_comparison_figure
from odin_sim.runs.outputs.json_files import write_json
from odin_sim.runs.outputs.out_folder import check_out_dir
from odin_sim.runs.outputs.record_spool import SPOOL_BYTES_PER_ROW, RecordSpool
from odin_sim.runs.outputs.survey_figures import SURVEY_FIGURE_NAME, write_survey_figures
from odin_sim.runs.progress import Progress
from odin_sim.runs.run_pool import RunPool, prepare_figures, report
from odin_sim.runs.version import package_version

# --------------------------------------------------------------------------- checks


def resolve_controllers(specs: Sequence[str]) -> dict[str, str]:
    """Controller name -> spec (installed name or ``path/file.py:NAME``), each one loaded.

    Loading registers a file plug-in under its name in this process, so that a scenario's
    ``[controllers.<name>]`` table is known when the scenario is read next.

    Parameters
    ----------
    specs : Sequence[str]
        Controller specs, as ``--controller`` takes them.

    Returns
    -------
    dict[str, str]
        Each controller's registered name and its spec, in order.

    Raises
    ------
    UserError
        A spec that does not load, or a controller given twice.
    """
    found: dict[str, str] = {}
    for spec in specs:
        try:
            name = registry.load_controller(spec).name
        except ControllerError as exc:
            raise UserError(str(exc)) from None
        if name in found:
            raise UserError(f"--controller: {name!r} given twice ({found[name]!r}, {spec!r})")
        found[name] = spec
    return found


RECORDING_BYTES_PER_SAMPLE = 450
"""Size of one recorded sample of one run in a .rrd file [bytes] (measured: 435 per run and
sample at 50 Hz, in a run's own file and again in comparison.rrd), rounded up."""
RECORDING_BYTES_FIXED = 1_500_000
"""Size of a recording without samples (hull and pod meshes, blueprint, info, the static
paths of up to 20 000 points) [bytes]."""


def check_output_size(scenario: Scenario, runs: int, comparison: bool, out: Path) -> None:
    """Fail now if the recordings, and the spools they are written from (in the staging
    folder until the end), would not fit on ``out``'s file system (free space).

    Parameters
    ----------
    scenario : Scenario
        Its ``duration_s`` [s] and ``record_rate_hz`` [Hz] give the samples per run.
    runs : int
        Runs to record.
    comparison : bool
        Whether ``comparison.rrd`` is written too (every sample again).
    out : Path
        The output folder (or the nearest existing parent) whose free space is read.

    Raises
    ------
    UserError
        When the estimate (``RECORDING_BYTES_*``, ``SPOOL_BYTES_PER_ROW`` [bytes]) exceeds
        the free space.
    """
    samples = math.floor(scenario.duration_s * scenario.record_rate_hz) + 1
    files = runs + (1 if comparison else 0)
    per_sample = (2 if comparison else 1) * RECORDING_BYTES_PER_SAMPLE + SPOOL_BYTES_PER_ROW
    size = files * RECORDING_BYTES_FIXED + runs * samples * per_sample
    existing = out
    while not existing.exists():
        existing = existing.parent
    free = shutil.disk_usage(existing).free
    if size > free:
        raise UserError(
            f"{scenario.source}: duration_s: the recordings would take about {size / 1e9:.3g} GB "
            f"({per_sample} bytes per sample and run at record_rate_hz = "
            f"{scenario.record_rate_hz:g} Hz, with their spools), more than the "
            f"{free / 1e9:.3g} GB free on {existing}"
        )


# --------------------------------------------------------------------------- one run


def _run_closed_loop(
    scenario: Scenario, controller: str, progress: Callable[[float], None], sinks: Sequence[Any]
):
    """``runs.loop.closed_loop.run_streaming`` (a seam for tests)."""
    return closed_loop.run_streaming(scenario, controller, sinks, progress=progress)


@dataclasses.dataclass(frozen=True)
class RunOutcome:
    """What one run hands back to the parent process.

    Attributes
    ----------
    controller : str
        The controller's name.
    metrics : dict
        The run's metrics (``runs.metrics.stream``), JSON-ready.
    recorded : Any
        ``runs.outputs.record_spool.RecordedRun``: the spool file and the overview.
    thruster_positions : numpy.ndarray
        (8, 3) thruster positions [m] in B.
    thruster_directions : numpy.ndarray
        (8, 3) unit thrust directions [-] in B.
    gains : dict
        The numeric gains, by name, in their units.
    wall_time_s : float
        The run's wall time [s].
    """

    controller: str
    metrics: dict
    recorded: Any
    thruster_positions: np.ndarray
    thruster_directions: np.ndarray
    gains: dict
    wall_time_s: float


def _numeric_gains(gains: object) -> dict:
    values = dataclasses.asdict(gains) if dataclasses.is_dataclass(gains) else dict(gains)
    numeric = {}
    for key, value in values.items():
        with contextlib.suppress(TypeError, ValueError):
            np.asarray(value, dtype=np.float64)
            numeric[key] = value
    return numeric


def execute_run(
    scenario: Scenario,
    controller: str,
    spool: Path,
    progress: Callable[[float], None] | None = None,
) -> RunOutcome:
    """Run one controller in bounded memory: its metrics as it goes, its recorded rows into
    the spool file ``spool`` (removed if the run fails; else the caller's to remove).

    The recordings are written by the parent process from the spool, so that a worker never
    loads the Rerun SDK (memory per run).

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    controller : str
        A controller spec.
    spool : Path
        The spool file to write (created).
    progress : Callable[[float], None] or None
        Called with the fraction done [-] as the run goes.

    Returns
    -------
    RunOutcome
        The run's metrics, spool and vehicle geometry.
    """
    sink = RecordSpool(spool, closed_loop.time_grid(scenario), scenario.record_rate_hz)
    try:
        result = _run_closed_loop(scenario, controller, progress or (lambda _f: None), [sink])
        recorded = sink.close()
    except BaseException:
        sink.discard()
        raise
    return RunOutcome(
        result.controller,
        result.metrics,
        recorded,
        np.asarray(result.vehicle.thruster_positions, dtype=float),
        np.asarray(result.vehicle.thruster_directions, dtype=float),
        _numeric_gains(result.gains),
        float(result.wall_time_s),
    )


def recording_info(scenario: Scenario, outcome: RunOutcome) -> Any:
    """The ``RecordingInfo`` of one run.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario.
    outcome : RunOutcome
        The run's outcome.

    Returns
    -------
    runs.outputs.recording.RecordingInfo
        What the recording shows of the run: names, gains, seed, version, thruster
        geometry [m], region shape and size [m], record rate [Hz].
    """
    from odin_sim.runs.outputs.recording import RecordingInfo

    is_region = outcome.recorded.region is not None
    return RecordingInfo(
        scenario=scenario.name,
        controller=outcome.controller,
        gains=outcome.gains,
        seed=scenario.seed,
        version=package_version(),
        thruster_positions_body=outcome.thruster_positions,
        thruster_directions_body=outcome.thruster_directions,
        region_shape=scenario.region_shape if is_region else "none",
        region_size_m=scenario.region_size_m if is_region else math.nan,
        recording_rate_hz=scenario.record_rate_hz,
    )


def _pool_task(scenario: Scenario, spec: str, name: str, spool: Path) -> RunOutcome:
    """``execute_run`` in a worker process, reporting progress under ``name`` through the queue."""
    return execute_run(scenario, spec, spool, lambda fraction: report(name, fraction))


def _kernels_to_compile(
    scenario: Scenario, specs: Sequence[str], processes: int, stream: Any
) -> list[Any]:
    """The kernels the runs of ``specs`` on ``scenario`` need and numba's cache does not hold
    (``runs.loop.kernel_needs``); if any, one line on ``stream`` (None: quiet) says so."""
    needs = set().union(*(kernel_needs.run_needs(scenario, spec) for spec in specs))
    missing = kernel_needs.missing(needs)
    if missing and stream is not None:
        what = "this run needs" if len(specs) == 1 else "these runs need"
        print(kernel_needs.notice(missing, processes, what), file=stream, flush=True)
    return missing


RUNS_BY_COST = ("region_stsmc", "fuzzy_smc", "smc", "stsmc")
"""The paper's controllers, the longest run first (1.41, 1.31, 1.26 and 1.19 s of a 270 s paper
run on this project's machine, 2026-12-18): the pool is handed the runs in this order, so that
its two workers finish at about the same time (longest processing time first). A controller
not listed (a plug-in, perhaps in plain Python) goes first."""


def _cost_rank(name: str) -> int:
    """Where the run of controller ``name`` goes in the pool's queue (:data:`RUNS_BY_COST`)."""
    return RUNS_BY_COST.index(name) if name in RUNS_BY_COST else -1


def _run_all(
    scenario: Scenario,
    controllers: Mapping[str, str],
    pool: RunPool | None,
    bar: Progress,
    spools: Path,
    figures: bool = False,
    on_done: Callable[[str, RunOutcome], None] | None = None,
) -> dict[str, RunOutcome]:
    """Every controller's run (name -> spec): in this process if ``pool`` is None, else in the
    pool's spawn processes (each worker loads the controller from its spec), after the kernels
    numba's cache lacks are compiled there (``RunPool.warm_up``). Run i spools its recorded
    rows into ``spools/run-<i>.f64``."""
    outcomes: dict[str, RunOutcome] = {}
    spool = {name: spools / f"run-{i}.f64" for i, name in enumerate(controllers)}
    processes = 1 if pool is None else pool.workers
    cold = _kernels_to_compile(scenario, list(controllers.values()), processes, bar.stream)
    bar.update(next(iter(controllers)), 0.0)  # show the bar while the workers start
    if pool is None:
        for name, spec in controllers.items():
            try:
                outcomes[name] = execute_run(
                    scenario, spec, spool[name], lambda f, n=name: bar.update(n, f)
                )
            except (KeyboardInterrupt, ScenarioError):
                raise
            except ControllerError as exc:  # a malformed plug-in: the user's to fix
                raise UserError(str(exc)) from None
            except (SimulationUnstableError, ControllerRaisedError) as exc:  # one line each
                raise RunFailedError(name, str(exc), has_traceback=False) from None
            except Exception:
                raise RunFailedError(name, traceback.format_exc()) from None
        return outcomes

    pool.drain(lambda _name, _fraction: None)  # an earlier comparison's last reports, if any
    if cold:
        pool.warm_up(cold)
    futures = {
        pool.submit(_pool_task, scenario, controllers[n], n, spool[n]): n
        for n in sorted(controllers, key=_cost_rank)
    }
    if figures:  # a worker with no run left imports matplotlib while the others finish
        for _ in range(pool.workers):
            pool.submit(prepare_figures)
    import odin_sim.runs.outputs.recording  # noqa: F401  (rerun: imported while the workers run)

    pending = set(futures)
    while pending:
        done, pending = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
        pool.drain(bar.update)
        for future in done:
            name = futures[future]
            error = future.exception()
            if isinstance(error, ControllerError):
                raise UserError(str(error))
            if isinstance(error, SimulationUnstableError | ControllerRaisedError):
                raise RunFailedError(name, str(error), has_traceback=False)
            if error is not None:
                detail = "".join(
                    traceback.format_exception(type(error), error, error.__traceback__)
                )
                raise RunFailedError(name, detail)
            outcomes[name] = future.result()
            bar.update(name, 1.0)
            if on_done is not None:
                on_done(name, outcomes[name])
    pool.drain(bar.update)
    return {name: outcomes[name] for name in controllers}


# --------------------------------------------------------------------------- outputs


def _scenario_file(source: Path) -> str:
    """A shipped scenario as ``runs/scenarios/<name>.toml``; a user's file as given."""
    resolved = Path(source).resolve()
    if resolved.parent == SCENARIO_DIR.resolve():
        return f"runs/scenarios/{resolved.name}"
    return str(source)


def _meta(scenario: Scenario, outcomes: Mapping[str, RunOutcome]) -> dict:
    return {
        "scenario_file": _scenario_file(scenario.source),
        "description": scenario.description,
        "overrides": list(scenario.overrides),
        "velocity_feedback": scenario.velocity_feedback,
        "seed": scenario.seed,
        "version": package_version(),
        "duration_s": scenario.duration_s,
        "control_rate_hz": scenario.control_rate_hz,
        "timestep_s": scenario.timestep_s,
        "perturbation_window_s": list(scenario.perturbation_window_s),
        "controllers": {
            name: {"gains": o.gains, "wall_time_s": o.wall_time_s} for name, o in outcomes.items()
        },
        "scenario_config": scenario.config,
    }


def _execute_and_write(
    scenario: Scenario,
    controllers: Mapping[str, str],
    out: Path,
    jobs: int,
    stream: TextIO | None,
    comparison: bool,
    figures: bool = False,
    pool: RunPool | None = None,
) -> tuple[dict[str, RunOutcome], list[Path]]:
    """Run, then move every output into ``out`` only when all runs succeeded (in ``pool``, kept
    by the caller across several comparisons, if given; else in a pool of ``jobs`` of its own).

    One writer per folder: ``out``'s lock is held from before the runs until the results are in
    place (a second writer gets a one-line error, status 2). Staging folders that earlier runs
    left behind are removed when their owner is provably gone (common.atomic).
    """
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with atomic.output_lock(out):
            return _write_staged(
                scenario, controllers, out, created, jobs, stream, comparison, figures, pool
            )
    except atomic.FolderBusyError as exc:  # not removed even if created here: the holder's
        raise UserError(f"--out {exc}; wait for it or choose another --out") from None


def _write_staged(
    scenario: Scenario,
    controllers: Mapping[str, str],
    out: Path,
    created: bool,
    jobs: int,
    stream: TextIO | None,
    comparison: bool,
    figures: bool,
    shared: RunPool | None,
) -> tuple[dict[str, RunOutcome], list[Path]]:
    """The runs and their outputs, staged in ``out`` and committed (``out``'s lock held); in
    the ``shared`` pool if given."""
    atomic.clean_abandoned_staging(out)
    staging = atomic.make_staging(out)
    spools = staging / ".spools"  # scratch: never listed for the commit, removed with staging
    spools.mkdir()
    bar = Progress(list(controllers), stream, scenario.duration_s)
    try:
        own = RunPool(jobs, figures) if shared is None and jobs > 1 else None
        with own or contextlib.nullcontext(shared) as pool:
            try:
                early = _RecordedEarly(scenario, staging) if pool is not None else None
                outcomes = _run_all(scenario, controllers, pool, bar, spools, figures, early)
            finally:
                bar.close()
            drawn = _start_figures(pool, scenario, outcomes, staging) if figures else {}
            done = early.names if early is not None else set()
            names = _write_outputs(scenario, outcomes, staging, comparison, figures, drawn, done)
        write_json(
            staging / "metrics.json",
            {
                "scenario": scenario.name,
                "meta": _meta(scenario, outcomes),
                "runs": {name: o.metrics for name, o in outcomes.items()},
            },
        )
        names.append("metrics.json")
        if figures:
            (out / "figures").mkdir(exist_ok=True)
        with stopping.deferred():  # a stop signal waits until the set is complete
            written = atomic.commit_staging(staging, out, names)
        if comparison and not figures and (out / "figures").is_dir():
            _remove_stale_figures(out / "figures")
        return outcomes, written
    except BaseException:
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)


FIGURE_NAMES_BY_COST = ("thrusters.png", "paths_3d.png", "error.png")
"""The comparison's figures, the longest to draw first (≈ 1.0, 0.85 and 0.6 s of CPU time
measured at a load average of 6, the thrusters' lines drawn from their envelope)."""


def _start_figures(
    pool: RunPool | None, scenario: Scenario, outcomes: Mapping[str, RunOutcome], staging: Path
) -> dict[str, Any]:
    """The comparison's figures (``runs.outputs.figures``), each drawn by a worker of ``pool`` while
    this process goes on (name -> future), or here when there is no pool (name -> path)."""
    title = f"{scenario.name} (velocity feedback: {scenario.velocity_feedback})"
    overviews = {n: o.recorded.overview() for n, o in outcomes.items()}
    if pool is None:
        return {n: write_comparison_figure(staging / "figures", n, overviews, title)
                for n in FIGURE_NAMES}  # fmt: skip
    longest_first = sorted(FIGURE_NAMES, key=FIGURE_NAMES_BY_COST.index)
    drawn = {
        n: pool.submit(write_comparison_figure, staging / "figures", n, overviews, title)
        for n in longest_first
    }
    return {n: drawn[n] for n in FIGURE_NAMES}


class _RecordedEarly:
    """Each run's own recording, written into ``staging`` as soon as the run is back from its
    worker, while the other runs go on (a core the runs leave idle at their end does it)."""

    def __init__(self, scenario: Scenario, staging: Path) -> None:
        self.scenario = scenario
        self.staging = staging
        self.names: set[str] = set()

    def __call__(self, name: str, outcome: RunOutcome) -> None:
        from odin_sim.runs.outputs.recording import write_run_recording

        info = recording_info(self.scenario, outcome)
        write_run_recording(self.staging / f"{name}.rrd", outcome.recorded, info)
        self.names.add(name)


def _write_outputs(
    scenario: Scenario,
    outcomes: Mapping[str, RunOutcome],
    staging: Path,
    comparison: bool,
    figures: bool,
    drawn: Mapping[str, Any],
    recorded: Collection[str] = (),
) -> list[str]:
    """The recordings (but those of the runs in ``recorded``, written already), and the figures
    (``drawn``: being drawn, or drawn) into ``staging``; the names written, in the order they
    are listed."""
    from odin_sim.runs.outputs.recording import write_comparison_recording, write_run_recording

    infos = {name: recording_info(scenario, o) for name, o in outcomes.items()}
    names = []
    for name, outcome in outcomes.items():
        if name not in recorded:
            write_run_recording(staging / f"{name}.rrd", outcome.recorded, infos[name])
        names.append(f"{name}.rrd")
    if comparison:
        write_comparison_recording(
            staging / "comparison.rrd",
            {name: (o.recorded, infos[name]) for name, o in outcomes.items()},
        )
        names.append("comparison.rrd")
    for outcome in outcomes.values():
        outcome.recorded.remove()
    if figures:
        for figure in drawn.values():
            path = figure.result() if isinstance(figure, cf.Future) else figure
            names.append(f"figures/{path.name}")
        overviews = {n: o.recorded.overview() for n, o in outcomes.items()}
        survey_runs = {n: (overviews[n], o.metrics) for n, o in outcomes.items()}
        for path in write_survey_figures(staging / "figures", scenario, survey_runs):
            names.append(f"figures/{path.name}")  # none unless a lawnmower path
    return names


def _remove_stale_figures(folder: Path) -> None:
    """Delete an earlier comparison's figures, which would no longer match metrics.json."""
    for name in (*FIGURE_NAMES, SURVEY_FIGURE_NAME):
        (folder / name).unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        folder.rmdir()  # only if nothing else is in it


# --------------------------------------------------------------------------- the public API


@dataclasses.dataclass(frozen=True)
class Comparison:
    """What :func:`compare` and :func:`record_run` did.

    Attributes
    ----------
    scenario : Scenario
        The scenario run (overrides applied).
    outcomes : dict[str, RunOutcome]
        Controller name -> its run: ``metrics`` (as in ``metrics.json``), ``gains``,
        ``wall_time_s`` [s] of the run.
    written : list[pathlib.Path]
        The files moved into the output folder, in the order they are listed.
    """

    scenario: Scenario
    outcomes: dict[str, RunOutcome]
    written: list[Path]


def _scenario(scenario: Scenario | str | os.PathLike, overrides: Sequence[str]) -> Scenario:
    if isinstance(scenario, Scenario):
        if overrides:
            raise ValueError("overrides: give them with a scenario name or path, not a Scenario")
        return scenario
    return load_scenario(scenario, list(overrides))


def _out(out: str | os.PathLike | None, scenario: Scenario) -> Path:
    return Path(out) if out is not None else Path("out") / scenario.name


def compare(
    scenario: Scenario | str | os.PathLike,
    controllers: Sequence[str] | None = None,
    out: str | os.PathLike | None = None,
    *,
    overrides: Sequence[str] = (),
    jobs: int | None = None,
    figures: bool = False,
    stream: TextIO | None = None,
) -> Comparison:
    """Run several controllers on one scenario and write their recordings and metrics.

    What ``odin-sim compare`` does. Writes ``<controller>.rrd`` for each controller,
    ``comparison.rrd`` (all overlaid) and ``metrics.json`` into ``out``, and with
    ``figures`` also ``figures/{paths_3d,error,thrusters}.png`` (the paper's Fig. 4-6). The
    files appear only when every run succeeded (staged, then moved into place under ``out``'s
    writer lock); earlier figures that would no longer match ``metrics.json`` are removed.

    Parameters
    ----------
    scenario : Scenario, str or path
        A loaded scenario, a shipped scenario's name or a scenario .toml file.
    controllers : sequence of str, optional
        Installed controller names or plug-ins ``path/file.py:NAME`` (default: the paper's
        four, ``control.registry.PAPER_CONTROLLERS``). Each is loaded before the scenario is
        read, so that a plug-in's ``[controllers.<name>]`` table is known.
    out : str or path, optional
        Output folder (default ``out/<scenario name>``); files of the same names are replaced.
    overrides : sequence of str
        ``KEY=VALUE`` scenario overrides (as ``--set``), only with a name or path.
    jobs : int, optional
        Parallel spawn processes (default ``min(4, CPUs)``, at most one per controller);
        1 runs them in this process.
    figures : bool
        Also draw the comparison's figures.
    stream : text stream, optional
        Where the progress bar and the kernel-compilation notice go (None: quiet).

    Returns
    -------
    Comparison
        The scenario, each controller's outcome and the files written.

    Raises
    ------
    UserError, ScenarioError
        A user mistake (unknown controller, bad scenario field, unusable ``out``, ``out``
        held by another writer, recordings larger than the free disk); nothing is written.
    RunFailedError
        A run was unstable or raised; nothing is written.
    KeyboardInterrupt
        Ctrl-C, or SIGTERM / SIGHUP inside ``runs.stopping.handling``; nothing is written.
    """
    (done,) = compare_many(
        [scenario], controllers, [out], overrides=overrides, jobs=jobs, figures=figures,
        stream=stream,
    )  # fmt: skip
    return done


def _jobs(jobs: int | None, runs: int) -> int:
    """The worker processes of a comparison of ``runs`` controllers (``jobs`` None: the
    default, ``min(4, CPUs)``), at most one per controller."""
    if jobs is not None and jobs < 1:
        raise UserError(f"--jobs: expected an integer >= 1, got {jobs}")
    return min(jobs if jobs is not None else min(4, os.cpu_count() or 1), runs)


def compare_many(
    scenarios: Sequence[Scenario | str | os.PathLike],
    controllers: Sequence[str] | None = None,
    outs: Sequence[str | os.PathLike | None] | None = None,
    *,
    overrides: Sequence[str] = (),
    jobs: int | None = None,
    figures: bool = False,
    stream: TextIO | None = None,
) -> Iterator[Comparison]:
    """:func:`compare` of each scenario in turn, in one pool of worker processes started once
    (``odin-sim compare A B``): each scenario's outputs, errors and files exactly as
    ``compare`` writes them alone.

    Every scenario is loaded and checked before the first run. Each comparison is yielded
    once its files are in place, so a later one's failure leaves the earlier ones written.

    Parameters
    ----------
    scenarios : sequence of Scenario, str or path
        The scenarios, in the order they are run.
    controllers : sequence of str, optional
        As :func:`compare` (default: the paper's four), the same for every scenario.
    outs : sequence of (str, path or None), optional
        Each scenario's output folder (None, or the sequence omitted: ``out/<scenario name>``).
    overrides : sequence of str
        ``KEY=VALUE`` overrides applied to every scenario, only with names or paths.
    jobs : int, optional
        As :func:`compare`.
    figures : bool
        Also draw each comparison's figures.
    stream : text stream, optional
        Where the progress bars and the kernel-compilation notice go (None: quiet).

    Yields
    ------
    Comparison
        Each scenario's comparison, in order, once its files are in place.

    Raises
    ------
    UserError, ScenarioError, RunFailedError, KeyboardInterrupt
        As :func:`compare`; also for two scenarios with the same output folder (before any
        run).
    """
    specs = resolve_controllers(controllers or registry.PAPER_CONTROLLERS)
    jobs = _jobs(jobs, len(specs))
    loaded = [_scenario(scenario, overrides) for scenario in scenarios]
    folders = [_out(o, s) for o, s in zip(outs or [None] * len(loaded), loaded, strict=True)]
    seen: dict[Path, str] = {}
    for scenario, folder in zip(loaded, folders, strict=True):
        if folder.resolve() in seen:
            raise UserError(
                f"{scenario.name} and {seen[folder.resolve()]} would both write {folder}; "
                "give each scenario once, or its own --out"
            )
        seen[folder.resolve()] = scenario.name
        check_out_dir(folder)
        check_output_size(scenario, len(specs), True, folder)
    several = len(loaded) > 1 and jobs > 1  # one alone: the pool of its own, in _write_staged
    with RunPool(jobs, figures) if several else contextlib.nullcontext() as pool:
        for scenario, folder in zip(loaded, folders, strict=True):
            outcomes, written = _execute_and_write(
                scenario, specs, folder, jobs=jobs, stream=stream, comparison=True,
                figures=figures, pool=pool,
            )  # fmt: skip
            yield Comparison(scenario, outcomes, written)


def record_run(
    scenario: Scenario | str | os.PathLike,
    controller: str,
    out: str | os.PathLike | None = None,
    *,
    overrides: Sequence[str] = (),
    stream: TextIO | None = None,
) -> Comparison:
    """Run one controller on a scenario and write its recording and metrics.

    What ``odin-sim run`` does: writes ``<controller>.rrd`` and ``metrics.json`` into ``out``
    (default ``out/<scenario name>``), only if the run succeeded. The result and the errors
    are :func:`compare`'s, for one controller run in this process.

    Parameters
    ----------
    scenario : Scenario, str or path
        A loaded scenario, a shipped scenario's name or a scenario .toml file.
    controller : str
        An installed controller name or a plug-in ``path/file.py:NAME``.
    out : str or path, optional
        Output folder (default ``out/<scenario name>``).
    overrides : sequence of str
        ``KEY=VALUE`` scenario overrides (as ``--set``), only with a name or path.
    stream : text stream, optional
        Where the progress bar and the kernel-compilation notice go (None: quiet).

    Returns
    -------
    Comparison
        The scenario, the run's outcome and the files written.
    """
    specs = resolve_controllers([controller])
    loaded = _scenario(scenario, overrides)
    folder = _out(out, loaded)
    check_out_dir(folder)
    check_output_size(loaded, 1, False, folder)
    outcomes, written = _execute_and_write(
        loaded, specs, folder, jobs=1, stream=stream, comparison=False
    )
    return Comparison(loaded, outcomes, written)
