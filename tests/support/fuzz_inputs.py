"""Hypothesis strategies for every input file and the CLI's argv, and the property each must hold.

The strategies are derived from the formats themselves, not from a hand list of keys:

- scenario keys: every key of the shipped scenarios (``runs/scenarios``), the fields of the
  types the loader builds (paths, regions, currents and the current's window; a ``_rad`` field
  is read as ``_deg``), the ``[sensing]`` dataclasses, ``MetricSettings``, the ``[[faults]]``
  keys of ``runs.config.faults`` and each registered controller's gain fields
  (``[controllers.<name>]`` and ``[controllers.common]``); the choices are the loader's own
  tuples (``PATH_KINDS``, ``REGION_SHAPES``, ``CURRENT_KINDS``, ...);
- campaign, tuning and overrides files: their loaders' key tables (``_TOP_KEYS``,
  ``DISTRIBUTIONS``, ``METRICS``, ``SAMPLERS``, ...) and the scenario keys above;
- the CLI: the argparse parser of ``odin-sim`` (``runs.cli.build_parser``), option by option.

Values are either plausible (of the example's type and shape, scaled) or hostile: wrong
types, NaN, ±inf, subnormal, huge and negative numbers, arrays of the wrong length or depth,
empty tables, strings where numbers go, unicode, very long values, and counts that would
allocate or loop without bound.

The property (:func:`scenario_outcome`, :func:`campaign_outcome`, ...): the input loads and
its dry run (``runs.loop.dry_run``) builds finite loop inputs; or it is refused with one
``ScenarioError``/``UserError`` line that starts with the file and says what was expected.
Each helper returns an :class:`Outcome`: what happened, and every breach of the property it
saw, for the caller to assert empty. Any other exception, or a NumPy warning, propagates (a
failure too). ``tests/runs/config/test_fuzz_inputs.py`` runs a fixed-seed profile;
``benchmarks/fuzz.py`` runs 10 000 cases per kind.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import re
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from hypothesis import strategies as st

from odin_sim.runs.config.scenario import SCENARIO_DIR
from odin_sim.runs.config.toml import toml_value
from odin_sim.runs.errors import MESSAGE_CHARS

__all__ = [
    "Accepted",
    "Outcome",
    "campaign_outcome",
    "campaigns",
    "cli_argvs",
    "cli_outcome",
    "overrides_outcome",
    "overrides_tables",
    "scenario_outcome",
    "scenarios",
    "to_toml",
    "tuning_outcome",
    "tunings",
]

# --------------------------------------------------------------------------- TOML writing


def _key(key: str) -> str:
    """A TOML key: bare when it may be, else a quoted string."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else toml_value(key)


def _value(value: object) -> str:
    """A TOML value: inline tables and arrays here (an array may hold tables, ``[[faults]]``),
    every leaf by the project's one writer (``runs.config.toml.toml_value``)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(str(k))} = {_value(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return toml_value(value)


def to_toml(table: Mapping[str, object]) -> str:
    """``table`` as TOML text (nested tables inline), the inverse of ``tomllib.loads``."""
    return "".join(f"{_key(str(k))} = {_value(v)}\n" for k, v in table.items())


# --------------------------------------------------------------------------- the schema


def _flatten(table: Mapping, prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{name}."))
        elif isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            for i, entry in enumerate(value):
                flat.update(_flatten(entry, f"{name}.{i}."))
        else:
            flat[name] = value
    return flat


def _toml_name(field: str) -> str:
    """The scenario key of a constructor field: angles are read in degrees."""
    return field.removesuffix("_rad") + "_deg" if field.endswith("_rad") else field


def _fields_of(cls: type, prefix: str, skip: tuple[str, ...] = ()) -> dict[str, object]:
    """``prefix.<field>`` -> the field's default (or None) for a dataclass's init fields."""
    out: dict[str, object] = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("_") or f.name in skip:
            continue
        default = None
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        if isinstance(default, tuple):
            default = list(default)
        if dataclasses.is_dataclass(default):
            continue
        out[f"{prefix}{_toml_name(f.name)}"] = default
    return out


@cache
def shipped_scenarios() -> dict[str, dict]:
    """Every shipped scenario's raw TOML table, by name."""
    return {p.stem: tomllib.loads(p.read_text()) for p in sorted(SCENARIO_DIR.glob("*.toml"))}


@cache
def scenario_schema() -> dict[str, tuple[object, ...]]:
    """Every dotted scenario key -> example values (None: no example known)."""
    from odin_sim.control import registry
    from odin_sim.control.lawnmower import LawnmowerPath
    from odin_sim.control.reference import HelixPath, PaperPath, PointPath
    from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
    from odin_sim.hydro import currents
    from odin_sim.hydro.sensing import config as sensing
    from odin_sim.runs.config import faults as fault_scenario
    from odin_sim.runs.metrics.run_metrics import MetricSettings

    examples: dict[str, list[object]] = {}

    def add(flat: Mapping[str, object]) -> None:
        for key, value in flat.items():
            values = examples.setdefault(key, [])
            if value is not None and value not in values:
                values.append(value)

    for raw in shipped_scenarios().values():
        add(_flatten(raw))
    for cls in (PaperPath, PointPath, HelixPath, LawnmowerPath):
        add(_fields_of(cls, "path.", skip=("initial_m",)))
    for cls in (SphereRegion, BoxRegion, EllipsoidRegion):
        add(_fields_of(cls, "region."))
    window = _fields_of(currents.WindowedCurrent, "current.window.", skip=("inner",))
    add(window)
    for cls in (currents.ConstantCurrent, currents.SineNoiseCurrent, currents.TidalCurrent):
        add(_fields_of(cls, "current."))
        for axis in "xyz":
            add(_fields_of(cls, f"current.{axis}."))
    for section, cls in sensing._SECTIONS.items():
        add(_fields_of(cls, f"sensing.{section}."))
    add(_fields_of(MetricSettings, "metrics."))
    for key in ("thruster", "kind", "at_s", "detected_after_s", *fault_scenario._EXTRA.values()):
        add({f"faults.0.{key}": None, f"faults.1.{key}": None})
    for name in registry.registered_names():
        gains = registry.make_gains(name, {})
        for f in dataclasses.fields(gains):
            value = getattr(gains, f.name)
            add({f"controllers.{name}.{f.name}": value, f"controllers.common.{f.name}": value})
    for key, options in choice_keys().items():
        add({key: options[0]})
        examples[key] = list(dict.fromkeys([*examples[key], *options]))
    return {k: tuple(v) for k, v in examples.items()}


@cache
def choice_keys() -> dict[str, tuple[str, ...]]:
    """The keys whose value is one of a set, and the loader's own set."""
    from odin_sim.hydro.fault_allocation import ALLOCATORS
    from odin_sim.hydro.params import QUADRATIC_DRAG_FORMS
    from odin_sim.hydro.sensing.config import SENSING_MODES
    from odin_sim.hydro.thruster_faults import KINDS
    from odin_sim.runs.config import scenario

    keys = {
        "velocity_feedback": scenario.VELOCITY_FEEDBACK,
        "path.kind": scenario.PATH_KINDS,
        "region.shape": scenario.REGION_SHAPES,
        "current.kind": scenario.CURRENT_KINDS,
        "hydro.quadratic_drag": QUADRATIC_DRAG_FORMS,
        "thrusters.allocator": ALLOCATORS,
        "sensing.mode": SENSING_MODES,
        "faults.0.kind": KINDS,
        "faults.1.kind": KINDS,
    }
    for axis in "xyz":
        keys[f"current.{axis}.kind"] = scenario.CURRENT_KINDS
    return keys


# --------------------------------------------------------------------------- values

SPECIAL_NUMBERS = (
    math.nan, math.inf, -math.inf, 5e-324, -5e-324, 1e-320, 2.2250738585072014e-308, 1e-300,
    1e300, -1e300, 1.7976931348623157e308, 1e154, 1e20, -1.0, 0.0, -0.0, 0, -1, 1, 3,
    2**31, 2**63 - 1, -(2**63), 10**6, 10**8, 10**11, 99999999999, 1e6, 1e9, 1e12,
)  # fmt: skip
"""Numbers at the edges: NaN, ±inf, subnormals, huge, negative, zero, counts."""

_UNICODE = ("é", "ß", "日本", "\u200b", "🚀", "\u2028", "\x0b", "\x85", "a\nb", "Ω" * 3)


def weighted(*choices: tuple[int, st.SearchStrategy]) -> st.SearchStrategy:
    """One of the strategies, each drawn with its weight."""
    table = [strategy for weight, strategy in choices for _ in range(weight)]
    return st.integers(0, len(table) - 1).flatmap(lambda i: table[i])


def one_in(draw, n: int) -> bool:
    """True about once in ``n`` draws (Hypothesis favours the ends of an integer range, so a
    rare branch is the middle element of a uniform choice)."""
    return draw(st.sampled_from(range(n))) == n // 2


def mostly(good: st.SearchStrategy, bad: st.SearchStrategy | None = None) -> st.SearchStrategy:
    """``good`` seven times in eight, else ``bad`` (default: a hostile value)."""
    return weighted((7, good), (1, bad if bad is not None else hostile_values()))


def hostile_values() -> st.SearchStrategy[object]:
    """Values of the wrong type, size or magnitude (a very long one about once in 40)."""
    numbers = st.sampled_from(SPECIAL_NUMBERS)
    text = st.one_of(
        st.text(max_size=12),
        st.sampled_from(_UNICODE),
        st.sampled_from(("", " ", "1.0", "nan", "inf", "true", "none", "[1, 2, 3]")),
        st.sampled_from(("~nosuchuser/x.toml", "/", "..", "a\x00b", "x" * 300)),  # paths
    )
    arrays = st.one_of(
        st.lists(numbers, max_size=5),
        st.lists(st.lists(numbers, max_size=3), min_size=1, max_size=3),  # wrong depth
        st.lists(text, min_size=1, max_size=3),
        st.just([]),
        st.lists(st.one_of(numbers, text, st.booleans()), min_size=2, max_size=4),  # mixed
    )
    very_long = st.one_of(
        st.sampled_from((1_000, 10_000, 100_000)).map(lambda n: "é" * n),
        st.sampled_from((1_000, 10_000, 100_000)).map(lambda n: [0.5] * n),
    )
    tables = st.one_of(
        st.just({}),
        st.dictionaries(st.text(min_size=1, max_size=6), numbers, min_size=1, max_size=2),
    )
    return weighted(
        (8, numbers),
        (4, st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True)),
        (4, st.integers(min_value=-(2**70), max_value=2**70)),
        (2, st.booleans()),
        (8, text),
        (8, arrays),
        (5, tables),
        (1, very_long),
    )


def plausible_values(example: object) -> st.SearchStrategy[object]:
    """Values of the example's type and shape, near it or far from it."""
    scales = st.sampled_from(
        (1.0, 1.0, 0.5, 2.0, 10.0, -1.0, 0.0, 1e-3, 1e3, 1e6, 1e12, 1e-300, 1e300, 5e-324)
    )
    if isinstance(example, bool):
        return st.booleans()
    if isinstance(example, int):
        return st.one_of(
            st.just(example), st.integers(-3, 12), st.sampled_from((0, 10**4, 10**5, 10**11))
        )
    if isinstance(example, float):
        near = st.floats(-10 * abs(example) - 1, 10 * abs(example) + 1, allow_nan=False)
        return st.one_of(st.just(example), scales.map(lambda s: example * s), near)
    if isinstance(example, list) and all(isinstance(v, int | float) for v in example):
        component = st.floats(-100.0, 100.0) | st.sampled_from(example or [0.0])
        return st.one_of(
            st.just(example),
            scales.map(lambda s: [v * s for v in example]),
            st.lists(component, min_size=len(example), max_size=len(example)),
        )
    if isinstance(example, str):
        return st.just(example)
    return hostile_values()


def _misspelled(key: str) -> st.SearchStrategy[str]:
    """The key with one part changed: a letter dropped, doubled or swapped, or case changed."""
    parts = key.split(".")

    def change(i: int, how: int) -> str:
        word = parts[i]
        j = len(word) // 2
        edits = (word[:j] + word[j + 1 :], word[:j] + word[j] + word[j:], word.upper(), word + "s")
        new = edits[how] or "x"
        return ".".join([*parts[:i], new, *parts[i + 1 :]])

    return st.builds(change, st.integers(0, len(parts) - 1), st.integers(0, 3))


@cache
def _keys() -> tuple[str, ...]:
    return tuple(sorted(scenario_schema()))


def scenario_keys() -> st.SearchStrategy[str]:
    """A scenario key: known (4 in 5), misspelled, or made up (unicode, nested wrongly)."""
    known = st.sampled_from(_keys())
    return weighted(
        (12, known),
        (1, known.flatmap(_misspelled)),
        (1, st.text(min_size=1, max_size=8)),
        (1, st.sampled_from(("path.legs.0", "faults.9.at_s", "region", "current.window", "é.ß"))),
    )


def value_for(key: str) -> st.SearchStrategy[object]:
    """A plausible value for ``key`` (from its examples), another key's example, or a hostile
    one."""
    schema = scenario_schema()
    examples = [e for e in schema.get(key, ()) if e is not None]
    plausible = (
        st.sampled_from(examples).flatmap(plausible_values) if examples else hostile_values()
    )
    others = st.sampled_from(_keys()).flatmap(
        lambda k: st.sampled_from([e for e in schema[k] if e is not None] or [0.0])
    )
    return weighted((8, plausible), (1, others), (1, hostile_values()))


# --------------------------------------------------------------------------- scenarios


def _set(table: dict, key: str, value: object) -> None:
    """Set a dotted key (``faults.0.at_s`` is an entry of the array), making tables as needed."""
    parts = key.split(".")
    node: object = table
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) > len(node):
                return
            index = int(part)
            if index == len(node):
                node.append({})
            if last:
                node[index] = value
                return
            if not isinstance(node[index], dict):
                node[index] = {}
            node = node[index]
            continue
        assert isinstance(node, dict)
        if last:
            node[part] = value
            return
        nxt = node.get(part)
        if not isinstance(nxt, dict | list):
            nxt = [] if parts[depth + 1].isdigit() else {}
            node[part] = nxt
        node = nxt


def _delete(table: dict, key: str) -> None:
    parts = key.split(".")
    node: object = table
    for part in parts[:-1]:
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return
    if isinstance(node, dict):
        node.pop(parts[-1], None)


def _kind_table(section: str, kind: str) -> dict[str, object]:
    """A table of ``kind`` filled with the examples of the keys of its dataclass."""
    schema = scenario_schema()
    selector = {"path": "kind", "region": "shape"}.get(section.split(".")[0], "kind")
    table: dict[str, object] = {selector: kind}
    fields = _kind_fields(section.split(".")[0], kind)
    for name in fields:
        examples = [e for e in schema.get(f"{section}.{name}", ()) if e is not None]
        if examples:
            table[name] = examples[0]
    return table


@cache
def _kind_fields(section: str, kind: str) -> tuple[str, ...]:
    from odin_sim.control.lawnmower import LawnmowerPath
    from odin_sim.control.reference import HelixPath, PaperPath, PointPath
    from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
    from odin_sim.hydro import currents

    classes = {
        ("path", "paper"): PaperPath, ("path", "point"): PointPath,
        ("path", "helix"): HelixPath, ("path", "lawnmower"): LawnmowerPath,
        ("region", "sphere"): SphereRegion, ("region", "box"): BoxRegion,
        ("region", "ellipsoid"): EllipsoidRegion,
        ("current", "constant"): currents.ConstantCurrent,
        ("current", "sine_noise"): currents.SineNoiseCurrent,
        ("current", "tidal"): currents.TidalCurrent,
    }  # fmt: skip
    cls = classes.get((section, kind))
    if cls is None:
        return ()
    return tuple(k.split(".")[-1] for k in _fields_of(cls, "", skip=("initial_m",)))


@st.composite
def _mutation(draw) -> tuple:
    how = draw(st.sampled_from(("set", "set", "set", "set", "delete", "kind")))
    if how == "delete":
        return ("delete", draw(st.sampled_from(_keys())))
    if how == "kind":
        section = draw(st.sampled_from(("path", "region", "current", "current.x")))
        key = f"{section}.shape" if section == "region" else f"{section}.kind"
        kind = draw(st.sampled_from(choice_keys()[key]))
        return ("kind", section, kind)
    key = draw(scenario_keys())
    return ("set", key, draw(value_for(key)))


def mutate(raw: dict, mutations: list[tuple]) -> dict:
    """A copy of ``raw`` with the mutations applied in order."""
    table = copy.deepcopy(raw)
    for m in mutations:
        if m[0] == "set":
            _set(table, m[1], m[2])
        elif m[0] == "delete":
            _delete(table, m[1])
        else:
            section, kind = m[1], m[2]
            inner = _kind_table(section, kind)
            window = table.get("current", {}).get("window") if section == "current" else None
            if isinstance(window, dict):
                inner["window"] = window
            _set(table, section, inner)
    return table


def scenario_tables() -> st.SearchStrategy[dict]:
    """A shipped scenario's table with up to six mutations."""
    names = st.sampled_from(sorted(shipped_scenarios()))
    return st.builds(
        lambda name, ms: mutate(shipped_scenarios()[name], ms),
        names,
        st.lists(_mutation(), min_size=1, max_size=4),
    )


def scenarios() -> st.SearchStrategy[tuple[dict, str]]:
    """(scenario table, controller name): what one scenario case loads and dry-runs."""
    from odin_sim.control import registry

    return st.tuples(scenario_tables(), st.sampled_from(registry.registered_names()))


# --------------------------------------------------------------------------- the property


class Accepted(Exception):  # noqa: N818 - a signal, not an error
    """Raised by the CLI tests' stubs where a command would start its work: the argv passed."""


_WHOLE_FILE = re.compile(r"invalid TOML|cannot read|expected at most \d+ bytes")
"""The reasons a refusal may name no field: the file as a whole is unreadable or too big."""

_EXPECTATION = re.compile(r"expected|missing|unknown|invalid TOML|cannot read|no such|not a")


@dataclass(frozen=True)
class Outcome:
    """What one fuzzed input did: ``kind`` ("accepted", "refused" or, for the CLI, "help")
    and ``breaches``, every breach of the property seen (empty: the property holds)."""

    kind: str
    breaches: tuple[str, ...] = ()


def refusal_breaches(message: str, source: Path | str) -> list[str]:
    """The refusal contract's breaches (empty: it holds): one line of readable length,
    starting with the file, saying what was expected."""
    breaches = []
    if "\n" in message or len(message.splitlines()) != 1:
        breaches.append(f"not one line: {message!r}")
    if len(message) > MESSAGE_CHARS + 40:
        breaches.append(f"{len(message)} characters, more than {MESSAGE_CHARS + 40}: {message!r}")
    if not message.startswith(str(source)):
        breaches.append(f"does not start with the file {source}: {message!r}")
    if not _EXPECTATION.search(message):
        breaches.append(f"says no expectation: {message!r}")
    return breaches


def _strict():
    """Warnings of NumPy's arithmetic (overflow, invalid value) are failures."""
    context = warnings.catch_warnings()
    context.__enter__()
    warnings.simplefilter("error", RuntimeWarning)
    return context


def dry_run_defects(scenario, controller: str, max_ticks: int | None = None) -> list[str]:
    """Names of the loop inputs of ``scenario`` that are not finite (empty: all finite)."""
    from odin_sim.runs.loop.dry_run import loop_inputs, non_finite, path_over_run

    inputs = loop_inputs(scenario, controller, max_ticks)
    return non_finite({**inputs, **path_over_run(scenario)})


def scenario_outcome(
    path: Path,
    controller: str,
    overrides: tuple[str, ...] = (),
    dry: bool = True,
    max_ticks: int | None = None,
) -> Outcome:
    """Load the scenario file (with ``overrides``): "accepted" (its dry run finite, or a
    breach) or "refused" (one clean line naming the file and the field, or a breach); any
    other exception propagates."""
    from odin_sim.runs.config.scenario import ScenarioError, load_scenario

    context = _strict()
    try:
        try:
            scenario = load_scenario(path, overrides)
        except ScenarioError as exc:
            breaches = refusal_breaches(str(exc), exc.source)
            if exc.source not in (str(path.resolve()), str(path)):
                breaches.append(f"names the file {exc.source}, not {path}")
            if exc.field is None and not _WHOLE_FILE.match(exc.reason):
                breaches.append(f"names no field: {exc}")
            return Outcome("refused", tuple(breaches))
        if dry:
            bad = dry_run_defects(scenario, controller, max_ticks)
            if bad:
                return Outcome("accepted", (f"non-finite loop inputs {bad} for an accepted file",))
        return Outcome("accepted")
    finally:
        context.__exit__(None, None, None)


EDGE_NUMBERS = (math.nan, math.inf, -math.inf, 5e-324, 1e-300, 1e308, -1e308, 0, -1, 10**11)
"""The edges every number of a scenario is tried at (:func:`edge_cases`)."""


@cache
def edge_cases() -> tuple[tuple[str, str], ...]:
    """(numeric scenario key, the shipped scenario it is tried on), for every numeric key of
    the schema that a shipped scenario holds or can hold (its table, or a sensing, controller
    or fault table; keys of other path, region and current kinds are left to the fuzzing)."""
    flat = {name: _flatten(raw) for name, raw in shipped_scenarios().items()}
    cases = []
    for key, examples in sorted(scenario_schema().items()):
        example = next((e for e in examples if e is not None), None)
        numeric = isinstance(example, int | float) and not isinstance(example, bool)
        vector = (
            isinstance(example, list)
            and example
            and all(isinstance(v, int | float) for v in example)
        )
        if not (numeric or vector):
            continue
        base = next((name for name, keys in flat.items() if key in keys), None)
        if base is None and key.startswith("sensing."):
            base = "paper-constant-sensed"
        elif base is None and key.startswith("controllers."):
            base = "paper-constant"
        if base is not None:
            cases.append((key, base))
    return tuple(cases)


def edge_values(key: str) -> list[object]:
    """Each edge number as ``key``'s value (for a vector: every component, then the first)."""
    example = next(e for e in scenario_schema()[key] if e is not None)
    if isinstance(example, list):
        return [[x] * len(example) for x in EDGE_NUMBERS] + [
            [x, *example[1:]] for x in EDGE_NUMBERS
        ]
    return list(EDGE_NUMBERS)


# --------------------------------------------------------------------------- overrides files


def overrides_tables() -> st.SearchStrategy[dict]:
    """An overrides file's table: dotted keys and nested tables of scenario keys."""

    @st.composite
    def table(draw) -> dict:
        out: dict = {}
        for _ in range(draw(st.integers(0, 5))):
            key = draw(scenario_keys())
            value = draw(value_for(key))
            if draw(st.booleans()):
                out[key] = value  # a quoted dotted key
            else:
                _set(out, key, value)  # nested tables
        return out

    return table()


def overrides_outcome(path: Path, scenario: str, controller: str) -> Outcome:
    """Read the overrides file and load a shipped scenario with it (see
    :func:`scenario_outcome`)."""
    from odin_sim.runs.config.overrides import OverridesFileError, read_overrides_file
    from odin_sim.runs.config.scenario import resolve_scenario

    context = _strict()
    try:
        try:
            overrides = read_overrides_file(path)
        except OverridesFileError as exc:
            return Outcome("refused", tuple(refusal_breaches(str(exc), path)))
    finally:
        context.__exit__(None, None, None)
    return scenario_outcome(resolve_scenario(scenario), controller, tuple(overrides), dry=True)


# --------------------------------------------------------------------------- campaigns


def _grid_values(key: str) -> st.SearchStrategy[object]:
    return st.one_of(st.lists(value_for(key), min_size=0, max_size=4), hostile_values())


def _distribution(key: str) -> st.SearchStrategy[object]:
    from odin_sim.runs.config.campaign import DISTRIBUTIONS

    examples = [e for e in scenario_schema().get(key, ()) if e is not None] or [0.1]
    bound = st.sampled_from(examples).flatmap(plausible_values) | hostile_values()

    @st.composite
    def spec(draw) -> object:
        kind = draw(st.sampled_from(DISTRIBUTIONS))
        if kind == "direction":
            arg = draw(st.sampled_from((0.05, 0.1, 1.0)) | hostile_values())
        else:
            arg = draw(st.one_of(st.lists(bound, min_size=2, max_size=2), hostile_values()))
        out: dict = {kind: arg}
        if one_in(draw, 5):
            out["only"] = draw(
                st.lists(st.sampled_from(sorted(shipped_scenarios())), max_size=2)
                | hostile_values()
            )
        if one_in(draw, 9):
            out[draw(st.sampled_from((*DISTRIBUTIONS, "normal", "n")))] = arg
        return out

    return st.one_of(spec(), spec(), hostile_values())


@st.composite
def _campaign_table(draw) -> dict:
    from odin_sim.control import registry
    from odin_sim.runs.config.campaign import _TOP_KEYS

    names = sorted(shipped_scenarios())
    counts = st.sampled_from((1, 2, 50, 100, 10**5, 10**8, 99999999999)) | st.integers(-2, 5)
    table: dict = {
        "scenario": draw(st.sampled_from(names) | st.lists(st.sampled_from(names), max_size=3)),
        "controllers": draw(
            st.lists(st.sampled_from(registry.registered_names()), min_size=1, max_size=4)
        ),
        "seeds": draw(
            st.one_of(
                st.fixed_dictionaries(
                    {"start": st.integers(0, 10) | hostile_values(), "count": counts}
                ),
                st.lists(st.integers(0, 100), min_size=1, max_size=5),
            )
        ),
    }
    if draw(st.booleans()):
        fixed: dict = {}
        for _ in range(draw(st.integers(0, 3))):
            key = draw(scenario_keys())
            fixed[key] = draw(value_for(key))
        table["set"] = fixed
    if draw(st.booleans()):
        grid: dict = {}
        wide = one_in(draw, 6)  # a product past every limit from a small file
        keys = st.sampled_from(_keys()) if wide else scenario_keys()
        for _ in range(draw(st.integers(12, 30) if wide else st.integers(0, 3))):
            key = draw(keys)
            grid[key] = (
                draw(st.lists(st.floats(0.1, 100.0), min_size=2, max_size=4, unique=True))
                if wide
                else draw(_grid_values(key))
            )
        table["grid"] = grid
    if draw(st.booleans()):
        sample: dict = {"n": draw(counts | hostile_values())}
        for _ in range(draw(st.integers(0, 3))):
            key = draw(scenario_keys())
            sample[key] = draw(_distribution(key))
        table["sample"] = sample
    for _ in range(draw(st.integers(0, 2))):  # top-level mistakes
        key = draw(st.sampled_from(_TOP_KEYS).flatmap(lambda k: _misspelled(k) | st.just(k)))
        table[key] = draw(hostile_values())
    return table


def campaigns() -> st.SearchStrategy[dict]:
    """A campaign file's table."""
    return _campaign_table()


def campaign_outcome(path: Path) -> Outcome:
    """Load the campaign: "accepted" (its run count within the limits, its first runs loading
    as scenarios) or "refused" (one clean line); with the breaches seen."""
    from odin_sim.common.limits import MAX_GRID_COMBINATIONS, MAX_RUNS
    from odin_sim.runs.config.campaign import CampaignError, load_campaign
    from odin_sim.runs.config.overrides import OverridesFileError
    from odin_sim.runs.config.scenario import load_scenario

    context = _strict()
    try:
        try:
            campaign = load_campaign(path)
        except (CampaignError, OverridesFileError) as exc:
            breaches = refusal_breaches(str(exc), path.resolve())
            if isinstance(exc, CampaignError):
                if exc.field is None and not _WHOLE_FILE.match(exc.reason):
                    breaches.append(f"names no field: {exc}")
            return Outcome("refused", tuple(breaches))
        breaches = []
        if campaign.run_count() > MAX_RUNS:
            breaches.append(f"{campaign.run_count()} runs accepted, more than {MAX_RUNS}")
        if len(campaign.combinations()) > MAX_GRID_COMBINATIONS:
            breaches.append(
                f"{len(campaign.combinations())} grid combinations accepted, more than "
                f"{MAX_GRID_COMBINATIONS}"
            )
        for task in itertools.islice(campaign.tasks(), 3):
            load_scenario(task.scenario, task.overrides)
        return Outcome("accepted", tuple(breaches))
    finally:
        context.__exit__(None, None, None)


# --------------------------------------------------------------------------- tunings


@st.composite
def _tuning_table(draw) -> dict:
    from odin_sim.control import registry
    from odin_sim.runs.config import tuning as tf

    controller = draw(st.sampled_from(registry.installed_names()))
    gain_names = [f.name for f in dataclasses.fields(registry.make_gains(controller, {}))]
    ends = st.sampled_from((0.0, 0.05, 0.1, 1.0, 2.0, 10.0, 50.0))
    bounds = mostly(ends)
    gains: dict = {}
    for _ in range(draw(mostly(st.integers(1, 3), st.just(0)))):
        name = draw(
            mostly(st.sampled_from(gain_names), st.sampled_from(gain_names).flatmap(_misspelled))
        )
        low, high = sorted(draw(st.lists(ends, min_size=2, max_size=2, unique=True)))
        spec = {"low": low, "high": high}
        if one_in(draw, 4):
            spec = {"low": draw(bounds), "high": draw(bounds)}
        if draw(st.booleans()):
            spec["scale"] = draw(mostly(st.sampled_from(("log", "linear"))))
        gains[name] = draw(mostly(st.just(spec)))
    metric = st.sampled_from(tf.METRICS).flatmap(lambda m: st.sampled_from((m, f"whole_run.{m}")))
    objectives = draw(
        st.dictionaries(
            mostly(metric, st.text(max_size=6)),
            mostly(st.sampled_from(tf.DIRECTIONS)),
            min_size=draw(mostly(st.just(1), st.just(0))),
            max_size=3,
        )
    )
    counts = mostly(st.integers(1, 40), st.sampled_from((-1, 0, 10**4, 10**5, 10**8, 99999999999)))
    table: dict = {
        "scenario": draw(mostly(st.sampled_from(sorted(shipped_scenarios())))),
        "controller": controller,
        "seeds": draw(mostly(st.lists(st.integers(0, 5), min_size=1, max_size=3, unique=True))),
        "trials": draw(mostly(counts)),
        "gains": gains,
        "objectives": objectives,
    }
    optional = {
        "batch": mostly(st.integers(2, 16), counts),
        "sampler": mostly(st.sampled_from(tf.SAMPLERS)),
        "aggregate": mostly(st.sampled_from(tf.AGGREGATES)),
        "seed": mostly(st.integers(0, 10)),
        "choose": mostly(st.sampled_from(sorted(objectives) or ["force_rms_N"]), metric),
        "description": mostly(st.text(max_size=10)),
        "constraints": st.dictionaries(
            mostly(metric, st.text(max_size=4)),
            mostly(
                st.dictionaries(
                    mostly(st.sampled_from(("le", "ge")), st.just("lt")),
                    bounds,
                    min_size=1,
                    max_size=1,
                )
            ),
            max_size=2,
        ),
        "set": st.dictionaries(
            st.sampled_from(("velocity_feedback", "duration_s", "seed")),
            mostly(st.sampled_from(("water", 10.0, 1))),
            max_size=2,
        ),
    }
    for key, strategy in optional.items():
        if one_in(draw, 3):
            table[key] = draw(strategy)
    if one_in(draw, 10):
        table.pop(draw(st.sampled_from(sorted(table))))
    if one_in(draw, 10):
        table[draw(st.sampled_from(tf._TOP_KEYS).flatmap(_misspelled))] = 1
    return table


def tunings() -> st.SearchStrategy[dict]:
    """A tuning file's table."""
    return _tuning_table()


def tuning_outcome(path: Path) -> Outcome:
    """Load the tuning: "accepted" (its trials and runs within the limits, its gain bounds
    finite) or "refused" (one clean line); with the breaches seen."""
    from odin_sim.common.limits import MAX_RUNS, MAX_TUNING_TRIALS
    from odin_sim.runs.config.tuning import TuningError, load_tuning

    context = _strict()
    try:
        try:
            tuning = load_tuning(path)
        except TuningError as exc:
            return Outcome("refused", tuple(refusal_breaches(str(exc), path.resolve())))
        breaches = []
        if tuning.trials > MAX_TUNING_TRIALS or tuning.batch > MAX_TUNING_TRIALS:
            breaches.append(
                f"{tuning.trials} trials in batches of {tuning.batch} accepted, more than "
                f"{MAX_TUNING_TRIALS}"
            )
        if tuning.trials * len(tuning.seeds) > MAX_RUNS:
            breaches.append(f"{tuning.trials * len(tuning.seeds)} runs accepted, over {MAX_RUNS}")
        breaches += [
            f"gain bounds not finite: {g}"
            for g in tuning.gains
            if not (math.isfinite(g.low) and math.isfinite(g.high))
        ]
        return Outcome("accepted", tuple(breaches))
    finally:
        context.__exit__(None, None, None)


# --------------------------------------------------------------------------- the CLI


@cache
def _subcommand_actions() -> dict[str, list]:
    """Each fuzzed sub-command's argparse actions (from ``runs.cli.build_parser``)."""
    import argparse

    from odin_sim.runs.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    wanted = ("run", "compare", "sweep", "tune", "view")
    return {name: list(sub.choices[name]._actions) for name in wanted}


def _option_value(option: str, action, files: Mapping[str, Path]) -> st.SearchStrategy[str]:
    """A string for ``option``: of the type argparse converts to, or not."""
    from odin_sim.control import registry

    garbage = st.one_of(
        st.text(max_size=10),
        st.sampled_from(("", "-1", "0", "nan", "1e309", "é", "--", "~nosuchuser", "x" * 300)),
        st.just("x" * 10_000),
    )  # fmt: skip
    if action.type is int:
        return st.one_of(
            st.integers(-5, 10).map(str), st.sampled_from(("99999999999", "100000000")), garbage
        )
    if option in ("--controller", "-c"):
        return st.one_of(st.sampled_from(registry.registered_names()),
                         st.just("missing.py:NAME"), garbage)  # fmt: skip
    if option == "--set":
        key = scenario_keys()
        return st.one_of(
            st.tuples(key, key.flatmap(value_for)).map(_set_text), garbage, st.just("=1")
        )
    if option == "--overrides":
        return st.sampled_from((str(files["overrides"]), str(files["missing"]))) | garbage
    if option == "--out":
        long_name = str(files["out"]) + "x" * 300  # one path component past NAME_MAX
        return st.sampled_from(
            (str(files["out"]), str(files["a_file"]), str(files["out_sub"]), long_name)
        )
    if option == "--record":
        return st.sampled_from(("worst=1", "best=2,worst=0", "worst=-1", "all")) | garbage
    if option == "--scheduler":
        return st.sampled_from(("tcp://127.0.0.1:1", "nowhere")) | garbage
    return garbage


def _set_text(pair: tuple[str, object]) -> str:
    try:
        return f"{pair[0]}={_value(pair[1])}"
    except TypeError:
        return f"{pair[0]}=1"


@st.composite
def _argv(draw, files: Mapping[str, Path]) -> list[str]:
    from odin_sim.runs.config.campaign import campaign_names
    from odin_sim.runs.config.tuning import tuning_names

    command = draw(st.sampled_from(sorted(_subcommand_actions())))
    actions = _subcommand_actions()[command]
    garbage = st.text(max_size=10) | st.sampled_from(("", "-", "--bogus", "é"))
    positional = {
        "run": st.sampled_from([*sorted(shipped_scenarios()), str(files["scenario"])]),
        "compare": st.sampled_from([*sorted(shipped_scenarios()), str(files["scenario"])]),
        "sweep": st.sampled_from([*campaign_names(), str(files["campaign"])]),
        "tune": st.sampled_from([*tuning_names(), str(files["tuning"])]),
        "view": st.sampled_from((str(files["rrd"]), str(files["missing"]), str(files["out"]))),
    }[command]
    argv = [command]
    if draw(st.integers(0, 9)) > 0:
        argv.append(draw(positional | garbage))
    options = [a for a in actions if a.option_strings and a.dest != "help"]
    for action in draw(st.lists(st.sampled_from(options), max_size=5)):
        option = draw(st.sampled_from(action.option_strings))
        argv.append(option)
        if action.nargs != 0:
            if draw(st.integers(0, 15)) > 0:
                argv.append(draw(_option_value(action.option_strings[-1], action, files)))
    if one_in(draw, 10):
        argv.insert(draw(st.integers(0, len(argv))), draw(garbage))
    return argv


def cli_argvs(files: Mapping[str, Path]) -> st.SearchStrategy[list[str]]:
    """An argv of ``run``, ``compare``, ``sweep``, ``tune`` or ``view`` (``files``: the paths
    it may name: scenario, campaign, tuning, overrides, rrd, missing, out, out_sub, a_file)."""
    return _argv(files)


def cli_outcome(argv: list[str], out: Path, capsys) -> Outcome:
    """Run ``odin-sim argv`` with its work stubbed (:class:`Accepted`): "accepted", "help", or
    "refused" (exit 2, one ``odin-sim: error:`` line, nothing on stdout, ``out`` not made);
    with the breaches seen."""
    from odin_sim.runs import cli

    context = _strict()
    try:
        try:
            status = cli.main(argv)
        except Accepted:
            capsys.readouterr()
            return Outcome("accepted")
    finally:
        context.__exit__(None, None, None)
    captured = capsys.readouterr()
    if status == 0 and any(a in ("-h", "--help") for a in argv):
        return Outcome("help")
    breaches = []
    if status != 2:
        breaches.append(f"exit status {status}, expected 2: {captured.err!r}")
    lines = captured.err.splitlines()
    if len(lines) != 1 or not lines[0].startswith("odin-sim: error: "):
        breaches.append(f"stderr is not one 'odin-sim: error:' line: {captured.err!r}")
    if "Traceback" in captured.err or captured.out != "":
        breaches.append(f"a traceback, or output on stdout: {captured!r}")
    if out.exists():
        breaches.append(f"{out} written by a refused command")
    return Outcome("refused", tuple(breaches))


def cli_files(folder: Path) -> dict[str, Path]:
    """The files a fuzzed argv may name, made in ``folder``: a short valid scenario, a small
    campaign and tuning on it, an overrides file, a fake .rrd, and paths that do not exist."""
    folder.mkdir(parents=True, exist_ok=True)
    scenario = copy.deepcopy(shipped_scenarios()["station-keeping"])
    scenario.update(duration_s=2.0)
    scenario["current"]["window"] = {"start_s": 0.5, "end_s": 1.5, "ramp_s": 0.5}
    paths = {
        "scenario": folder / "short.toml",
        "campaign": folder / "campaign.toml",
        "tuning": folder / "tuning.toml",
        "overrides": folder / "overrides.toml",
        "rrd": folder / "fake.rrd",
        "missing": folder / "missing" / "nothing.toml",
        "out": folder / "out",
        "out_sub": folder / "no" / "such" / "out",
        "a_file": folder / "a_file",
    }
    paths["scenario"].write_text(to_toml(scenario))
    campaign = {"scenario": "short.toml", "controllers": ["smc"], "seeds": [0, 1]}
    paths["campaign"].write_text(to_toml(campaign))
    tuning = {
        "scenario": "short.toml", "controller": "smc", "seeds": [1], "trials": 2, "batch": 2,
        "gains": {"K": {"low": 1.0, "high": 10.0}}, "objectives": {"force_rms_N": "minimize"},
    }  # fmt: skip
    paths["tuning"].write_text(to_toml(tuning))
    paths["overrides"].write_text(to_toml({"velocity_feedback": "ground"}))
    paths["rrd"].write_bytes(b"not a recording")
    paths["a_file"].write_text("a file, not a folder")
    return paths


def cli_stubs(patch) -> None:
    """Stop every command where its work would start: ``patch(obj, name, value)`` (pytest's
    ``monkeypatch.setattr`` or ``unittest.mock.patch.object``-like) replaces the runs of
    ``run``/``compare``, the Dask cluster of ``sweep``/``tune`` and the viewer's process."""
    from odin_sim.runs import comparison
    from odin_sim.runs.outputs import viewer
    from odin_sim.runs.sweep import cluster

    def accepted(*args, **kwargs):
        raise Accepted

    patch(comparison, "_execute_and_write", accepted)
    patch(cluster, "dask_client", accepted)
    patch(viewer, "_rerun_executable", lambda: "rerun")
    patch(viewer.subprocess, "call", accepted)
    patch(viewer.subprocess, "Popen", accepted)


def warm_up() -> None:
    """Import and compile what the first case would otherwise pay for (the controllers, the
    simulator), so that a case's time is its own: load and dry-run each shipped scenario."""
    from odin_sim.runs.config.scenario import load_scenario

    for name in shipped_scenarios():
        dry_run_defects(load_scenario(name), "region_stsmc", max_ticks=10)
