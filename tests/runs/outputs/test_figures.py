"""The comparison figures: three PNGs per comparison, written atomically."""

from pathlib import Path

import numpy as np
import pytest

from odin_sim.runs.outputs.figures import FIGURE_NAMES, write_comparison_figures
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


def test_no_runs_is_an_error_and_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="runs: expected at least one"):
        write_comparison_figures(tmp_path / "figs", {}, "empty")
    assert not (tmp_path / "figs").exists()
