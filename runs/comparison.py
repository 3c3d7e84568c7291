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
run's own as soon as it is back, while the others run; ``comparison.rrd`` when a scenario's
runs are all back), while the workers draw the figures from the overviews. The runs of every
scenario of the command are handed to the pool at once, each scenario's the longest first
(:data:`RUNS_BY_COST`), and a scenario's figures, once its runs are back, to the first free
workers, the longest first: no core waits for a scenario to end before the next one's runs.
No step holds a whole run. When numba's cache lacks a kernel the runs need, one line on the
progress stream says so, with the expected time and the cache folder
(``runs.loop.kernel_needs``), and the pool compiles each missing kernel once before the runs.

The Rerun SDK and matplotlib are imported only where recordings and figures are written
(never in a worker that only runs: memory per run).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import importlib
import math
import os
import shutil
import threading
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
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
from odin_sim.runs.outputs.figures import FIGURE_NAMES, figure_rows, write_comparison_figure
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


def _pool_task(scenario: Scenario, spec: str, key: tuple[int, str], spool: Path) -> RunOutcome:
    """``execute_run`` in a worker process, reporting progress under ``key`` (the scenario's
    index in the command, the controller's name) through the queue."""
    return execute_run(scenario, spec, spool, lambda fraction: report(key, fraction))


def _kernels_to_compile(
    runs: Sequence[tuple[Scenario, str]], processes: int, stream: Any
) -> list[Any]:
    """The kernels the ``runs`` (scenario, controller spec) need and numba's cache does not
    hold (``runs.loop.kernel_needs``); if any, one line on ``stream`` (None: quiet) says so."""
    needs = set().union(*(kernel_needs.run_needs(scenario, spec) for scenario, spec in runs))
    missing = kernel_needs.missing(needs)
    if missing and stream is not None:
        what = "this run needs" if len(runs) == 1 else "these runs need"
        print(kernel_needs.notice(missing, processes, what), file=stream, flush=True)
    return missing


RUNS_BY_COST = ("region_stsmc", "fuzzy_smc", "smc", "stsmc")
"""The paper's controllers, the longest run first (1.41, 1.31, 1.26 and 1.19 s of a 270 s paper
run on this project's machine, 2026-12-18): the pool is handed each scenario's runs in this
order, so that its two workers finish at about the same time (longest processing time first).
A controller not listed (a plug-in, perhaps in plain Python) goes first."""


def _cost_rank(name: str) -> int:
    """Where the run of controller ``name`` goes in the pool's queue (:data:`RUNS_BY_COST`)."""
    return RUNS_BY_COST.index(name) if name in RUNS_BY_COST else -1


def _run_error(name: str, error: Exception) -> Exception:
    """What the exception of run ``name`` is reported as: a malformed plug-in is the user's to
    fix (UserError), an unstable simulation or a controller that raised is one line, anything
    else a failed run with its traceback (RunFailedError)."""
    if isinstance(error, ControllerError):
        return UserError(str(error))
    if isinstance(error, SimulationUnstableError | ControllerRaisedError):
        return RunFailedError(name, str(error), has_traceback=False)
    detail = "".join(traceback.format_exception(type(error), error, error.__traceback__))
    return RunFailedError(name, detail)


# --------------------------------------------------------------------------- output folders


@dataclasses.dataclass
class _Folder:
    """One scenario's output folder while its comparison is made: the staging folder (made
    under the folder's lock), the progress bar, the runs as they come back (``outcomes``,
    in the controllers' order once all are back) and the figures being drawn (``drawn``)."""

    scenario: Scenario
    out: Path
    created: bool
    bar: Progress
    names: list[str]
    staging: Path | None = None
    outcomes: dict[str, RunOutcome] = dataclasses.field(default_factory=dict)
    recorded: set[str] = dataclasses.field(default_factory=set)
    drawn: dict[str, Any] = dataclasses.field(default_factory=dict)
    runs_back: bool = False
    committed: bool = False

    def spool(self, name: str) -> Path:
        """The spool file of the run of controller ``name``: ``.spools/run-<i>.f64`` in the
        staging folder (scratch, never committed)."""
        assert self.staging is not None
        return self.staging / ".spools" / f"run-{self.names.index(name)}.f64"

    def ready(self) -> bool:
        """Whether every run is back, its recordings written and every figure drawn."""
        return self.runs_back and all(
            isinstance(f, Path) or (isinstance(f, cf.Future) and f.done())
            for f in self.drawn.values()
        )

    def discard(self) -> None:
        """Remove the staging folder, and the output folder if it was made here and nothing
        was committed into it (an error, Ctrl-C, a signal)."""
        if self.created and not self.committed:
            shutil.rmtree(self.out, ignore_errors=True)
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)


def _open_folder(
    stack: contextlib.ExitStack,
    scenario: Scenario,
    out: Path,
    controllers: Mapping[str, str],
    stream: TextIO | None,
) -> _Folder:
    """``out`` made if need be, its writer lock taken and a staging folder made in it, both
    until ``stack`` closes (which discards what was not committed, :meth:`_Folder.discard`).
    Staging folders that earlier runs left behind are removed when their owner is provably
    gone (common.atomic)."""
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        stack.enter_context(atomic.output_lock(out))
    except atomic.FolderBusyError as exc:  # not removed even if created here: the holder's
        raise UserError(f"--out {exc}; wait for it or choose another --out") from None
    folder = _Folder(
        scenario, out, created, Progress(list(controllers), stream, scenario.duration_s),
        list(controllers),
    )  # fmt: skip
    stack.callback(folder.discard)  # before the lock is released
    atomic.clean_abandoned_staging(out)
    folder.staging = atomic.make_staging(out)
    (folder.staging / ".spools").mkdir()
    return folder


def _execute_and_write(
    scenarios: Sequence[Scenario],
    controllers: Mapping[str, str],
    outs: Sequence[Path],
    jobs: int,
    stream: TextIO | None,
    comparison: bool,
    figures: bool = False,
    compile_jobs: int = 1,
) -> Iterator[tuple[dict[str, RunOutcome], list[Path]]]:
    """Run every scenario's controllers; move each scenario's outputs into its folder only when
    all its runs succeeded, and yield its outcomes and files, in the scenarios' order.

    One writer per folder: every folder's lock is taken and its staging folder made before the
    first run, and held until its results are in place (a second writer gets a one-line
    error, status 2). With ``jobs`` > 1 the runs of every scenario go to one pool at once
    (:func:`_run_pipelined`); with 1 they run in this process, one scenario after the other,
    the kernels numba's cache lacks compiled first by up to ``compile_jobs`` processes.
    """
    with contextlib.ExitStack() as stack:
        folders = [
            _open_folder(stack, scenario, out, controllers, stream)
            for scenario, out in zip(scenarios, outs, strict=True)
        ]
        if jobs > 1:  # entered last: its workers end before the folders are discarded
            _import_meanwhile(RECORDING_MODULE)  # while RunPool waits for the fork server
            pool = stack.enter_context(RunPool(jobs, figures))
            yield from _run_pipelined(pool, folders, controllers, comparison, figures)
            return
        for folder in folders:
            _run_here(folder, controllers, compile_jobs)
            _figures_ready(folder, None, figures)
            _runs_back(folder, comparison)
            yield _commit(folder, comparison, figures)


RECORDING_MODULE = "odin_sim.runs.outputs.recording"
"""What writing the recordings imports (Rerun's SDK, ≈ 0.5 s of CPU time)."""


def _import_meanwhile(module: str) -> None:
    """Import ``module`` in a daemon thread of this process, now.

    ``RunPool`` waits (in a socket read, the GIL released) until the fork server has done
    its own imports, about a second after the command's start; the thread imports Rerun's SDK
    for the recordings in that time, on a core that would otherwise wait, instead of while
    the workers run. An import that fails is raised again where the module is imported
    next (``_run_pipelined``)."""

    def import_quietly() -> None:  # a failure is for the main thread to report
        with contextlib.suppress(Exception):
            importlib.import_module(module)

    threading.Thread(target=import_quietly, name=f"import {module}", daemon=True).start()


def _run_here(folder: _Folder, controllers: Mapping[str, str], compile_jobs: int = 1) -> None:
    """Every controller's run (name -> spec) on ``folder``'s scenario, in this process; the
    kernels numba's cache lacks compiled first, each by one of up to ``compile_jobs`` worker
    processes when more than one is missing (:func:`_compile_in_workers`)."""
    bar = folder.bar
    runs = [(folder.scenario, s) for s in controllers.values()]
    cold = _kernels_to_compile(runs, compile_jobs, bar.stream)
    workers = min(compile_jobs, len(cold))
    if workers > 1:
        _compile_in_workers(cold, workers)
    bar.update(next(iter(controllers)), 0.0)
    try:
        for name, spec in controllers.items():
            try:
                folder.outcomes[name] = execute_run(
                    folder.scenario, spec, folder.spool(name), lambda f, n=name: bar.update(n, f)
                )
            except (KeyboardInterrupt, ScenarioError):
                raise
            except Exception as exc:
                raise _run_error(name, exc) from None
    finally:
        bar.close()


def _compile_in_workers(needs: Sequence[Any], workers: int) -> None:
    """Compile ``needs`` in a pool of ``workers`` processes, the longest first, each kernel by
    one of them (``RunPool.warm_up``); the run then loads them from numba's cache.

    A first ``odin-sim run`` compiles three kernels, 7.7, 4.4 and 0.5 s of CPU time for the
    region STSMC on this project's machine: in one process one after the other, on two cores
    at once the longest alone. A kernel that fails to compile is compiled again by the run,
    which reports it."""
    with RunPool(workers) as pool:
        pool.warm_up(needs)


class _Bars:
    """The scenarios' progress bars, drawn one at a time in the scenarios' order: a bar is
    closed when its runs are all back, and the reports of a later scenario's runs wait until
    its bar is drawn (then it shows them at once)."""

    def __init__(self, bars: Sequence[Progress]) -> None:
        self.bars = list(bars)
        self.active = 0
        self.back: set[int] = set()
        self.waiting: list[dict[str, float]] = [{} for _ in self.bars]

    def update(self, key: tuple[int, str], fraction: float) -> None:
        """Run ``key`` (scenario index, controller name) is ``fraction`` [-] done."""
        index, name = key
        if index == self.active:
            self.bars[index].update(name, fraction)
        elif index > self.active:
            self.waiting[index][name] = fraction

    def finish(self, index: int) -> None:
        """Scenario ``index``'s runs are all back."""
        self.back.add(index)
        while self.active in self.back:
            self.bars[self.active].close()
            self.active += 1
            if self.active < len(self.bars):
                for name, fraction in self.waiting[self.active].items():
                    self.bars[self.active].update(name, fraction)

    def stop(self) -> None:
        """End the bar being drawn, if any (an error or a stop)."""
        if self.active < len(self.bars):
            self.bars[self.active].close()
            self.active = len(self.bars)


def _run_pipelined(
    pool: RunPool,
    folders: Sequence[_Folder],
    controllers: Mapping[str, str],
    comparison: bool,
    figures: bool,
) -> Iterator[tuple[dict[str, RunOutcome], list[Path]]]:
    """Every scenario's runs handed to ``pool`` at once (scenario by scenario, each's longest
    first, :data:`RUNS_BY_COST`), after the kernels numba's cache lacks are compiled there
    (``RunPool.warm_up``); each worker loads the controller from its spec.

    As each run comes back, its recording is written here; when a scenario's runs are all
    back, its figures wait for a free worker (no run left in the queue:
    :func:`_hand_out_figures`, the longest of every scenario's first, handed out before this
    process writes the recordings) and its ``comparison.rrd`` is written here; when its
    figures are drawn, its files are committed and yielded, in the scenarios' order. No core
    waits for a scenario to end before the next one's runs. A run that fails stops its
    scenario and the later ones (their queued runs are cancelled); the earlier ones are
    finished and yielded before the error is raised.
    """
    stream = folders[0].bar.stream
    runs = [(folder.scenario, spec) for folder in folders for spec in controllers.values()]
    cold = _kernels_to_compile(runs, pool.workers, stream)
    bars = _Bars([folder.bar for folder in folders])
    bars.update((0, next(iter(controllers))), 0.0)  # show the bar while the workers start
    if cold:
        pool.warm_up(cold)
    keys = {
        pool.submit(_pool_task, f.scenario, controllers[n], (i, n), f.spool(n)): (i, n)
        for i, f in enumerate(folders)
        for n in sorted(controllers, key=_cost_rank)
    }
    if figures:  # a worker with no run left imports matplotlib while the others finish
        for _ in range(pool.workers):
            pool.submit(prepare_figures)
    importlib.import_module(RECORDING_MODULE)  # done by now, or waited for (the import lock)

    pending = set(keys)
    committed, stop, error = 0, len(folders), None  # stop: the first scenario that failed
    try:
        while committed < stop:
            done, pending = cf.wait(pending, timeout=0.1, return_when=cf.FIRST_COMPLETED)
            pool.drain(bars.update)
            back = []  # the runs that came back, (scenario index, controller)
            for future in done:
                if future not in keys or keys[future][0] >= stop:
                    continue  # a figure (its scenario's commit reads it), or a run given up
                index, name = keys[future]
                failure = future.exception()
                if failure is not None:
                    stop, error = index, _run_error(name, failure)
                    for queued, (later, _name) in keys.items():
                        if later >= stop:
                            queued.cancel()
                    continue
                folder = folders[index]
                folder.outcomes[name] = future.result()
                bars.update((index, name), 1.0)
                back.append((index, name))
                if len(folder.outcomes) == len(controllers):
                    bars.finish(index)
                    _figures_ready(folder, pool, figures)
            # The free workers get their figures before this process writes recordings.
            _hand_out_figures(pool, folders[:stop], pending)
            for index, name in back:
                folder = folders[index]
                if index >= stop or folder.runs_back:
                    continue  # a scenario given up, or one whose recordings are written
                if len(folder.outcomes) < len(controllers):
                    _record_run(folder, name)
                else:
                    _runs_back(folder, comparison)
            while committed < stop and folders[committed].ready():
                yield _commit(folders[committed], comparison, figures)
                committed += 1
    finally:
        bars.stop()
    if error is not None:
        raise error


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


FIGURE_NAMES_BY_COST = ("thrusters.png", "paths_3d.png", "error.png")
"""The comparison's figures, the longest to draw first (0.81-0.86, 0.50-0.60 and 0.45-0.47 s
of CPU time in a worker of the main job, on this project's machine, 2026-12-18)."""


@dataclasses.dataclass(frozen=True)
class _Drawing:
    """A comparison figure to draw (``write_comparison_figure``'s arguments), not yet handed to
    a worker: :func:`_hand_out_figures` hands it out once one is free."""

    directory: Path
    name: str
    overviews: Mapping[str, Any]
    title: str


def _start_figures(
    pool: RunPool | None, scenario: Scenario, outcomes: Mapping[str, RunOutcome], staging: Path
) -> dict[str, Any]:
    """The comparison's figures (``runs.outputs.figures``): with a pool, each to be drawn by one
    of its workers (name -> ``_Drawing``, handed out by :func:`_hand_out_figures`); without,
    drawn here (name -> path)."""
    title = f"{scenario.name} (velocity feedback: {scenario.velocity_feedback})"
    overviews = {n: o.recorded.overview() for n, o in outcomes.items()}
    if pool is None:
        return {n: write_comparison_figure(staging / "figures", n, overviews, title)
                for n in FIGURE_NAMES}  # fmt: skip
    return {
        n: _Drawing(staging / "figures", n, {c: figure_rows(n, o) for c, o in overviews.items()},
                    title)
        for n in FIGURE_NAMES
    }  # fmt: skip


def _hand_out_figures(pool: RunPool, folders: Sequence[_Folder], pending: set[cf.Future]) -> None:
    """Hand ``folders``' figures still to draw to ``pool``, one per free worker (while fewer
    tasks are ``pending`` than there are workers: no run is left in the pool's queue), the
    longest to draw first whatever their scenario (:data:`FIGURE_NAMES_BY_COST`; among equals,
    the earlier scenario's); each future is added to ``pending``.

    Handed to the pool as soon as they can be drawn, an earlier scenario's figures would wait
    in its queue behind the later scenario's runs and then go first, the long and the short
    alike; the last scenario's long figure then started last (measured: the two workers ended
    0.35 s apart). Kept here until a worker is free, the figures of every scenario whose runs
    are back are drawn longest first, and the workers end at about the same time."""
    waiting = sorted(
        (FIGURE_NAMES_BY_COST.index(name), index, name)
        for index, folder in enumerate(folders)
        for name, drawing in folder.drawn.items()
        if isinstance(drawing, _Drawing)
    )
    for _rank, index, name in waiting:
        if len(pending) >= pool.workers:
            return
        drawing = folders[index].drawn[name]
        future = pool.submit(
            write_comparison_figure, drawing.directory, name, drawing.overviews, drawing.title
        )
        folders[index].drawn[name] = future
        pending.add(future)


def _record_run(folder: _Folder, name: str) -> None:
    """Write the run's own recording ``<name>.rrd`` into ``folder``'s staging folder (as soon
    as the run is back from its worker, while the other runs go on)."""
    from odin_sim.runs.outputs.recording import write_run_recording

    outcome = folder.outcomes[name]
    assert folder.staging is not None
    info = recording_info(folder.scenario, outcome)
    write_run_recording(folder.staging / f"{name}.rrd", outcome.recorded, info)
    folder.recorded.add(name)


def _figures_ready(folder: _Folder, pool: RunPool | None, figures: bool) -> None:
    """After the last of ``folder``'s runs: its outcomes in the controllers' order and, with
    ``figures``, its figures ready for ``pool``'s workers (drawn here without a pool)."""
    folder.outcomes = {name: folder.outcomes[name] for name in folder.names}
    if figures:
        assert folder.staging is not None
        folder.drawn = _start_figures(pool, folder.scenario, folder.outcomes, folder.staging)


def _runs_back(folder: _Folder, comparison: bool) -> None:
    """After :func:`_figures_ready`: ``folder``'s recordings not written yet and
    ``comparison.rrd`` written, the spools removed."""
    from odin_sim.runs.outputs.recording import write_comparison_recording

    scenario, outcomes, staging = folder.scenario, folder.outcomes, folder.staging
    assert staging is not None
    for name in outcomes:
        if name not in folder.recorded:
            _record_run(folder, name)
    if comparison:
        write_comparison_recording(
            staging / "comparison.rrd",
            {name: (o.recorded, recording_info(scenario, o)) for name, o in outcomes.items()},
        )
    for outcome in outcomes.values():
        outcome.recorded.remove()
    folder.runs_back = True


def _commit(
    folder: _Folder, comparison: bool, figures: bool
) -> tuple[dict[str, RunOutcome], list[Path]]:
    """Once its figures are drawn (waited for), ``folder``'s survey figures (none unless a
    lawnmower path) and ``metrics.json`` written, and every file moved into place (a stop
    signal waits until the set is complete); its outcomes and the files, in listed order."""
    scenario, outcomes, staging, out = folder.scenario, folder.outcomes, folder.staging, folder.out
    assert staging is not None
    names = [f"{name}.rrd" for name in outcomes] + (["comparison.rrd"] if comparison else [])
    if figures:
        for figure in folder.drawn.values():
            path = figure.result() if isinstance(figure, cf.Future) else figure
            names.append(f"figures/{path.name}")
        survey_runs = {n: (o.recorded.overview(), o.metrics) for n, o in outcomes.items()}
        for path in write_survey_figures(staging / "figures", scenario, survey_runs):
            names.append(f"figures/{path.name}")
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
        folder.committed = True
    if comparison and not figures and (out / "figures").is_dir():
        _remove_stale_figures(out / "figures")
    shutil.rmtree(staging, ignore_errors=True)
    return dict(outcomes), written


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
    """:func:`compare` of several scenarios in one pool of worker processes started once
    (``odin-sim compare A B``): each scenario's outputs, errors and files exactly as
    ``compare`` writes them alone.

    Every scenario is loaded and checked, and every output folder locked and staged, before
    the first run. The runs of all the scenarios are handed to the pool at once, and each
    scenario's figures, once its own runs are back, to the first free workers, so that no core
    waits for one scenario to end before the next one's runs. Each comparison is yielded once
    its files are in place, in the scenarios' order; a later one's failure leaves the earlier
    ones written.

    Parameters
    ----------
    scenarios : sequence of Scenario, str or path
        The scenarios, in the order their runs are queued and they are yielded.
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
    runs = _execute_and_write(
        loaded, specs, folders, jobs=jobs, stream=stream, comparison=True, figures=figures
    )
    for (outcomes, written), scenario in zip(runs, loaded, strict=True):  # runs ends first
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
    ((outcomes, written),) = _execute_and_write(
        [loaded], specs, [folder], jobs=1, stream=stream, comparison=False,
        compile_jobs=min(2, os.cpu_count() or 1),
    )  # fmt: skip
    return Comparison(loaded, outcomes, written)
