"""The CLI's contract for a user mistake, checked once: exit 2, one line, nothing written."""

from __future__ import annotations

from pathlib import Path

from odin_sim.runs import cli


def the_one_error_line(argv: list[str], out: Path, capsys) -> str:
    """Run ``odin-sim argv``; assert status 2, one ``odin-sim: error:`` line on stderr without
    a traceback, nothing on stdout and no ``out``; return that line."""
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("odin-sim: error: "), captured.err
    assert "Traceback" not in captured.err
    assert captured.out == "" and not out.exists()
    return lines[0]
