"""Campaign files: a validated study of many runs (controllers × seeds × grid × samples).

A campaign is a TOML file (shipped ones in ``runs/campaigns/<name>.toml``)::

    description = "one line"                 # optional
    scenario = "paper-constant"              # shipped name or path (relative: to this file);
                                             # a list of them is a grid axis named "scenario"
    controllers = ["stsmc", "region_stsmc"]  # registered controller names
    seeds = { start = 0, count = 50 }        # or a list of integers >= 0
    seed = 1                                 # campaign seed [-] (default 0)
    overrides = "best.toml"                  # optional: an overrides file (odin-sim tune's
                                             # best.toml), relative to this file; before [set]
    [set]                                    # fixed overrides, the keys of --set
    duration_s = 270.0
    [grid]                                   # every combination of these values
    velocity_feedback = ["water", "ground"]
    "current.window.ramp_s" = [1.0, 10.0]
    [sample]                                 # n Latin-hypercube draws per seed, × the grid
    n = 20
    "current.velocity_mps" = { uniform = [[-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]] }

Keys are the keys of ``--set`` (``runs.config.scenario``), entries of ``[[faults]]`` too:
``"faults.0.thruster" = [1, 2, 3]``, ``"faults.0.at_s" = [60.0, 150.0]``,
``"thrusters.allocator" = ["pseudo_inverse", "box_qp"]``. A grid axis of numbers is a float
column unless every value is an integer (then integers: a thruster's number).

Sampled distributions: ``uniform = [lo, hi]`` (numbers or equal-length arrays, each
component one dimension of the hypercube), ``direction = S`` (a 3-vector of norm S [its
unit], direction uniform on the sphere: 2 dimensions), ``speed = [lo, hi]`` (a 3-vector of
norm uniform in [lo, hi], direction uniform: 3 dimensions). ``only = ["scenario", ...]``
restricts a sampled key to some scenarios (the column is null elsewhere; a combination with
no sampled key that applies has one draw, not n).

Randomness (numpy ``SeedSequence``, so nothing depends on the order runs finish in): the
scenario seed of a run (it seeds noise currents) is drawn from (campaign seed, the run's seed
value, 0); the Latin hypercube of a seed value from (campaign seed, seed value, 1). Every
controller and grid combination of one seed value therefore sees the same current
realization and the same sampled values: comparisons between them are paired (common random
numbers).

Every mistake is a :class:`CampaignError`: one line naming the file, the field and the
expectation. Each grid combination is also loaded as a scenario (with the sampled keys at
both ends of their range), so that a value the scenario rejects fails here, before any run.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from odin_sim.common.limits import over_limit
from odin_sim.common.validation import describe, is_real
from odin_sim.control.registry import check_name
from odin_sim.runs.config.overrides import (
    OverridesFileError,
    check_override_key,
    override_table,
    read_overrides_file,
)
from odin_sim.runs.config.scenario import (
    ScenarioError,
    dotted_key,
    load_scenario,
    parse_override,
    resolve_scenario,
)
from odin_sim.runs.config.shipped import CAMPAIGNS, SCENARIOS
from odin_sim.runs.config.toml import (
    ErrorFactory,
    InputFileError,
    Table,
    flatten,
    read_file,
    toml_value,
)
from odin_sim.runs.errors import expand_user

__all__ = [
    "CAMPAIGN_DIR",
    "Campaign",
    "CampaignError",
    "Distribution",
    "Task",
    "campaign_names",
    "derived_seed",
    "load_campaign",
    "resolve_campaign",
    "toml_value",
]

CAMPAIGN_DIR: Path = CAMPAIGNS.folder
"""Folder of the shipped campaign files (package data ``runs/campaigns/*.toml``)."""

DISTRIBUTIONS = ("uniform", "direction", "speed")
_SET_PREFIX = re.compile(r"^--set '[^']*': ")  # the loader quotes the override; we name the key
RESERVED_KEYS = {"seed": "is set by the campaign from 'seeds' (expected another scenario key)"}
_TOP_KEYS = (
    "description",
    "scenario",
    "controllers",
    "seeds",
    "seed",
    "overrides",
    "set",
    "grid",
    "sample",
)


class CampaignError(InputFileError):
    """A campaign file is wrong: ``str()`` is one line, file: field: expectation."""


@dataclass(frozen=True)
class Distribution:
    """One sampled key: its kind, bounds, dimension in the hypercube, and scenario filter.

    Attributes
    ----------
    kind : str
        ``"uniform"``, ``"direction"`` or ``"speed"`` (module docstring).
    low, high : tuple[float, ...]
        The range's ends, in the key's unit: per component (uniform); the norm's (speed);
        the norm S in both (direction).
    only : tuple[str, ...] or None
        The scenarios the key applies to (names or file stems); None: all.
    vector : bool
        Whether the value is an array (else a number).
    """

    kind: str
    low: tuple[float, ...]
    high: tuple[float, ...]
    only: tuple[str, ...] | None
    vector: bool

    @property
    def dims(self) -> int:
        """Dimensions of the unit hypercube this distribution consumes."""
        return {"uniform": len(self.low), "direction": 2, "speed": 3}[self.kind]

    def value(self, u: np.ndarray) -> float | list[float]:
        """The sampled value for hypercube coordinates ``u`` in [0, 1)^dims.

        Parameters
        ----------
        u : numpy.ndarray
            (dims,) coordinates in [0, 1).

        Returns
        -------
        float or list[float]
            A number, or an array (three components for direction and speed), in the key's
            unit.
        """
        lo, hi = np.asarray(self.low), np.asarray(self.high)
        if self.kind == "uniform":
            x = lo + u * (hi - lo)
            return [float(v) for v in x] if self.vector else float(x[0])
        u = [float(v) for v in u]
        if self.kind == "direction":
            norm, angles = float(lo[0]), u
        else:
            norm, angles = float(lo[0] + u[0] * (hi[0] - lo[0])), u[1:]
        cos_polar = 1.0 - 2.0 * angles[0]  # uniform on the sphere: cos θ uniform in [-1, 1]
        azimuth = 2.0 * math.pi * angles[1]
        sin_polar = math.sqrt(max(0.0, 1.0 - cos_polar**2))
        unit = (sin_polar * math.cos(azimuth), sin_polar * math.sin(azimuth), cos_polar)
        return [float(norm * c) for c in unit]

    def extremes(self) -> list[float | list[float]]:
        """Representative values for validation: both ends of the range.

        Returns
        -------
        list[float or list[float]]
            The values at u = 0 and at u just below 1.
        """
        dims = self.dims
        return [self.value(np.zeros(dims)), self.value(np.full(dims, 1.0 - 1e-12))]


@dataclass(frozen=True)
class Task:
    """One run of the campaign: what a worker needs, and the row's key columns.

    Attributes
    ----------
    index : int
        Position in the campaign's order [-].
    key : str
        Canonical run key, unique in the campaign.
    scenario : str
        Shipped scenario name or absolute path.
    controller : str
        A registered controller name.
    overrides : tuple[str, ...]
        ``dotted.key=value`` strings, as ``--set`` takes them.
    columns : Mapping[str, object]
        Controller, seed, run_seed, grid and sample values.
    """

    index: int
    key: str
    scenario: str
    controller: str
    overrides: tuple[str, ...]
    columns: Mapping[str, object]


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file.

    Attributes
    ----------
    name : str
        The campaign's name (the file's stem).
    source : Path
        The file.
    description : str
        Its one-line description ("" if none).
    scenarios : tuple[str, ...]
        Shipped names or absolute paths.
    controllers : tuple[str, ...]
        Registered controller names.
    seeds : tuple[int, ...]
        The seed values [-].
    seed : int
        The campaign seed [-].
    fixed : Mapping[str, object]
        ``[set]`` (after the overrides file's values).
    grid : Mapping[str, tuple[object, ...]]
        ``[grid]`` (and ``"scenario"`` when several).
    samples : Mapping[str, Distribution]
        ``[sample]``.
    n_samples : int
        Latin-hypercube draws per seed value.
    sha256 : str
        Of the campaign file's bytes.
    scenario_sha256 : Mapping[str, str]
        Per scenario file.
    """

    name: str
    source: Path
    description: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    seeds: tuple[int, ...]
    seed: int
    fixed: Mapping[str, object]
    grid: Mapping[str, tuple[object, ...]]
    samples: Mapping[str, Distribution]
    n_samples: int
    sha256: str
    scenario_sha256: Mapping[str, str] = field(default_factory=dict)

    @property
    def grid_keys(self) -> tuple[str, ...]:
        """The grid's keys, in file order."""
        return tuple(self.grid)

    @property
    def sample_keys(self) -> tuple[str, ...]:
        """The sampled keys, in file order."""
        return tuple(self.samples)

    def combinations(self) -> list[dict[str, object]]:
        """Every grid combination, in file order (the last key varies fastest); at most
        ``common.limits.MAX_GRID_COMBINATIONS`` for a loaded campaign.

        Returns
        -------
        list[dict[str, object]]
            One ``{key: value}`` per combination ([{}] for no grid).
        """
        keys = list(self.grid)
        return [
            dict(zip(keys, values, strict=True))
            for values in itertools.product(*(self.grid[k] for k in keys))
        ]

    def applicable(self, scenario: str) -> list[str]:
        """The sampled keys that apply to ``scenario``.

        Parameters
        ----------
        scenario : str
            A shipped name or a path (its stem is matched against ``only``).

        Returns
        -------
        list[str]
            The keys, in file order.
        """
        return [k for k, d in self.samples.items() if d.only is None or _label(scenario) in d.only]

    def size(self) -> int:
        """Number of runs [-] (:meth:`run_count`: the length of :meth:`tasks`).

        Returns
        -------
        int
            :meth:`run_count`.
        """
        return self.run_count()

    def run_count(self) -> int:
        """Number of runs [-], counted without making them: controllers × seeds × (for each
        grid combination, n_samples if a sampled key applies to its scenario, else 1).

        Returns
        -------
        int
            The count [-].
        """
        per_seed = 0
        for combo in self.combinations():
            scenario = str(combo.get("scenario", self.scenarios[0]))
            per_seed += self.n_samples if self.applicable(scenario) else 1
        return len(self.controllers) * len(self.seeds) * per_seed

    def grid_size(self) -> int:
        """Number of grid combinations [-] (the product of the axes' lengths).

        Returns
        -------
        int
            The count (1 for no grid).
        """
        return math.prod(len(values) for values in self.grid.values())

    def tasks(self) -> Iterator[Task]:
        """Every run, lazily, in the campaign's order (controller, seed, grid, sample).

        Yields
        ------
        Task
            The next run, ``index`` 0, 1, ….
        """
        designs = {s: self.design(s) for s in self.seeds} if self.samples else {}
        combos = self.combinations()
        index = 0
        for controller in self.controllers:
            for s in self.seeds:
                run_seed = derived_seed(self.seed, s)
                for combo in combos:
                    scenario = str(combo.get("scenario", self.scenarios[0]))
                    keys = self.applicable(scenario)
                    for j in range(self.n_samples if keys else 1):
                        drawn = self.draw(designs[s][j], keys) if keys else {}
                        yield self._task(index, controller, s, run_seed, combo, j, drawn)
                        index += 1

    def design(self, seed_value: int) -> np.ndarray:
        """The Latin hypercube of one seed value: (n_samples, dims) in [0, 1).

        Parameters
        ----------
        seed_value : int
            One of ``seeds``: the design is drawn from (campaign seed, seed value, 1).

        Returns
        -------
        numpy.ndarray
            (n_samples, dims) coordinates, dims the distributions' dimensions summed.
        """
        from scipy.stats import qmc

        dims = sum(d.dims for d in self.samples.values())
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(seed_value, 1)))
        return qmc.LatinHypercube(d=dims, rng=rng).random(self.n_samples)

    def draw(self, u: np.ndarray, keys: Sequence[str]) -> dict[str, object]:
        """Sampled values of ``keys`` from one row of the design.

        Parameters
        ----------
        u : numpy.ndarray
            (dims,) one row of :meth:`design`.
        keys : Sequence[str]
            The sampled keys that apply (each distribution keeps its columns whether or not
            it applies).

        Returns
        -------
        dict[str, object]
            Key to value, in the key's unit.
        """
        values, start = {}, 0
        for key, dist in self.samples.items():
            if key in keys:
                values[key] = dist.value(u[start : start + dist.dims])
            start += dist.dims
        return values

    def _task(
        self,
        index: int,
        controller: str,
        s: int,
        run_seed: int,
        combo: Mapping,
        j: int,
        drawn: Mapping[str, object],
    ) -> Task:
        scenario = str(combo.get("scenario", self.scenarios[0]))
        settings = {**self.fixed, **{k: v for k, v in combo.items() if k != "scenario"}, **drawn}
        overrides = tuple(f"{k}={toml_value(v)}" for k, v in settings.items())
        overrides += (f"seed={run_seed}",)
        grid_part = ",".join(f"{k}={toml_value(_label_value(k, v))}" for k, v in combo.items())
        key = f"{controller}|seed={s}|{grid_part}|sample={j if drawn else '-'}"
        columns: dict[str, object] = {"controller": controller, "seed": s, "run_seed": run_seed}
        for k, v in combo.items():
            columns[k] = _label_value(k, v)
        for k in self.samples:
            columns[k] = drawn.get(k)
        columns["sample"] = j if drawn else None
        return Task(index, key, scenario, controller, overrides, columns)


def derived_seed(campaign_seed: int, seed_value: int) -> int:
    """The scenario seed of the runs of one seed value (uint32 from SeedSequence) [-].

    Parameters
    ----------
    campaign_seed : int
        The campaign's ``seed``.
    seed_value : int
        One of its ``seeds``.

    Returns
    -------
    int
        The first uint32 of ``SeedSequence(campaign_seed, spawn_key=(seed_value, 0))``.
    """
    sequence = np.random.SeedSequence(campaign_seed, spawn_key=(seed_value, 0))
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def _label(scenario: str) -> str:
    """A scenario's name as columns and ``only`` show it: a shipped name, or a file's stem."""
    return Path(scenario).stem if scenario.endswith(".toml") else scenario


def _label_value(key: str, value: object) -> object:
    return _label(str(value)) if key == "scenario" else value


# --------------------------------------------------------------------------- reading


def campaign_names() -> tuple[str, ...]:
    """Names of the shipped campaigns, sorted.

    Returns
    -------
    tuple[str, ...]
        The stems of ``runs/campaigns/*.toml``.
    """
    return CAMPAIGNS.names()


def resolve_campaign(name_or_path: str | Path) -> Path:
    """The file of a shipped campaign name or an existing path (absolute)
    (``runs.config.shipped``'s rules).

    Parameters
    ----------
    name_or_path : str or Path
        A path (an existing file wins) or a shipped campaign's name.

    Returns
    -------
    Path
        The campaign file, absolute.

    Raises
    ------
    CampaignError
        Neither a shipped name nor an existing file.
    """
    return CAMPAIGNS.resolve(name_or_path, CampaignError)


def _value_kind(v: object) -> str | None:
    """The column type a grid value makes: number, string, boolean or vector; None: invalid."""
    if isinstance(v, bool):
        return "boolean"
    if is_real(v):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list) and v and all(is_real(x) for x in v):
        return f"vector{len(v)}"
    return None


def _normalized(v: object, integers: bool = False) -> object:
    """Numbers as floats (one column type), or as ints when the whole axis is integers (a
    thruster's number, ``faults.0.thruster``, must stay one); vectors as lists of floats."""
    if is_real(v):
        return int(v) if integers else float(v)  # type: ignore[arg-type]
    if isinstance(v, list):
        return [float(x) for x in v]
    return v


def _scenarios(top: Table, source: Path) -> tuple[str, ...]:
    """``scenario``: one shipped name or path, or a non-empty list of them (a grid axis)."""
    value = top.get("scenario")
    if not isinstance(value, list):
        return (SCENARIOS.reference(value, "scenario", source, top.error),)
    if not value:
        raise top.error("scenario", "expected a scenario or a non-empty list of them")
    scenarios = tuple(
        SCENARIOS.reference(v, f"scenario[{i}]", source, top.error) for i, v in enumerate(value)
    )
    if len({_label(s) for s in scenarios}) != len(scenarios):
        raise top.error("scenario", f"expected each scenario once, got {value!r}")
    return scenarios


def _controllers(value: object, error: ErrorFactory) -> tuple[str, ...]:
    """``controllers``: a non-empty list of registered controller names, each once."""
    if not isinstance(value, list) or not value:
        raise error(
            "controllers", f"expected a non-empty list of controller names, got {describe(value)}"
        )
    for name in value:
        if not isinstance(name, str):
            raise error("controllers", f"expected controller names, got {describe(name)}")
        try:
            check_name(name)
        except ValueError as exc:
            raise error("controllers", str(exc).removeprefix("controller: ")) from None
    if len(set(value)) != len(value):
        raise error("controllers", f"expected each controller once, got {value!r}")
    return tuple(value)


def _is_seed(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _seeds(value: object, n_controllers: int, error: ErrorFactory) -> tuple[int, ...]:
    """``seeds``: ``{ start, count }`` (refused past MAX_RUNS before the seeds are made) or a
    non-empty list of integers >= 0, each once."""
    if isinstance(value, dict):
        if set(value) != {"start", "count"}:
            raise error(
                "seeds", f"expected {{ start = N, count = M }} or a list, got keys {sorted(value)}"
            )
        start, count = value["start"], value["count"]
        if not _is_seed(start):
            raise error("seeds.start", f"expected an integer >= 0, got {describe(start)}")
        if not _is_seed(count) or count < 1:
            raise error("seeds.count", f"expected an integer >= 1, got {describe(count)}")
        # each seed is at least one run per controller
        too_many = over_limit(
            n_controllers * count,
            "MAX_RUNS",
            "runs",
            f"{n_controllers} controllers × {count} seeds × at least 1 run per seed",
        )
        if too_many:
            raise error("seeds.count", too_many)
        return tuple(range(start, start + count))
    if not isinstance(value, list) or not value or not all(_is_seed(v) for v in value):
        raise error(
            "seeds",
            f"expected {{ start = N, count = M }} or a non-empty list "
            f"of integers >= 0, got {describe(value)}",
        )
    if len(set(value)) != len(value):
        raise error("seeds", f"expected each seed once, got {value!r}")
    return tuple(value)


def _overrides_file(value: object, source: Path, error: ErrorFactory) -> dict[str, object]:
    """``overrides = "file.toml"`` (relative: to the campaign file), applied before ``[set]``."""
    if value is None:
        return {}
    if not isinstance(value, str) or not value:
        raise error("overrides", f"expected a TOML file path, got {describe(value)}")
    path = expand_user(Path(value))
    path = path if path.is_absolute() else source.parent / path
    try:
        texts = read_overrides_file(path)
    except OverridesFileError as exc:  # the overrides file's own line, after ours
        raise error("overrides", str(exc)) from None
    return override_table(
        {".".join(k): v for k, v in map(parse_override, texts)}, error, RESERVED_KEYS
    )


def _grid(table: object, error: ErrorFactory) -> dict[str, tuple[object, ...]]:
    """``[grid]``: per scenario key, a non-empty list of distinct values of one type."""
    if not isinstance(table, dict):
        raise error("grid", f"expected a table of value lists, got {describe(table)}")
    grid: dict[str, tuple[object, ...]] = {}
    for key, values in flatten(table).items():
        check_override_key("grid", key, error, RESERVED_KEYS)
        if key == "scenario":
            raise error(
                "grid.scenario",
                "expected the scenarios in the top-level 'scenario' (a list of them is the grid "
                "axis)",
            )
        if not isinstance(values, list) or not values:
            raise error(
                f"grid.{key}", f"expected a non-empty list of values, got {describe(values)}"
            )
        kinds = {_value_kind(v) for v in values}
        if None in kinds or len(kinds) != 1:
            raise error(
                f"grid.{key}",
                "expected values of one type (numbers, strings, "
                f"booleans or equal-length number arrays), got {values!r}",
            )
        integers = all(isinstance(v, int) and not isinstance(v, bool) for v in values)
        normalized = tuple(_normalized(v, integers) for v in values)
        if len({toml_value(v) for v in normalized}) != len(normalized):
            raise error(f"grid.{key}", f"expected each value once, got {values!r}")
        grid[key] = normalized
    return grid


def _sample(
    table: object, labels: Sequence[str], error: ErrorFactory
) -> tuple[int, dict[str, Distribution]]:
    """``[sample]``: n (draws per seed) and the sampled keys' distributions."""
    if not isinstance(table, dict):
        raise error("sample", f"expected a table, got {describe(table)}")

    def is_leaf(v: dict) -> bool:  # a distribution holds no table
        return not any(isinstance(x, dict) for x in v.values())

    flat = flatten({k: v for k, v in table.items() if k != "n"}, leaf=is_leaf)
    n = table.get("n")
    if flat and (not isinstance(n, int) or isinstance(n, bool) or n < 1):
        raise error(
            "sample.n",
            f"expected an integer >= 1 (draws per seed), got "
            f"{describe(n) if 'n' in table else 'nothing (required)'}",
        )
    if not flat and "n" in table:
        raise error("sample", "expected at least one sampled key beside n")
    samples = {}
    for key, spec in flat.items():
        check_override_key("sample", key, error, RESERVED_KEYS)
        samples[key] = _distribution(f"sample.{key}", spec, labels, error)
    return (int(n) if flat else 1), samples


def _distribution(
    field: str, spec: object, labels: Sequence[str], error: ErrorFactory
) -> Distribution:
    """One sampled key: exactly one of uniform, direction, speed, and optionally ``only``."""
    if not isinstance(spec, dict):
        raise error(
            field,
            f"expected {{ uniform = [lo, hi] }}, {{ direction = S }} or "
            f"{{ speed = [lo, hi] }}, got {describe(spec)}",
        )
    kinds = [k for k in DISTRIBUTIONS if k in spec]
    unknown = sorted(set(spec) - {*DISTRIBUTIONS, "only"})
    if len(kinds) != 1 or unknown:
        raise error(
            field,
            f"expected exactly one of {', '.join(DISTRIBUTIONS)} (and "
            f"optionally only), got keys {sorted(spec)}",
        )
    kind, arg = kinds[0], spec[kinds[0]]
    only = _only(f"{field}.only", spec.get("only"), labels, error)
    where = f"{field}.{kind}"
    if kind == "direction":
        if not is_real(arg) or not math.isfinite(arg) or arg < 0:
            raise error(where, f"expected a norm >= 0, got {describe(arg)}")
        return Distribution(kind, (float(arg),), (float(arg),), only, True)
    lo, hi, vector = _range(where, arg, kind == "speed", error)
    return Distribution(kind, lo, hi, only, vector)


def _only(
    field: str, only: object, labels: Sequence[str], error: ErrorFactory
) -> tuple[str, ...] | None:
    """A distribution's ``only``: scenarios of this campaign (None: every scenario)."""
    if only is None:
        return None
    if not isinstance(only, list) or not all(isinstance(s, str) for s in only) or not only:
        raise error(field, f"expected a list of scenario names, got {describe(only)}")
    missing = [s for s in only if s not in labels]
    if missing:
        raise error(
            field, f"expected scenarios of this campaign ({', '.join(labels)}), got {missing[0]!r}"
        )
    return tuple(only)


def _range(
    where: str, arg: object, speed: bool, error: ErrorFactory
) -> tuple[tuple[float, ...], tuple[float, ...], bool]:
    """``[lo, hi]`` of a uniform or speed distribution: (lo, hi, whether a vector)."""
    if not isinstance(arg, list) or len(arg) != 2:
        raise error(where, f"expected [lo, hi], got {describe(arg)}")
    lo, hi = arg
    if speed or is_real(lo):
        if not (is_real(lo) and is_real(hi)):
            raise error(where, f"expected two numbers [lo, hi], got {arg!r}")
        lo_t, hi_t, vector = (float(lo),), (float(hi),), speed
    else:
        ok = (
            isinstance(lo, list)
            and isinstance(hi, list)
            and len(lo) == len(hi) >= 1
            and all(is_real(v) for v in [*lo, *hi])
        )
        if not ok:
            raise error(
                where,
                f"expected two numbers or two equal-length number arrays [lo, hi], got {arg!r}",
            )
        lo_t, hi_t, vector = tuple(map(float, lo)), tuple(map(float, hi)), True
    if not all(math.isfinite(v) for v in (*lo_t, *hi_t)):
        raise error(where, f"expected finite bounds, got {arg!r}")
    if any(a > b for a, b in zip(lo_t, hi_t, strict=True)):
        raise error(where, f"expected lo <= hi, got {arg!r}")
    if speed and lo_t[0] < 0:
        raise error(where, f"expected speeds >= 0, got {arg!r}")
    return lo_t, hi_t, vector


def _one_section_each(error: ErrorFactory, **sections: Mapping[str, object]) -> None:
    """Refuse a key set in two of [set], [grid] and [sample]."""
    for (a, keys_a), (b, keys_b) in itertools.combinations(sections.items(), 2):
        both = sorted(set(keys_a) & set(keys_b))
        if both:
            raise error(f"{b}.{both[0]}", f"expected a key in one section only (also in [{a}])")


def load_campaign(name_or_path: str | Path, *, check_scenarios: bool = True) -> Campaign:
    """Read and validate a campaign file.

    Parameters
    ----------
    name_or_path : a shipped campaign name (``runs/campaigns/<name>.toml``) or a TOML file
    check_scenarios : also load every grid combination as a scenario (with the sampled keys at
        both ends of their ranges), so that values the scenario rejects fail now

    Returns
    -------
    Campaign
        The validated campaign, with the SHA-256 of its file and of its scenario files.

    Raises
    ------
    CampaignError : one line naming the file, the field and what was expected
    """
    source = resolve_campaign(name_or_path)

    def error(field: str | None, reason: str) -> CampaignError:
        return CampaignError(source, field, reason)

    raw, data = read_file(source, error)
    top = Table(error, raw)
    top.only(_TOP_KEYS)
    top.require(("scenario", "controllers", "seeds"))
    description = top.string("description", "")
    scenarios = _scenarios(top, source)
    controllers = _controllers(raw["controllers"], error)
    seeds = _seeds(raw["seeds"], len(controllers), error)
    seed = top.integer("seed", 0)
    fixed = {
        **_overrides_file(raw.get("overrides"), source, error),
        **override_table(raw.get("set", {}), error, RESERVED_KEYS),
    }
    grid = _grid(raw.get("grid", {}), error)
    n_samples, samples = _sample(raw.get("sample", {}), [_label(s) for s in scenarios], error)
    _one_section_each(error, set=fixed, grid=grid, sample=samples)
    if len(scenarios) > 1:
        grid = {"scenario": scenarios, **grid}
    _check_size(error, scenarios, len(controllers), len(seeds), grid, n_samples, samples)
    campaign = Campaign(
        name=source.stem,
        source=source,
        description=description,
        scenarios=scenarios,
        controllers=controllers,
        seeds=seeds,
        seed=seed,
        fixed=fixed,
        grid=grid,
        samples=samples,
        n_samples=n_samples,
        sha256=hashlib.sha256(data).hexdigest(),
        scenario_sha256={
            s: hashlib.sha256(resolve_scenario(s).read_bytes()).hexdigest() for s in scenarios
        },
    )
    if check_scenarios:
        _check_scenarios(campaign, error)
    return campaign


def _check_size(
    error: ErrorFactory,
    scenarios: Sequence[str],
    n_controllers: int,
    n_seeds: int,
    grid: Mapping[str, Sequence[object]],
    n_samples: int,
    samples: Mapping[str, Distribution],
) -> None:
    """Refuse a campaign past ``common.limits`` before a combination or a run is made: its grid
    product (MAX_GRID_COMBINATIONS) and its runs (MAX_RUNS), counted as
    :meth:`Campaign.run_count` counts them, without expanding either (``grid`` holds the
    scenario axis when there are several scenarios)."""
    combos = math.prod(len(v) for v in grid.values())
    axes = " × ".join(f"{len(v)} {k}" for k, v in grid.items()) or "1"
    too_many = over_limit(combos, "MAX_GRID_COMBINATIONS", "grid combinations", axes)
    if too_many:
        raise error("grid", too_many)
    per_scenario = combos // len(scenarios)  # the scenario axis, if any, is one of the grid's
    per_seed = 0
    for scenario in scenarios:
        applies = any(d.only is None or _label(scenario) in d.only for d in samples.values())
        per_seed += per_scenario * (n_samples if applies else 1)
    runs = n_controllers * n_seeds * per_seed
    formula = (
        f"{n_controllers} controllers × {n_seeds} seeds × {per_seed} runs per seed "
        f"({combos} grid combinations, {n_samples} samples where sampled)"
    )
    too_many = over_limit(runs, "MAX_RUNS", "runs", formula)
    if too_many:
        factors = {"controllers": n_controllers, "seeds": n_seeds, "grid": combos}
        if samples:
            factors["sample.n"] = n_samples
        raise error(max(factors, key=lambda k: factors[k]), too_many)


def _check_scenarios(campaign: Campaign, error: ErrorFactory) -> None:
    """Load every grid combination (sampled keys at both ends): a bad value fails before runs."""
    for combo in campaign.combinations():
        scenario = str(combo.get("scenario", campaign.scenarios[0]))
        keys = campaign.applicable(scenario)
        ends = [{k: campaign.samples[k].extremes()[i] for k in keys} for i in (0, 1)]
        for drawn in ends if keys else [{}]:
            grid = {k: v for k, v in combo.items() if k != "scenario"}
            settings = {**campaign.fixed, **grid, **drawn}
            overrides = [f"{k}={toml_value(v)}" for k, v in settings.items()]
            try:
                load_scenario(scenario, overrides)
            except ScenarioError as exc:
                # the scenario names an entry faults[0].at_s; the campaign's key is faults.0.at_s
                key = dotted_key(exc.field) if exc.field else None
                section = _section_of(key, campaign)
                field = f"{section}.{key}" if section else exc.field
                values = ", ".join(
                    f"{k}={toml_value(_label_value(k, v))}" for k, v in combo.items()
                )
                where = f" at {values}" if values else ""
                raise error(
                    field,
                    f"gives an invalid scenario{where}: "
                    f"{_SET_PREFIX.sub('', exc.reason).removesuffix(' (from --set)')} "
                    f"({_label(scenario)})",
                ) from None


def _section_of(field: str | None, campaign: Campaign) -> str | None:
    """Which campaign section set the scenario field (or one of its parent tables)."""
    if field is None:
        return None
    for section, keys in (
        ("sample", campaign.samples),
        ("grid", campaign.grid),
        ("set", campaign.fixed),
    ):
        for key in keys:
            if field == key or field.startswith(key + ".") or key.startswith(field + "."):
                return section
    return None
