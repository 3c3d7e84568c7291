"""numba's kernel cache: always keyed by the kernel sources' digest, never silently in
``__pycache__`` (``common.numba_cache``)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from odin_sim.common import numba_cache

DIGEST = "0123456789abcdef" * 4


def test_numba_cache_dir_chooses_the_place_and_the_digest_still_keys_it(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "nc")}
    folder = numba_cache.cache_folder(env, DIGEST)
    assert folder == tmp_path / "nc" / "odin-sim-0123456789abcdef"
    assert folder.is_dir()
    other = numba_cache.cache_folder(env, "f" * 64)
    assert other != folder  # an edited kernel source gives another folder


def test_default_folder_is_under_xdg_cache_home(tmp_path: Path) -> None:
    folder = numba_cache.cache_folder({"XDG_CACHE_HOME": str(tmp_path)}, DIGEST)
    assert folder == tmp_path / "odin-sim" / "numba" / "0123456789abcdef"


def test_an_unwritable_folder_falls_back_to_temp_keyed_by_digest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "temp"))
    with pytest.warns(RuntimeWarning, match="cannot create or write the numba cache folder"):
        folder = numba_cache.cache_folder({"NUMBA_CACHE_DIR": str(blocker)}, DIGEST)
    assert folder.parent.parent == tmp_path / "temp"
    assert folder.name == "0123456789abcdef" and folder.is_dir()


def test_no_writable_folder_at_all_is_a_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setattr(tempfile, "tempdir", str(blocker))
    with pytest.raises(RuntimeError, match="set NUMBA_CACHE_DIR to a writable folder"):
        numba_cache.cache_folder({"XDG_CACHE_HOME": str(blocker)}, DIGEST)


def test_kernels_compile_into_the_fallback_not_into_pycache(tmp_path: Path) -> None:
    """A fresh process whose cache folder cannot be made: the cached kernel lands in the
    temporary folder (numba's index files), nowhere beside the sources."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    (tmp_path / "temp").mkdir()  # tempfile ignores a TMPDIR that does not exist
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(blocker), TMPDIR=str(tmp_path / "temp"))
    code = (
        "import numpy as np, numba\n"
        "from odin_sim.control.regions import SphereRegion\n"
        "SphereRegion(0.2).potential(np.ones(3))\n"
        "print(numba.config.CACHE_DIR)\n"
    )
    done = subprocess.run(
        [sys.executable, "-W", "always", "-c", code], env=env, capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    folder = Path(done.stdout.strip())
    assert folder.is_relative_to(tmp_path / "temp")
    assert "cannot create or write the numba cache folder" in done.stderr
    assert any(folder.rglob("*region_terms*.nbi"))
    sources = Path(numba_cache.__file__).resolve().parent.parent
    assert not list(sources.rglob("__pycache__/*region_terms*.nbi"))
