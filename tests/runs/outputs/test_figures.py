"""The comparison figures: three PNGs per comparison, written atomically, drawn in the
workers of ``odin-sim compare`` (matplotlib is never loaded by the command's own process)."""

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from odin_sim.runs.outputs import figures
from odin_sim.runs.outputs.figures import FIGURE_NAMES, write_comparison_figures
from odin_sim.runs.outputs.record_spool import record_rows
from odin_sim.runs.signals import RunSignals


def signals(region_radius_m: float) -> RunSignals:
    t = np.linspace(0.0, 10.0, 501)
    path = np.c_[t, np.sin(t), 0.1 * t]
    error = 0.05 * np.c_[np.cos(t), np.sin(t), np.zeros_like(t)]
    n = t.size
    return RunSignals(
        time_s=t,
        eta=np.c_[path + error, np.zeros((n, 3))],
        nu=np.zeros((n, 6)),
        position_desired=path,
        position_error=error,
        wrench_command=np.zeros((n, 6)),
        wrench_realized=np.zeros((n, 6)),
        thrust_command=np.zeros((n, 8)),
        thrust=np.sin(np.outer(t, np.arange(1, 9))),
        current=np.zeros((n, 3)),
        sliding=np.zeros((n, 6)),
        region_radius_m=region_radius_m,
        perturbation_window_s=(2.0, 6.0),
    )


def test_three_pngs_for_a_comparison(tmp_path: Path) -> None:
    runs = {"smc": signals(np.nan), "region_stsmc": signals(0.2)}
    written = write_comparison_figures(tmp_path, runs, "synthetic")
    assert [p.name for p in written] == list(FIGURE_NAMES)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FIGURE_NAMES)
    for path in written:
        assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_the_png_is_matplotlibs_own_to_the_byte(name: str, tmp_path: Path, monkeypatch) -> None:
    """``write_png`` drops the placeholder layout engine ``tight_layout`` leaves (so that
    ``savefig`` does not lay the figure out again): the file is byte for byte what a plain
    ``savefig`` of the same figure writes."""
    runs = {"smc": signals(float("nan")), "region_stsmc": signals(0.2)}
    ours = figures.write_comparison_figure(tmp_path / "ours", name, runs, "test")

    def plain_savefig(figure, path: Path) -> None:
        assert figure.get_layout_engine() is not None  # what tight_layout left
        figure.savefig(path, dpi=figures.DPI, format="png")

    monkeypatch.setattr(figures, "write_png", plain_savefig)
    plain = figures.write_comparison_figure(tmp_path / "plain", name, runs, "test")
    assert ours.read_bytes() == plain.read_bytes()


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_a_figure_drawn_from_its_own_rows_is_the_same_png(name: str, tmp_path: Path) -> None:
    """``figure_rows`` keeps every array the figure draws: the PNG is byte for byte the one
    drawn from the whole overview, from fewer bytes."""
    whole = {"smc": record_rows(signals(float("nan")), slice(None)),
             "region_stsmc": record_rows(signals(0.2), slice(None))}  # fmt: skip
    own = {c: figures.figure_rows(name, rows) for c, rows in whole.items()}
    drawn = figures.write_comparison_figure(tmp_path / "whole", name, whole, "test")
    trimmed = figures.write_comparison_figure(tmp_path / "own", name, own, "test")
    assert trimmed.read_bytes() == drawn.read_bytes()
    assert len(pickle.dumps(own)) < 0.45 * len(pickle.dumps(whole))


def test_no_runs_is_an_error_and_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="runs: expected at least one"):
        write_comparison_figures(tmp_path / "figs", {}, "empty")
    assert not (tmp_path / "figs").exists()


def _python(code: str, cwd: Path, env: dict | None = None) -> str:
    done = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_naming_the_figures_does_not_import_matplotlib(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from odin_sim.runs.outputs import figures, survey_figures\n"
        "print(figures.FIGURE_NAMES, 'matplotlib' in sys.modules)\n"
    )
    assert _python(code, tmp_path).split()[-1] == "False"


def test_compare_draws_its_figures_in_the_workers_never_in_its_own_process(
    tmp_path: Path,
) -> None:
    """``odin-sim compare --figures``'s own process hands the drawing to its workers
    (runs.run_pool): it never loads matplotlib, and the three figures are written."""
    out = tmp_path / "out"
    argv = [
        "compare", "station-keeping", "-c", "smc", "-c", "stsmc", "-j", "2", "--figures",
        "-q", "--out", str(out), "--set", "duration_s=3", "--set", "current.window.start_s=1",
        "--set", "current.window.end_s=2.5", "--set", "current.window.ramp_s=0.2",
    ]  # fmt: skip
    code = (
        "import sys\n"
        "from odin_sim.runs import cli\n"
        f"assert cli.main({argv!r}) == 0\n"
        "print('matplotlib' in sys.modules)\n"
    )
    assert _python(code, tmp_path).strip() == "False"
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(FIGURE_NAMES)
    for name in FIGURE_NAMES:
        assert (out / "figures" / name).read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
