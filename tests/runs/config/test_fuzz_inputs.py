"""Every input fuzzed: scenario, overrides, campaign and tuning files and the CLI's argv.

A fixed-seed Hypothesis profile (derandomized, no example database) of a few hundred cases per
file kind; the strategies and the property are in ``tests/support/fuzz_inputs.py``, and
``benchmarks/fuzz.py`` runs 10 000 cases per kind. The property: a case loads and its dry run
builds finite loop inputs, or it is refused with one line naming the file, the field and the
expectation (exit 2 from the CLI, nothing written); never a traceback, a NumPy warning or a
hang (the deadline, far above the 1 s a refusal is allowed, only catches a hang). Each helper
returns what it saw (:class:`tests.support.fuzz_inputs.Outcome`); each test asserts it.
"""

from __future__ import annotations

import itertools
import os
import shutil
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.support import fuzz_inputs as fz

_counter = itertools.count()

settings.register_profile(
    "odin-fuzz-ci",
    derandomize=True,
    database=None,
    deadline=timedelta(seconds=20),
    suppress_health_check=list(HealthCheck),
    print_blob=True,
)
SCALE = float(os.environ.get("ODIN_FUZZ_SCALE", "1"))  # more cases when exploring by hand


def fuzz(cases: int) -> settings:
    """The CI profile with ``cases`` examples (× ODIN_FUZZ_SCALE)."""
    return settings(settings.get_profile("odin-fuzz-ci"), max_examples=int(cases * SCALE))


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def holds(outcome: fz.Outcome, *kinds: str) -> bool:
    """The property: an expected kind of outcome, and no breach of the contract."""
    return outcome.kind in kinds and not outcome.breaches


FILE_KINDS = ("accepted", "refused")


def _write(folder: Path, table: dict, stem: str = "case") -> Path:
    case = folder / f"{next(_counter)}"
    case.mkdir()
    path = case / f"{stem}.toml"
    path.write_text(fz.to_toml(table), encoding="utf-8")
    return path


@fuzz(300)
@given(case=fz.scenarios())
def test_scenario_files(case, folder):
    table, controller = case
    outcome = fz.scenario_outcome(_write(folder, table), controller)
    assert holds(outcome, *FILE_KINDS), outcome


@pytest.mark.parametrize(("key", "base"), fz.edge_cases())
def test_every_number_at_its_edges(key, base, folder):
    """Not drawn: every numeric scenario key at NaN, ±inf, subnormal, huge, 0, -1 and 1e11."""
    for value in fz.edge_values(key):
        table = fz.mutate(fz.shipped_scenarios()[base], [("set", key, value)])
        outcome = fz.scenario_outcome(_write(folder, table), "region_stsmc", max_ticks=1000)
        assert holds(outcome, *FILE_KINDS), (value, outcome)


@fuzz(150)
@given(table=fz.overrides_tables(), case=fz.scenarios())
def test_overrides_files(table, case, folder):
    scenario_table, controller = case
    del scenario_table  # the shipped scenario it applies to is drawn below
    name = sorted(fz.shipped_scenarios())[len(table) % len(fz.shipped_scenarios())]
    outcome = fz.overrides_outcome(_write(folder, table), name, controller)
    assert holds(outcome, *FILE_KINDS), outcome


@fuzz(200)
@given(table=fz.campaigns())
def test_campaign_files(table, folder):
    outcome = fz.campaign_outcome(_write(folder, table))
    assert holds(outcome, *FILE_KINDS), outcome


@fuzz(200)
@given(table=fz.tunings())
def test_tuning_files(table, folder):
    outcome = fz.tuning_outcome(_write(folder, table))
    assert holds(outcome, *FILE_KINDS), outcome


@fuzz(250)
@given(data=st.data())
def test_cli_argv(data, folder, monkeypatch, capsys):
    files = _cli_files(folder)
    fz.cli_stubs(monkeypatch.setattr)
    argv = data.draw(fz.cli_argvs(files))
    try:
        outcome = fz.cli_outcome(argv, files["out"], capsys)
    finally:
        for out in (files["out"], files["out_sub"]):
            shutil.rmtree(out, ignore_errors=True)  # an accepted sweep made it (empty)
    assert holds(outcome, "accepted", "help", "refused"), outcome


_FILES: dict[Path, dict[str, Path]] = {}


def _cli_files(folder: Path) -> dict[str, Path]:
    if folder not in _FILES:
        _FILES[folder] = fz.cli_files(folder / "cli")
    return _FILES[folder]
