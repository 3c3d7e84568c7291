"""The one TOML reader (``runs.config.toml``): one error style for every input file, the file
read the same way by every loader, the typed table's refusals."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

from odin_sim.common.limits import MAX_FILE_BYTES
from odin_sim.runs.config.campaign import CampaignError, load_campaign
from odin_sim.runs.config.overrides import OverridesFileError, read_overrides_file
from odin_sim.runs.config.scenario import ScenarioError, load_scenario
from odin_sim.runs.config.toml import InputFileError, Table, read_file
from odin_sim.runs.config.tuning import TuningError, load_tuning
from odin_sim.runs.errors import UserError

LOADERS = [
    (load_scenario, ScenarioError),
    (load_campaign, CampaignError),
    (load_tuning, TuningError),
    (read_overrides_file, OverridesFileError),
]
IDS = ["scenario", "campaign", "tuning", "overrides"]


@pytest.mark.parametrize(("load", "error"), LOADERS, ids=IDS)
def test_every_loader_reads_a_file_the_same_way(load, error, tmp_path: Path) -> None:
    assert issubclass(error, InputFileError) and issubclass(error, UserError)
    path = tmp_path / "bad.toml"
    cases = {
        "x = = 1\n": "invalid TOML: ",
        b"\xff = 1\n": "cannot read the file: ",
        "#" * (MAX_FILE_BYTES + 1): "MAX_FILE_BYTES",
    }
    for content, words in cases.items():
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        with pytest.raises(error) as info:
            load(path)
        assert info.value.field is None, info.value
        assert str(info.value).startswith(f"{path}: ") and words in str(info.value)


def test_the_message_style_is_one_line_file_field_expectation() -> None:
    error = CampaignError("c.toml", "grid.x\ny", "expected a list\u2028got 1")
    assert str(error) == "c.toml: grid.x\\ny: expected a list\\u2028got 1"
    assert str(CampaignError("c.toml", None, "invalid TOML")) == "c.toml: invalid TOML"
    copy = pickle.loads(pickle.dumps(error))  # across a process pool
    assert type(copy) is CampaignError and (copy.source, copy.field, copy.reason) == (
        "c.toml",
        "grid.x\ny",
        "expected a list\u2028got 1",
    )
    assert isinstance(ScenarioError("s", None, "r"), ValueError)  # as before the reader was one


def test_universal_newlines_as_read_text_reads_them(tmp_path: Path) -> None:
    path = tmp_path / "x.toml"
    path.write_bytes(b'a = 1\rb = "two"\r\nc = """x\r\ny"""\n')

    def error(field, reason):
        return ScenarioError(path, field, reason)

    raw, data = read_file(path, error)
    assert raw == {"a": 1, "b": "two", "c": "x\ny"} and data == path.read_bytes()


def test_a_table_names_the_dotted_field_and_refuses_what_nobody_read() -> None:
    def error(field, reason):
        return TuningError("t.toml", field, reason)

    top = Table(error, {"a": {"b": "x", "c": 1}, "d": 2})
    sub = top.table("a")
    assert sub is not None and sub.string("b") == "x"
    with pytest.raises(TuningError, match=r"^t\.toml: a\.c: unknown key \(expected one of: b\)$"):
        sub.finish()
    with pytest.raises(TuningError, match=r"^t\.toml: a\.e: missing \(required\)$"):
        sub.number("e")
    with pytest.raises(TuningError, match=r"^t\.toml: d: expected a string, got 2$"):
        top.string("d")
    with pytest.raises(TuningError, match=r"^t\.toml: d: unknown key \(expected one of: a\)$"):
        top.only(("a",))
    with pytest.raises(TuningError, match=r"^t\.toml: z: missing \(required\)$"):
        top.require(("a", "z"))
