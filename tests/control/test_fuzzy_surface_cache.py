"""The fuzzy surface kept on disk: equal to the built one, rebuilt when damaged, no skfuzzy."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from odin_sim.control.fuzzy_gain import fuzzy_gain_surface
from odin_sim.control.fuzzy_surface_cache import cached_fuzzy_gain_surface
from tests.support.paths import REPO

ROOT = REPO


def test_stored_surface_equals_the_built_one(tmp_path: Path) -> None:
    built = fuzzy_gain_surface()
    first = cached_fuzzy_gain_surface(tmp_path)
    (stored,) = tmp_path.glob("fuzzy_surface-*.npz")
    second = cached_fuzzy_gain_surface(tmp_path)
    for name in ("s_grid", "s_dot_grid", "table"):
        assert np.array_equal(getattr(first, name), getattr(built, name))
        assert np.array_equal(getattr(second, name), getattr(built, name))
    assert not second.table.flags.writeable
    assert sorted(p.name for p in tmp_path.iterdir()) == [stored.name]  # no partial file left


def test_a_damaged_file_is_rebuilt(tmp_path: Path) -> None:
    cached_fuzzy_gain_surface(tmp_path)
    (stored,) = tmp_path.glob("fuzzy_surface-*.npz")
    stored.write_bytes(b"not an npz file")
    surface = cached_fuzzy_gain_surface(tmp_path)
    assert np.array_equal(surface.table, fuzzy_gain_surface().table)
    assert np.load(stored)["table"].shape == surface.table.shape  # rewritten


def test_a_process_reading_the_stored_surface_never_imports_scikit_fuzzy(tmp_path: Path) -> None:
    cached_fuzzy_gain_surface(tmp_path)
    code = (
        "import sys; from odin_sim.control.fuzzy_surface_cache import "
        "cached_fuzzy_gain_surface as c; "
        f"s = c({str(tmp_path)!r}); print(s.table.shape, 'skfuzzy' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    shape = fuzzy_gain_surface().table.shape
    assert out.stdout.strip() == f"{shape} False"
