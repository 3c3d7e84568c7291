"""Tuning files: which gains of which controller to tune, on what, against which objectives.

A tuning is a TOML file (shipped ones in ``runs/tuning/<name>.toml``)::

    description = "one line"                  # optional
    scenario = "paper-constant"               # shipped name or path (relative: to this file)
    controller = "region_stsmc"               # registered name or path/to/file.py:NAME
    seeds = [1, 2]                            # scenario seeds each trial is run on
    aggregate = "mean"                        # over the seeds: "mean" or "worst"
    trials = 24                               # trial budget (failed trials count) [-]
    batch = 4                                 # trials asked, run and told together [-]
    sampler = "nsga2"                         # "nsga2" (NSGA-II) or "tpe"
    seed = 0                                  # sampler seed [-]
    choose = "force_rms_N"                    # best.toml: the feasible trial best in this
                                              # objective (default: the first objective)
    [set]                                     # scenario overrides, the keys of --set
    velocity_feedback = "water"
    [gains]                                   # any field of the controller's gains
    K = { low = 0.1, high = 10.0, scale = "log" }
    kappa = { low = 1.0, high = 30.0 }        # scale "linear" (default)
    [objectives]                              # metrics of metrics.json (window figures;
    force_rms_N = "minimize"                  # whole_run.<name> for the whole run)
    inside_region_fraction = "maximize"
    [constraints]                             # optional: a metric <= or >= a bound
    max_excess_m = { le = 0.02 }

Every mistake is a :class:`TuningError`, one line naming the file, the field and the
expectation (exit 2). The scenario is loaded with the overrides and each gain at both ends of
its range, so a value the scenario or the controller rejects fails here, before any run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from odin_sim.common.limits import over_limit
from odin_sim.common.validation import describe, is_real
from odin_sim.control.registry import load_controller
from odin_sim.runs.config.overrides import override_table
from odin_sim.runs.config.scenario import ScenarioError, load_scenario
from odin_sim.runs.config.shipped import SCENARIOS, TUNINGS
from odin_sim.runs.config.toml import ErrorFactory, InputFileError, Table, read_file, toml_value
from odin_sim.runs.errors import is_file

TUNING_DIR: Path = TUNINGS.folder
"""Folder of the shipped tuning files (package data ``runs/tuning/*.toml``)."""

_TOP_KEYS = (
    "description", "scenario", "controller", "seeds", "aggregate", "trials", "batch",
    "sampler", "seed", "choose", "set", "gains", "objectives", "constraints",
)  # fmt: skip
SAMPLERS = ("nsga2", "tpe")
AGGREGATES = ("mean", "worst")
DIRECTIONS = ("minimize", "maximize")
METRICS = (
    "max_error_m", "max_axis_error_m", "max_excess_m", "mean_error_m", "rms_error_m",
    "force_norm_N", "moment_norm_Nm", "force_rms_N", "moment_rms_Nm", "force_integral_Ns",
    "moment_integral_Nms", "chattering", "chattering_command", "thruster_effort",
    "thruster_effort_sq", "inside_region_fraction", "settling_time_s", "recovery_time_s",
    "convergence_time_s",
)  # fmt: skip
"""Numeric metrics of ``metrics.json`` a tuning may name (``whole_run.<name>`` too)."""


RESERVED_KEYS = {"seed": "is set by the tuning from 'seeds' (expected another scenario key)"}


class TuningError(InputFileError):
    """A tuning file is wrong: ``<file>: <field>: <expectation>``."""


@dataclass(frozen=True)
class Gain:
    """One tuned gain: a field of the controller's gains dataclass.

    Attributes
    ----------
    name : str
        The field's name (e.g. ``K``).
    low, high : float
        The search range, in the gain's unit.
    log : bool
        Whether it is searched on a log scale.
    """

    name: str
    low: float
    high: float
    log: bool

    def override_key(self, controller: str) -> str:
        """The ``--set`` key of this gain.

        Parameters
        ----------
        controller : str
            The controller's registered name.

        Returns
        -------
        str
            ``controllers.<controller>.<name>``.
        """
        return f"controllers.{controller}.{self.name}"


@dataclass(frozen=True)
class Bound:
    """A constraint: ``metric <= value`` (le) or ``metric >= value`` (ge).

    Attributes
    ----------
    metric : str
        A metric of metrics.json (``whole_run.<name>`` for the whole run's).
    op : str
        ``"le"`` or ``"ge"``.
    value : float
        The bound, in the metric's unit.
    """

    metric: str
    op: str
    value: float

    def violation(self, x: float) -> float:
        """Optuna's constraint value: <= 0 when met [the metric's unit].

        Parameters
        ----------
        x : float
            The trial's value of the metric.

        Returns
        -------
        float
            x − value (le) or value − x (ge).
        """
        return x - self.value if self.op == "le" else self.value - x


@dataclass(frozen=True)
class Tuning:
    """A validated tuning file.

    Attributes
    ----------
    name : str
        The file's stem.
    source : Path
        The file.
    description : str
        Its one-line description ("" if none).
    scenario : str
        Shipped name or absolute path.
    controller : str
        As given (a name or a ``path/to/file.py:NAME`` spec).
    controller_name : str
        The controller's registered name (its ``[controllers.<name>]`` table).
    seeds : tuple[int, ...]
        The scenario seeds each trial runs on.
    aggregate : str
        ``"mean"`` or ``"worst"`` over the seeds.
    trials : int
        The trial budget [-].
    batch : int
        Trials asked, run and told together [-].
    sampler : str
        ``"nsga2"`` or ``"tpe"``.
    seed : int
        The sampler's seed [-].
    choose : str
        The objective that picks best.toml's trial.
    fixed : Mapping[str, object]
        ``[set]``: scenario overrides.
    gains : tuple[Gain, ...]
        The tuned gains.
    objectives : Mapping[str, str]
        Metric to ``"minimize"`` or ``"maximize"``.
    constraints : tuple[Bound, ...]
        The constraints.
    sha256 : str
        Of the file's bytes.
    """

    name: str
    source: Path
    description: str
    scenario: str
    controller: str
    controller_name: str
    seeds: tuple[int, ...]
    aggregate: str
    trials: int
    batch: int
    sampler: str
    seed: int
    choose: str
    fixed: Mapping[str, object]
    gains: tuple[Gain, ...]
    objectives: Mapping[str, str]
    constraints: tuple[Bound, ...]
    sha256: str

    def gain_overrides(self, params: Mapping[str, float]) -> list[str]:
        """``--set`` strings of a trial's gains.

        Parameters
        ----------
        params : Mapping[str, float]
            The trial's value of each gain, by name, in the gain's unit.

        Returns
        -------
        list[str]
            ``controllers.<name>.<gain>=<value>``, in the order of ``gains``.
        """
        return [
            f"{g.override_key(self.controller_name)}={float(params[g.name])!r}" for g in self.gains
        ]

    def base_overrides(self) -> list[str]:
        """``--set`` strings of the tuning's ``[set]``.

        Returns
        -------
        list[str]
            ``key=<TOML literal>``, in file order.
        """
        return [f"{k}={toml_value(v)}" for k, v in self.fixed.items()]


def tuning_names() -> tuple[str, ...]:
    """Names of the shipped tuning files, sorted.

    Returns
    -------
    tuple[str, ...]
        The stems of ``runs/tuning/*.toml``.
    """
    return TUNINGS.names()


def resolve_tuning(name_or_path: str | Path) -> Path:
    """The file of a shipped tuning name, or an existing file path (absolute)
    (``runs.config.shipped``'s rules).

    Parameters
    ----------
    name_or_path : str or Path
        A path (an existing file wins) or a shipped tuning's name.

    Returns
    -------
    Path
        The tuning file, absolute.

    Raises
    ------
    TuningError
        Neither a shipped name nor an existing file.
    """
    return TUNINGS.resolve(name_or_path, TuningError)


def _int(err, field: str, value: object, low: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        raise err(field, f"expected an integer >= {low}, got {describe(value)}")
    return value


def _number(err, field: str, value: object) -> float:
    if not is_real(value) or not math.isfinite(value):  # type: ignore[arg-type]
        raise err(field, f"expected a finite number, got {describe(value)}")
    return float(value)  # type: ignore[arg-type]


def check_budget(err, field: str, trials: int, seeds: int) -> None:
    """Refuse a trial budget past ``common.limits``: MAX_TUNING_TRIALS trials, MAX_RUNS runs
    (trials × seeds), before any study or cluster starts.

    Parameters
    ----------
    err : ErrorFactory
        The file's (or the command line's) ``err(field, reason)``, raised at ``field``.
    field : str
        What the message names (``trials``, ``--trials``).
    trials : int
        The trial budget [-].
    seeds : int
        Seeds per trial [-].
    """
    too_many = over_limit(trials, "MAX_TUNING_TRIALS", "trials")
    if too_many is None:
        too_many = over_limit(
            trials * seeds, "MAX_RUNS", "runs", f"{trials} trials × {seeds} seeds"
        )
    if too_many:
        raise err(field, too_many)


def _metric(err, field: str, name: object) -> str:
    base = (
        name[len("whole_run.") :]
        if isinstance(name, str) and name.startswith("whole_run.")
        else name
    )
    if base not in METRICS:
        raise err(field, f"expected a metric of metrics.json ({', '.join(METRICS)}), got {name!r}")
    return str(name)


def _gains(err, table: object, gain_fields: tuple[str, ...]) -> tuple[Gain, ...]:
    if not isinstance(table, dict) or not table:
        raise err("gains", "expected a table of gain = { low, high, scale }")
    out = []
    for name, spec in table.items():
        field = f"gains.{name}"
        if name not in gain_fields:
            raise err(field, f"not a gain of the controller (its gains: {', '.join(gain_fields)})")
        if not isinstance(spec, dict) or set(spec) - {"low", "high", "scale"}:
            raise err(field, 'expected { low = number, high = number, scale = "log"|"linear" }')
        if "low" not in spec or "high" not in spec:
            raise err(field, "expected low and high (the bounds)")
        low, high = (
            _number(err, f"{field}.low", spec["low"]),
            _number(err, f"{field}.high", spec["high"]),
        )
        scale = spec.get("scale", "linear")
        if scale not in ("log", "linear"):
            raise err(f"{field}.scale", f'expected "log" or "linear", got {scale!r}')
        if not low < high:
            raise err(field, f"expected low < high, got [{low}, {high}]")
        if scale == "log" and low <= 0:
            raise err(f"{field}.low", f"expected > 0 on a log scale, got {low}")
        out.append(Gain(name, low, high, scale == "log"))
    return tuple(out)


def _constraints(err, table: object) -> tuple[Bound, ...]:
    if not isinstance(table, dict):
        raise err("constraints", "expected a table of metric = { le = number } or { ge = number }")
    out = []
    for name, spec in table.items():
        field = f"constraints.{name}"
        _metric(err, field, name)
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in ("le", "ge"):
            raise err(field, "expected { le = number } or { ge = number }")
        op, value = next(iter(spec.items()))
        out.append(Bound(name, op, _number(err, f"{field}.{op}", value)))
    return tuple(out)


def _controller(top: Table, source: Path):
    """``controller``: a registered name, or ``file.py:NAME`` (relative: to the tuning file)."""
    spec = top.get("controller")
    if not isinstance(spec, str) or not spec:
        raise top.error("controller", f"expected a controller name, got {spec!r}")
    if spec.endswith(".py") or ".py:" in spec:
        path = Path(spec.partition(":")[0])
        if not path.is_absolute() and is_file(source.parent / path):
            spec = str((source.parent / path).resolve()) + spec[len(spec.partition(":")[0]) :]
    try:
        return spec, load_controller(spec)
    except Exception as exc:  # ControllerError and what a plug-in raises: one line
        raise top.error("controller", str(exc).splitlines()[0]) from None


def _seeds(value: object, err: ErrorFactory) -> tuple[int, ...]:
    if not isinstance(value, list) or not value:
        raise err("seeds", f"expected a non-empty list of integers >= 0, got {value!r}")
    for s in value:
        _int(err, "seeds", s, 0)
    if len(set(value)) != len(value):
        raise err("seeds", f"expected each seed once, got {value!r}")
    return tuple(value)


def _objectives(table: object, err: ErrorFactory) -> dict[str, str]:
    if not isinstance(table, dict) or not table:
        raise err("objectives", 'expected a table of metric = "minimize" | "maximize"')
    objectives: dict[str, str] = {}
    for name, direction in table.items():
        _metric(err, f"objectives.{name}", name)
        if direction not in DIRECTIONS:
            raise err(f"objectives.{name}", f'expected "minimize" or "maximize", got {direction!r}')
        objectives[name] = direction
    return objectives


def load_tuning(name_or_path: str | Path, *, check_scenario: bool = True) -> Tuning:
    """Read and validate a tuning file (see the module docstring).

    Parameters
    ----------
    name_or_path : str or Path
        A shipped tuning name (``runs/tuning/<name>.toml``) or a TOML file.
    check_scenario : bool
        Also load the scenario with each end of the gains' ranges, so that a value the
        scenario or the controller rejects fails now.

    Returns
    -------
    Tuning
        The validated tuning.

    Raises
    ------
    TuningError : one line naming the file, the field and what was expected
    """
    source = resolve_tuning(name_or_path)

    def err(field: str | None, reason: str) -> TuningError:
        return TuningError(source, field, reason)

    raw, data = read_file(source, err)
    top = Table(err, raw)
    top.only(_TOP_KEYS)
    top.require(("scenario", "controller", "seeds", "trials", "gains", "objectives"))
    scenario = SCENARIOS.reference(top.get("scenario"), "scenario", source, err)
    fixed = override_table(raw.get("set", {}), err, RESERVED_KEYS)
    spec, controller = _controller(top, source)
    gain_fields = tuple(f.name for f in dataclasses.fields(controller.gains))
    seeds = _seeds(raw["seeds"], err)
    aggregate = top.choice("aggregate", AGGREGATES, "mean")
    sampler = top.choice("sampler", SAMPLERS, "nsga2")
    trials = top.integer("trials", ge=1)
    check_budget(err, "trials", trials, len(seeds))
    batch = top.integer("batch", 4, ge=2 if sampler == "nsga2" else 1)
    too_many = over_limit(batch, "MAX_TUNING_TRIALS", "trials per batch")
    if too_many:
        raise err("batch", too_many)
    seed = top.integer("seed", 0)
    gains = _gains(err, raw["gains"], gain_fields)
    objectives = _objectives(raw["objectives"], err)
    constraints = _constraints(err, raw.get("constraints", {}))
    choose = raw.get("choose", next(iter(objectives)))
    if choose not in objectives:
        raise err(
            "choose", f"expected one of the objectives ({', '.join(objectives)}), got {choose!r}"
        )
    description = top.string("description", "")
    for key in fixed:
        if any(key == g.override_key(controller.name) for g in gains):
            raise err(f"set.{key}", "set by the tuning itself (seeds, gains)")
    tuning = Tuning(
        name=source.stem, source=source, description=description, scenario=scenario,
        controller=spec, controller_name=controller.name, seeds=seeds,
        aggregate=aggregate, trials=trials, batch=batch, sampler=sampler, seed=seed,
        choose=choose, fixed=fixed, gains=gains, objectives=objectives,
        constraints=constraints, sha256=hashlib.sha256(data).hexdigest(),
    )  # fmt: skip
    if check_scenario:
        _check_scenario(tuning, err)
    return tuning


def _check_scenario(tuning: Tuning, err) -> None:
    """Load the scenario with each end of the gains' ranges: a rejected value fails now."""
    for end in ("low", "high"):
        params = {g.name: getattr(g, end) for g in tuning.gains}
        try:
            load_scenario(
                tuning.scenario, [*tuning.base_overrides(), *tuning.gain_overrides(params)]
            )
        except ScenarioError as exc:
            raise err(
                exc.field and f"scenario {exc.field}", f"{exc.reason} (gains at {end})"
            ) from None
