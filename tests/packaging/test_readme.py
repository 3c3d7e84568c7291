"""README as a front page: short, its Python example runs, one line per command, its set-up
commands are the ones CI runs."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys

from odin_sim.runs.cli import build_parser
from tests.support.markdown import fenced
from tests.support.paths import REPO

README = (REPO / "README.md").read_text(encoding="utf-8")


def _fenced(language: str) -> list[str]:
    """The bodies of README's fenced blocks of this language ("" for none)."""
    return fenced(README, language)


def test_readme_is_a_front_page() -> None:
    assert len(README.splitlines()) <= 250


def test_the_python_example_runs_and_prints_each_controller() -> None:
    (example,) = _fenced("python")
    assert len(example.strip().splitlines()) <= 10
    env = {**os.environ, "PYTHONWARNINGS": "error::RuntimeWarning"}
    done = subprocess.run(
        [sys.executable, "-c", example], capture_output=True, text=True, env=env, cwd=REPO
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert [line.split(":")[0] for line in lines] == ["stsmc", "region_stsmc"]
    assert all(re.search(r"max error \d+\.\d{3} m, force \d+\.\d N$", line) for line in lines)


def test_one_line_per_command_of_the_parser() -> None:
    parser = build_parser()
    (commands,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    block = next(b for b in _fenced("") if b.startswith("odin-sim list"))
    named = [line.split()[1] for line in block.splitlines() if line.startswith("odin-sim ")]
    assert sorted(named) == sorted(commands.choices), "README lists other commands than the CLI"


def test_the_set_up_commands_are_what_ci_runs() -> None:
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    blocks = _fenced("")
    test_command = next(b for b in blocks if "pytest -q" in b).strip()
    docs_command = next(b for b in blocks if "mkdocs build --strict" in b).strip()
    # .ci/run installs quietly into its own fresh venv; the commands after the venv are README's
    assert test_command.split(" && ", 2)[2].replace("pip install", "pip install --quiet") in ci
    assert docs_command.replace("pip install", "pip install --quiet") in ci


def test_getting_started_gives_readme_set_up_commands() -> None:
    """The site's Getting started repeats README's two set-up commands word for word."""
    page = (REPO / "docs" / "getting-started.md").read_text(encoding="utf-8")
    commands = [b.strip() for b in _fenced("") if b.startswith("python3 -m venv")]
    assert len(commands) == 2
    theirs = {b.strip() for b in fenced(page, "") if b.startswith("python3 -m venv")}
    assert set(commands) <= theirs
