"""The how-to page on the Gymnasium environments (docs/how-to/gymnasium.md) is true to the
code: its Python blocks, run in order in one session from the repository's root, finish
without an error or a NumPy warning, and the page covers the three ids."""

from __future__ import annotations

import os
import subprocess
import sys

import odin_sim.envs
from tests.support.markdown import fenced
from tests.support.paths import REPO

PAGE = REPO / "docs" / "how-to" / "gymnasium.md"


def test_the_pages_python_blocks_run_in_order() -> None:
    text = PAGE.read_text(encoding="utf-8")
    blocks = fenced(text, "python")
    assert len(blocks) >= 6, "the page lost its examples"
    session = "\n".join(blocks)
    env = {**os.environ, "PYTHONWARNINGS": "error::RuntimeWarning"}
    done = subprocess.run(
        [sys.executable, "-c", session], capture_output=True, text=True, env=env, cwd=REPO
    )
    assert done.returncode == 0, done.stderr
    assert "unknown option 'max_speed'" in done.stdout  # the refusals are printed, not raised
    assert "vector_entry_point: expected ideal sensing" in done.stdout
    assert "examples/learned_policy.py:Policy: beyond the region" in done.stdout


def test_the_page_names_every_registered_id() -> None:
    text = PAGE.read_text(encoding="utf-8")
    assert all(f"`{env_id}`" in text for env_id in odin_sim.envs.IDS)
