"""What the wheel ships: every file of the package folders, and a working install outside the
checkout.

The other tests import the package from the checkout (or from an install made from it), and
pass shipped files by their checkout paths, so they cannot see a file the wheel leaves out
(the shipped tunings were missing from it once). These tests build the wheel from a copy of
the sources with the installed build backend (offline: ``setuptools`` is a test dependency),
compare its contents with the package folders (the build warning of no folder left out of
the packages), then install it non-editable into a folder of its own and run the CLI from a
folder outside the checkout.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from tests.support.paths import REPO

PACKAGE_FOLDERS = {
    folder: package.replace(".", "/")
    for package, folder in tomllib.loads((REPO / "pyproject.toml").read_text())["tool"][
        "setuptools"
    ]["package-dir"].items()
}
"""Repository folder -> its place in the wheel (pyproject.toml's package-dir)."""


def _source_files() -> set[str]:
    """Every file of the package folders, as the wheel should name it."""
    files = set()
    for folder, installed in PACKAGE_FOLDERS.items():
        for path in (REPO / folder).rglob("*"):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
                files.add(f"{installed}/{path.relative_to(REPO / folder).as_posix()}")
    return files


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel, built from a copy of the sources (the checkout gets no build/ folder)."""
    source = tmp_path_factory.mktemp("source")
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(REPO / name, source / name)
    for folder in PACKAGE_FOLDERS:
        shutil.copytree(REPO / folder, source / folder,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))  # fmt: skip
    dist = tmp_path_factory.mktemp("dist")
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation",
         "--verbose", "-w", str(dist)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    # setuptools' warning that a folder Python can import is not a listed package (the data
    # folders of odin_sim.runs were, at every build): the packages and their data agree.
    assert "absent from the `packages` configuration" not in build.stdout + build.stderr
    (built,) = dist.glob("odin_sim-*.whl")
    return built


def test_the_wheel_holds_every_file_of_the_package_folders(wheel: Path):
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    expected = _source_files()
    missing = sorted(expected - names)
    assert not missing, f"files of the package folders that the wheel leaves out: {missing}"
    # The kinds a user reaches by name, counted from the folders themselves.
    for kind in ("scenarios", "campaigns", "tuning"):
        shipped = {p.name for p in (REPO / "runs" / kind).glob("*.toml")}
        assert shipped, kind
        assert {f"odin_sim/runs/{kind}/{name}" for name in shipped} <= names, kind
    # Nothing outside odin_sim/ lands at the top of site-packages.
    tops = {name.split("/")[0] for name in names}
    assert tops == {"odin_sim", wheel.name.split("-py3")[0] + ".dist-info"}, tops


def test_an_installed_copy_tunes_a_shipped_tuning_from_outside_the_checkout(
    wheel: Path, tmp_path: Path
):
    target = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
         str(target), str(wheel)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    where = subprocess.run(
        [sys.executable, "-c", "import odin_sim.runs.cli as c; print(c.__file__)"],
        cwd=away, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert where.returncode == 0, where.stderr
    assert Path(where.stdout.strip()).is_relative_to(target), where.stdout  # not the checkout

    odin_sim = [sys.executable, str(target / "bin" / "odin-sim")]
    listed = subprocess.run([*odin_sim, "list"], cwd=away, env=env, capture_output=True,
                            text=True, timeout=300)  # fmt: skip
    assert listed.returncode == 0, listed.stderr
    tunings = listed.stdout.split("tunings:\n")[1].split("controllers:")[0]
    assert {line.split()[0] for line in tunings.splitlines()} == {
        p.stem for p in (REPO / "runs" / "tuning").glob("*.toml")
    }

    out = away / "tune-smc"
    tuned = subprocess.run(
        [*odin_sim, "tune", "smc", "--trials", "1", "--workers", "1", "--out", str(out), "-q"],
        cwd=away, env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert tuned.returncode == 0, tuned.stderr
    for name in ("trials.parquet", "pareto.csv", "best.toml", "figures/pareto.png"):
        assert (out / name).is_file(), name
    assert "smc" in (out / "best.toml").read_text()
