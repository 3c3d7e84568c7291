"""One resolver of shipped names (``runs.config.shipped``): the same rules and messages for
scenarios, campaigns and tunings, through each kind's public ``resolve_*``."""

from __future__ import annotations

from pathlib import Path

import pytest

from odin_sim.runs.config.campaign import CampaignError, campaign_names, resolve_campaign
from odin_sim.runs.config.scenario import ScenarioError, resolve_scenario, scenario_names
from odin_sim.runs.config.shipped import CAMPAIGNS, RUNS_DIR, SCENARIOS, TUNINGS
from odin_sim.runs.config.tuning import TuningError, resolve_tuning, tuning_names

KINDS = [
    ("scenario", resolve_scenario, scenario_names, ScenarioError, "scenarios"),
    ("campaign", resolve_campaign, campaign_names, CampaignError, "campaigns"),
    ("tuning", resolve_tuning, tuning_names, TuningError, "tuning"),
]
IDS = [k[0] for k in KINDS]


@pytest.mark.parametrize(("kind", "resolve", "names", "error", "folder"), KINDS, ids=IDS)
def test_a_shipped_name_is_its_file_and_the_names_are_the_folder(
    kind, resolve, names, error, folder
) -> None:
    shipped = sorted(p.stem for p in (RUNS_DIR / folder).glob("*.toml"))
    assert names() == tuple(shipped) and len(shipped) >= 4
    for name in shipped:
        assert resolve(name) == (RUNS_DIR / folder / f"{name}.toml").resolve()


@pytest.mark.parametrize(("kind", "resolve", "names", "error", "folder"), KINDS, ids=IDS)
def test_an_existing_file_is_itself_whatever_its_name(
    kind, resolve, names, error, folder, tmp_path: Path, monkeypatch
) -> None:
    own = tmp_path / f"{names()[0]}"  # a file named like a shipped one, without .toml
    own.write_text("")
    monkeypatch.chdir(tmp_path)
    assert resolve(names()[0]) == own.resolve()  # a file here wins over the shipped name
    assert resolve(str(own)) == own.resolve()


@pytest.mark.parametrize(("kind", "resolve", "names", "error", "folder"), KINDS, ids=IDS)
def test_the_same_refusals_for_every_kind(kind, resolve, names, error, folder, tmp_path) -> None:
    def message(text: str) -> str:
        with pytest.raises(error) as info:
            resolve(text)
        assert info.value.field is None and info.value.source == text
        return str(info.value)

    listed = ", ".join(names())
    assert message("no-such") == (
        f"no-such: unknown {kind} (shipped: {listed}; or give the path of a .toml file)"
    )
    missing = str(tmp_path / "missing.toml")
    assert message(missing) == f"{missing}: no such file (expected a {kind} .toml file)"
    assert message(f"{tmp_path}/") == f"{tmp_path}/: is a directory (expected a {kind} .toml file)"
    # text that looks like a path is never taken for a shipped name
    assert "no such file" in message(f"sub/{names()[0]}")
    assert "no such file" in message(f"{names()[0]}.toml")
    assert "unknown" in message("..")  # not a name, not a file: never the folder's parent


def test_a_reference_inside_a_file_is_relative_to_that_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    target = tmp_path / "sub" / "mine.toml"
    target.write_text("")
    referrer = tmp_path / "campaign.toml"

    def error(field, reason):
        return CampaignError(referrer, field, reason)

    assert SCENARIOS.reference("sub/mine.toml", "scenario", referrer, error) == str(target)
    assert SCENARIOS.reference("helix", "scenario", referrer, error) == "helix"
    with pytest.raises(CampaignError) as info:
        SCENARIOS.reference("sub/none.toml", "scenario[1]", referrer, error)
    assert str(info.value) == (
        f"{referrer}: scenario[1]: no such file (expected a scenario .toml file) ('sub/none.toml')"
    )
    with pytest.raises(CampaignError, match=r"scenario: expected a scenario name or path, got 3"):
        SCENARIOS.reference(3, "scenario", referrer, error)


def test_each_kind_has_its_own_folder() -> None:
    folders = {s.kind: s.folder for s in (SCENARIOS, CAMPAIGNS, TUNINGS)}
    assert folders == {
        "scenario": RUNS_DIR / "scenarios",
        "campaign": RUNS_DIR / "campaigns",
        "tuning": RUNS_DIR / "tuning",
    }
