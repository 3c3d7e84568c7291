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

Parallel runs use processes started with "spawn" (never "fork" of a process holding MuJoCo
and numba state; ``runs.run_pool``); each worker ends itself if this process dies. Each worker
runs one simulation at a time in bounded memory (``runs.loop.closed_loop.run_streaming``): the
metrics are computed as the run goes, and the rows at the record rate are written as it goes
to a spool file in the staging folder (``runs.outputs.record_spool``). The workers hand back the
metrics, the spool's handle and a bounded overview; this process then writes the recordings
from the spools, chunk by chunk, while the workers draw the figures from the overviews. No
step holds a whole run. When numba's cache lacks a kernel the runs need, one line on stderr
says so, with the expected time and the cache folder (``runs.loop.kernel_needs``), and the pool
compiles each missing kernel once before the runs.
"""

from __future__ import annotations

from odin_sim.runs.cli import headless  # noqa: F401  # isort: skip  (before MuJoCo is imported)

import argparse
import concurrent.futures as cf
import contextlib
import dataclasses
import json
import math
import os
import shutil
import sys
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from odin_sim.common import atomic
from odin_sim.control.interface import ControllerError
from odin_sim.runs import stopping
from odin_sim.runs.config.scenario import (
    SCENARIO_DIR,
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_names,
)
from odin_sim.runs.errors import (
    PROG,
    SimulationUnstableError,
    UserError,
    one_line,
)
from odin_sim.runs.progress import Progress
from odin_sim.runs.run_pool import RunPool, prepare_figures

DEFAULT_PORT = 9876
DEFAULT_WEB_VIEWER_PORT = 9090


class _UsageError(UserError):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with errors reported like every other user mistake (one line, status 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{message} (see '{self.prog} --help')")


# --------------------------------------------------------------------------- small helpers


def package_version() -> str:
    """The installed odin-sim version, else the one in the source tree's pyproject.toml."""
    from importlib import metadata

    try:
        return metadata.version("odin-sim")
    except metadata.PackageNotFoundError:
        pass
    import tomllib

    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    try:
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return "unknown"


def _registry():
    from odin_sim.control import registry

    return registry


def _controllers(specs: Sequence[str]) -> dict[str, str]:
    """Controller name -> spec (installed name or ``path/file.py:NAME``), each one loaded.

    Loading registers a file plug-in under its name in this process, so that a scenario's
    ``[controllers.<name>]`` table is known when the scenario is read next.
    """
    found: dict[str, str] = {}
    for spec in specs:
        try:
            name = _registry().load_controller(spec).name
        except ControllerError as exc:
            raise UserError(str(exc)) from None
        if name in found:
            raise UserError(f"--controller: {name!r} given twice ({found[name]!r}, {spec!r})")
        found[name] = spec
    return found


def _jsonable(value: Any) -> Any:
    """JSON-ready copy: arrays to lists, non-finite floats to None, paths to strings."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return _jsonable(dataclasses.asdict(value))
    return str(value)


def _write_json(path: Path, data: object) -> None:
    """Write JSON atomically (common.atomic: temporary file, fsync, ``os.replace``)."""
    atomic.write_text(path, json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n")


def _check_out_dir(out: Path) -> None:
    """Fail now (not after an hour of simulation) if ``out`` cannot be a writable folder."""
    try:
        exists = out.exists()
    except (OSError, ValueError) as exc:  # too long a name, a NUL byte, ...
        raise UserError(f"--out {out}: not a usable path ({exc})") from None
    if exists:
        if not out.is_dir():
            raise UserError(f"--out {out}: exists and is not a directory")
        if not os.access(out, os.W_OK | os.X_OK):
            raise UserError(f"--out {out}: directory is not writable")
        return
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"--out {out}: cannot create it ({parent} is not a writable directory)")


RECORDING_BYTES_PER_SAMPLE = 450
"""Size of one recorded sample of one run in a .rrd file [bytes] (measured: 435 per run and
sample at 50 Hz, in a run's own file and again in comparison.rrd), rounded up."""
RECORDING_BYTES_FIXED = 1_500_000
"""Size of a recording without samples (hull and pod meshes, blueprint, info, the static
paths of up to 20 000 points) [bytes]."""


def _check_output_size(scenario: Scenario, runs: int, comparison: bool, out: Path) -> None:
    """Fail now if the recordings, and the spools they are written from (in the staging
    folder until the end), would not fit on ``out``'s file system (free space)."""
    from odin_sim.runs.outputs.record_spool import SPOOL_BYTES_PER_ROW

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


def _overrides(args: argparse.Namespace) -> list[str]:
    from odin_sim.runs.config.overrides import read_overrides_file

    overrides = read_overrides_file(args.overrides) if args.overrides else []
    overrides += list(args.set or [])
    if args.seed is not None:
        overrides.append(f"seed={args.seed}")
    return overrides


# --------------------------------------------------------------------------- one run


def _run_closed_loop(
    scenario: Scenario, controller: str, progress: Callable[[float], None], sinks: Sequence[Any]
):
    """``runs.loop.closed_loop.run_streaming`` (a seam for tests)."""
    from odin_sim.runs.loop import closed_loop

    return closed_loop.run_streaming(scenario, controller, sinks, progress=progress)


@dataclasses.dataclass(frozen=True)
class _Outcome:
    """What one run hands back to the parent process."""

    controller: str
    metrics: dict
    recorded: Any  # runs.outputs.record_spool.RecordedRun: the spool file and the overview
    thruster_positions: np.ndarray  # (8, 3) [m], body frame
    thruster_directions: np.ndarray  # (8, 3), body frame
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


def _execute(
    scenario: Scenario,
    controller: str,
    spool: Path,
    progress: Callable[[float], None] | None = None,
) -> _Outcome:
    """Run one controller in bounded memory: its metrics as it goes, its recorded rows into
    the spool file ``spool`` (removed if the run fails; else the caller's to remove).

    The recordings are written by the parent process from the spool, so that a worker never
    loads the Rerun SDK (memory per run).
    """
    from odin_sim.runs.loop.closed_loop import time_grid
    from odin_sim.runs.outputs.record_spool import RecordSpool

    sink = RecordSpool(spool, time_grid(scenario), scenario.record_rate_hz)
    try:
        result = _run_closed_loop(scenario, controller, progress or (lambda _f: None), [sink])
        recorded = sink.close()
    except BaseException:
        sink.discard()
        raise
    return _Outcome(
        result.controller,
        result.metrics,
        recorded,
        np.asarray(result.vehicle.thruster_positions, dtype=float),
        np.asarray(result.vehicle.thruster_directions, dtype=float),
        _numeric_gains(result.gains),
        float(result.wall_time_s),
    )


def _recording_info(scenario: Scenario, outcome: _Outcome) -> Any:
    """The ``RecordingInfo`` of one run."""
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


def _pool_task(scenario: Scenario, spec: str, name: str, spool: Path) -> _Outcome:
    """``_execute`` in a worker process, reporting progress under ``name`` through the queue."""
    from odin_sim.runs.run_pool import report

    return _execute(scenario, spec, spool, lambda fraction: report(name, fraction))


class _RunFailedError(Exception):
    """A run raised: ``detail`` is its traceback, or its message alone when it is unstable."""

    def __init__(self, controller: str, detail: str, has_traceback: bool = True) -> None:
        super().__init__(controller)
        self.controller = controller
        self.detail = detail
        self.has_traceback = has_traceback


def _kernels_to_compile(
    scenario: Scenario, specs: Sequence[str], processes: int, stream: Any
) -> list[Any]:
    """The kernels the runs of ``specs`` on ``scenario`` need and numba's cache does not hold
    (``runs.loop.kernel_needs``); if any, one line on ``stream`` (None: quiet) says so."""
    from odin_sim.runs.loop import kernel_needs

    needs = set().union(*(kernel_needs.run_needs(scenario, spec) for spec in specs))
    missing = kernel_needs.missing(needs)
    if missing and stream is not None:
        what = "this run needs" if len(specs) == 1 else "these runs need"
        print(kernel_needs.notice(missing, processes, what), file=stream, flush=True)
    return missing


def _run_all(
    scenario: Scenario,
    controllers: Mapping[str, str],
    pool: RunPool | None,
    bar: Progress,
    spools: Path,
    figures: bool = False,
) -> dict[str, _Outcome]:
    """Every controller's run (name -> spec): in this process if ``pool`` is None, else in the
    pool's spawn processes (each worker loads the controller from its spec), after the kernels
    numba's cache lacks are compiled there (``RunPool.warm_up``). Run i spools its recorded
    rows into ``spools/run-<i>.f64``."""
    outcomes: dict[str, _Outcome] = {}
    spool = {name: spools / f"run-{i}.f64" for i, name in enumerate(controllers)}
    processes = 1 if pool is None else pool.workers
    cold = _kernels_to_compile(scenario, list(controllers.values()), processes, bar.stream)
    bar.update(next(iter(controllers)), 0.0)  # show the bar while the workers start
    if pool is None:
        for name, spec in controllers.items():
            try:
                outcomes[name] = _execute(
                    scenario, spec, spool[name], lambda f, n=name: bar.update(n, f)
                )
            except (KeyboardInterrupt, ScenarioError):
                raise
            except ControllerError as exc:  # a malformed plug-in: the user's to fix
                raise UserError(str(exc)) from None
            except SimulationUnstableError as exc:
                raise _RunFailedError(name, str(exc), has_traceback=False) from None
            except Exception:
                raise _RunFailedError(name, traceback.format_exc()) from None
        return outcomes

    if cold:
        pool.warm_up(cold)
    futures = {pool.submit(_pool_task, scenario, s, n, spool[n]): n for n, s in controllers.items()}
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
            if isinstance(error, SimulationUnstableError):
                raise _RunFailedError(name, str(error), has_traceback=False)
            if error is not None:
                detail = "".join(
                    traceback.format_exception(type(error), error, error.__traceback__)
                )
                raise _RunFailedError(name, detail)
            outcomes[name] = future.result()
            bar.update(name, 1.0)
    pool.drain(bar.update)
    return {name: outcomes[name] for name in controllers}


# --------------------------------------------------------------------------- outputs


def _scenario_file(source: Path) -> str:
    """A shipped scenario as ``runs/scenarios/<name>.toml``; a user's file as given."""
    resolved = Path(source).resolve()
    if resolved.parent == SCENARIO_DIR.resolve():
        return f"runs/scenarios/{resolved.name}"
    return str(source)


def _meta(scenario: Scenario, outcomes: Mapping[str, _Outcome]) -> dict:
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
    quiet: bool,
    comparison: bool,
    figures: bool = False,
) -> tuple[dict[str, _Outcome], list[Path]]:
    """Run, then move every output into ``out`` only when all runs succeeded.

    One writer per folder: ``out``'s lock is held from before the runs until the results are in
    place (a second writer gets a one-line error, status 2). Staging folders that earlier runs
    left behind are removed when their owner is provably gone (common.atomic).
    """
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with atomic.output_lock(out):
            return _write_staged(
                scenario, controllers, out, created, jobs, quiet, comparison, figures
            )
    except atomic.FolderBusyError as exc:  # not removed even if created here: the holder's
        raise UserError(f"--out {exc}; wait for it or choose another --out") from None


def _write_staged(
    scenario: Scenario,
    controllers: Mapping[str, str],
    out: Path,
    created: bool,
    jobs: int,
    quiet: bool,
    comparison: bool,
    figures: bool,
) -> tuple[dict[str, _Outcome], list[Path]]:
    """The runs and their outputs, staged in ``out`` and committed (``out``'s lock held)."""
    atomic.clean_abandoned_staging(out)
    staging = atomic.make_staging(out)
    spools = staging / ".spools"  # scratch: never listed for the commit, removed with staging
    spools.mkdir()
    bar = Progress(list(controllers), None if quiet else sys.stderr, scenario.duration_s)
    try:
        with RunPool(jobs, figures) if jobs > 1 else contextlib.nullcontext() as pool:
            try:
                outcomes = _run_all(scenario, controllers, pool, bar, spools, figures)
            finally:
                bar.close()
            drawn = _start_figures(pool, scenario, outcomes, staging) if figures else {}
            names = _write_outputs(scenario, outcomes, staging, comparison, figures, drawn)
        _write_json(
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
"""The comparison's figures, the longest to draw first (≈ 1.4, 1.0 and 0.6 s measured)."""


def _start_figures(
    pool: RunPool | None, scenario: Scenario, outcomes: Mapping[str, _Outcome], staging: Path
) -> dict[str, Any]:
    """The comparison's figures (``runs.outputs.figures``), each drawn by a worker of ``pool`` while
    this process goes on (name -> future), or here when there is no pool (name -> path)."""
    from odin_sim.runs.outputs.figures import FIGURE_NAMES, write_comparison_figure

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


def _write_outputs(
    scenario: Scenario,
    outcomes: Mapping[str, _Outcome],
    staging: Path,
    comparison: bool,
    figures: bool,
    drawn: Mapping[str, Any],
) -> list[str]:
    """The recordings, and the figures (``drawn``: being drawn, or drawn) into ``staging``;
    the names written, in the order they are listed."""
    from odin_sim.runs.outputs.recording import write_comparison_recording, write_run_recording

    infos = {name: _recording_info(scenario, o) for name, o in outcomes.items()}
    names = []
    for name, outcome in outcomes.items():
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
        from odin_sim.runs.outputs.survey_figures import write_survey_figures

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
    from odin_sim.runs.outputs.figures import FIGURE_NAMES
    from odin_sim.runs.outputs.survey_figures import SURVEY_FIGURE_NAME

    for name in (*FIGURE_NAMES, SURVEY_FIGURE_NAME):
        (folder / name).unlink(missing_ok=True)
    with contextlib.suppress(OSError):
        folder.rmdir()  # only if nothing else is in it


def _fmt(value: float | None, unit: str, digits: int = 3, none: str = "n/a") -> str:
    return none if value is None else f"{value:.{digits}f} {unit}"


def _summary(scenario: Scenario, outcome: _Outcome) -> str:
    m = outcome.metrics
    window = m.get("perturbation_window_s")
    over = (
        f"perturbation window {window[0]:g}-{window[1]:g} s"
        if window
        else "whole run (no perturbation window)"
    )
    axis = m.get("convergence_time_axis_s") or {}
    axes = ", ".join(f"{k} {_fmt(v, 's', 1, 'never')}" for k, v in axis.items())
    rate = m.get("norm_sample_rate_hz")
    threshold = m.get("convergence_threshold_m")
    target = m.get("distance_to", "set point")
    inside = m.get("inside_region_fraction")
    percent = None if inside is None else 100 * inside
    lines = [
        f"{outcome.controller} on {scenario.name}: {scenario.duration_s:g} s simulated in "
        f"{outcome.wall_time_s:.1f} s (velocity feedback: {scenario.velocity_feedback}, "
        f"seed {scenario.seed})",
        f"  over the {over}:",
        f"  max error            {_fmt(m.get('max_error_m'), 'm')}",
        f"  max axis error       {_fmt(m.get('max_axis_error_m'), 'm')}",
        f"  convergence time     {_fmt(m.get('convergence_time_s'), 's', 1, 'never')}"
        f"  ({axes}; within {_fmt(threshold, 'm')} of the {target})",
        f"  force two-norm       {_fmt(m.get('force_norm_N'), 'N', 2)}  (sampled at {rate:g} Hz)",
        f"  moment two-norm      {_fmt(m.get('moment_norm_Nm'), 'N m', 2)}",
        f"  force RMS            {_fmt(m.get('force_rms_N'), 'N')}",
        f"  moment RMS           {_fmt(m.get('moment_rms_Nm'), 'N m')}",
        f"  chattering           {_fmt(m.get('chattering'), 'N/s', 1)}",
        f"  thruster effort      {_fmt(m.get('thruster_effort'), 'N s', 1)}",
        f"  time within {_fmt(threshold, 'm')}  {_fmt(percent, '%', 1)} of the window",
    ]
    survey = m.get("survey")  # runs.metrics.survey, on a lawnmower path
    if survey:
        energy = survey["energy_per_km_J"]
        lines += [
            f"  cross-track RMS      {_fmt(survey['cross_track_rms_m'], 'm', 4)}, max "
            f"{_fmt(survey['cross_track_max_m'], 'm', 4)}  (on the survey legs flown)",
            f"  energy per km        {_fmt(None if energy is None else energy / 1e3, 'kJ/km', 1)}"
            f"  (ideal actuator disk; {_fmt(survey['distance_m'], 'm', 1)} travelled)",
        ]
    return "\n".join(lines)


def _print_written(paths: Sequence[Path]) -> None:
    for path in paths:
        print(f"wrote {path}")


# --------------------------------------------------------------------------- commands


def _shipped_files() -> list[tuple[str, list[tuple[str, str]]]]:
    """Every shipped scenario, campaign and tuning (name, one-line description), by kind.

    A shipped file that does not load is listed with the reason instead of its description
    (it is a packaging defect, not the user's: ``list`` still prints everything else).
    """
    from odin_sim.runs.config.campaign import CampaignError, campaign_names, load_campaign
    from odin_sim.runs.config.tuning import TuningError, load_tuning, tuning_names

    def described(names: Sequence[str], load: Callable[[str], Any], error: type) -> list:
        rows = []
        for name in names:
            try:
                description = load(name).description
            except error as exc:
                description = f"(invalid: {exc})"
            rows.append((name, description))
        return rows

    return [
        (
            "scenarios",
            described(
                scenario_names(), lambda n: load_scenario(n, check_vehicle=False), ScenarioError
            ),
        ),
        (
            "campaigns",
            described(
                campaign_names(), lambda n: load_campaign(n, check_scenarios=False), CampaignError
            ),
        ),
        (
            "tunings",
            described(tuning_names(), lambda n: load_tuning(n, check_scenario=False), TuningError),
        ),
    ]


def _cmd_list(args: argparse.Namespace) -> int:
    sections = [*_shipped_files(), ("controllers", list(_registry().controller_table()))]
    width = max(len(name) for _, rows in sections for name, _ in rows)
    for heading, rows in sections:
        print(f"{heading}:")
        for name, description in rows:
            print(f"  {name:<{width}}  {description}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    controllers = _controllers([args.controller])
    scenario = load_scenario(args.scenario, _overrides(args))
    out = Path(args.out) if args.out is not None else Path("out") / scenario.name
    _check_out_dir(out)
    _check_output_size(scenario, 1, False, out)
    outcomes, written = _execute_and_write(
        scenario, controllers, out, jobs=1, quiet=args.quiet, comparison=False
    )
    if not args.quiet:
        print(_summary(scenario, next(iter(outcomes.values()))))
        _print_written(written)
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from odin_sim.runs.metrics.run_metrics import comparison_table

    controllers = _controllers(args.controller or _registry().PAPER_CONTROLLERS)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs: expected an integer >= 1, got {args.jobs}")
    jobs = args.jobs if args.jobs is not None else min(4, os.cpu_count() or 1)
    jobs = min(jobs, len(controllers))
    scenario = load_scenario(args.scenario, _overrides(args))
    out = Path(args.out) if args.out is not None else Path("out") / scenario.name
    _check_out_dir(out)
    _check_output_size(scenario, len(controllers), True, out)
    outcomes, written = _execute_and_write(
        scenario,
        controllers,
        out,
        jobs=jobs,
        quiet=args.quiet,
        comparison=True,
        figures=args.figures,
    )
    if not args.quiet:
        wall = ", ".join(f"{n} {o.wall_time_s:.1f} s" for n, o in outcomes.items())
        print(
            f"{scenario.name}: {scenario.duration_s:g} s simulated per controller "
            f"(velocity feedback: {scenario.velocity_feedback}, seed {scenario.seed}; "
            f"wall time {wall})"
        )
        print(comparison_table({n: o.metrics for n, o in outcomes.items()}))
        _print_written(written)
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from odin_sim.runs.outputs.viewer import view

    return view(Path(args.path), args.web, args.port, args.web_viewer_port)


# --------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests)."""
    parser = _Parser(
        prog=PROG,
        description="MuJoCo simulation of the ODIN AUV: SMC, fuzzy SMC, STSMC and the "
        "region-boundary STSMC under ocean currents (Putranti & Ismail).",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {package_version()}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = commands.add_parser(
        "list",
        help="list the shipped scenarios, campaigns and tunings, and the controllers",
        description="List the shipped scenarios, campaigns and tunings, and the controllers, "
        "one line each under its own heading.",
    )
    p.set_defaults(func=_cmd_list)

    def scenario_options(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "scenario",
            metavar="SCENARIO",
            help="a scenario name (see 'list') or the path of a scenario .toml file",
        )
        p.add_argument(
            "--out",
            metavar="DIR",
            help="output folder (default: out/<scenario>); files of the same names are replaced",
        )
        p.add_argument(
            "--seed",
            type=int,
            metavar="N",
            help="random seed (the scenario's 'seed'; it also seeds a noise current without "
            "a seed of its own)",
        )
        p.add_argument(
            "--overrides",
            metavar="FILE",
            help="a TOML file of scenario overrides (the keys of --set, e.g. "
            "odin-sim tune's best.toml), applied before --set",
        )
        p.add_argument(
            "--set",
            action="append",
            metavar="KEY=VALUE",
            help="override a scenario field, e.g. --set duration_s=20 --set "
            "velocity_feedback=ground --set current.window.start_s=5; an entry of [[faults]] "
            "by its index from 0: --set faults.0.at_s=60; VALUE is a TOML value "
            "(a bare word is a string); repeatable",
        )
        p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")

    p = commands.add_parser(
        "run",
        help="run one controller on a scenario",
        description="Run one controller on a scenario; write DIR/<controller>.rrd (Rerun) and "
        "DIR/metrics.json, and print a summary of the metrics.",
    )
    scenario_options(p)
    p.add_argument(
        "-c",
        "--controller",
        required=True,
        metavar="NAME",
        help=f"controller: {', '.join(_registry().installed_names())}, or a plug-in "
        "path/to/file.py:NAME (see README, 'Writing a controller')",
    )
    p.set_defaults(func=_cmd_run)

    p = commands.add_parser(
        "compare",
        help="run the controllers (default: the paper's four) on a scenario and compare them",
        description="Run the controllers in parallel processes; write DIR/<controller>.rrd "
        "for each, DIR/comparison.rrd (all overlaid) and DIR/metrics.json, and print the "
        "comparison beside the paper's numbers.",
    )
    scenario_options(p)
    p.add_argument(
        "-c",
        "--controller",
        action="append",
        metavar="NAME",
        help="a controller to compare (repeatable; default: "
        f"{', '.join(_registry().PAPER_CONTROLLERS)}); a name or path/to/file.py:NAME",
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
    p.set_defaults(func=_cmd_compare)

    from odin_sim.runs.cli.sweep_cmd import add_parser as add_sweep_parser

    add_sweep_parser(commands)  # odin-sim sweep: campaigns on Dask (runs/cli/sweep_cmd.py)
    from odin_sim.runs.cli.tune_cmd import add_parser as add_tune_parser

    add_tune_parser(
        commands
    )  # odin-sim tune: gain tuning on the same engine (runs/cli/tune_cmd.py)

    p = commands.add_parser(
        "view",
        help="open recordings in the Rerun viewer",
        description="Open a .rrd recording, or every .rrd in a directory, in the Rerun viewer.",
    )
    p.add_argument("path", metavar="PATH", help="a .rrd file or a directory of them")
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on 127.0.0.1 "
        "and print its URL instead of opening the native viewer",
    )
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        metavar="P",
        help=f"gRPC port of the web viewer's data (default {DEFAULT_PORT}; 0: any free port)",
    )
    p.add_argument(
        "--web-viewer-port",
        type=int,
        default=DEFAULT_WEB_VIEWER_PORT,
        metavar="W",
        help=f"HTTP port of the web viewer (default {DEFAULT_WEB_VIEWER_PORT}; 0: any free port)",
    )
    p.set_defaults(func=_cmd_view)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``odin-sim``: the exit status (0 ok, 1 a run failed, 2 usage).

    ``argv`` None is the console command (its arguments from ``sys.argv``): once the command is
    done, the process ends with the status (``runs.stopping.end_process``: output flushed, exit
    handlers run, no interpreter teardown). With ``argv`` given, the status is returned.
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
    except _RunFailedError as exc:
        if not exc.has_traceback:
            print(f"{PROG}: error: {exc.detail}; no output was written", file=sys.stderr)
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
