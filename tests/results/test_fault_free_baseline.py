"""The fault campaign's fault-free baseline is what the code computes today.

``docs/results/campaigns/thruster-faults/fault-free.json`` (``tools/fault_campaign_report.py``)
holds the campaign's scenario run without its fault, per controller and allocator, and what
the deviation and recovery metrics give from each onset when nothing fails; the faults page
renders its table from it. Here the eight runs are made again and compared leaf by leaf, to
10⁻⁶ relative as the paper results are (the runs are bit-identical on one machine).
"""

from __future__ import annotations

import json
import math
import sys

from tests.support.paths import REPO

sys.path.insert(0, str(REPO / "tools"))

import fault_campaign_report as report  # tools/ is not installed: found through sys.path

FOLDER = REPO / "docs" / "results" / "campaigns" / "thruster-faults"


def _close(a: object, b: object) -> bool:
    """Equal to 10⁻⁶ relative, leaf by leaf (lists element by element; None and text exactly)."""
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return (
            isinstance(a, (list, tuple))
            and isinstance(b, (list, tuple))
            and len(a) == len(b)
            and all(_close(x, y) for x, y in zip(a, b, strict=True))
        )
    if a is None or b is None or isinstance(a, (str, bool)):
        return a == b
    return math.isclose(float(a), float(b), rel_tol=1e-6, abs_tol=1e-12)


def test_the_committed_baseline_is_a_rerun() -> None:
    rows = report.load_rows(FOLDER)
    (scenario,) = json.loads((FOLDER / "campaign.json").read_text())["scenario_sha256"]
    committed = report.load_fault_free(FOLDER / report.FAULT_FREE)
    rerun = report.fault_free(rows, scenario)
    assert set(rerun) == set(committed)
    differences = [
        f"{key} {leaf}: committed {committed[key][leaf]!r}, rerun {value!r}"
        for key, entry in rerun.items()
        for leaf, value in entry.items()
        if leaf in committed[key] and not _close(committed[key][leaf], value)
    ]
    missing = [
        (key, leaf) for key, entry in rerun.items() for leaf in entry if leaf not in committed[key]
    ]
    assert not missing, f"leaves the committed baseline lacks: {missing[:5]}"
    assert not differences, "\n".join(differences[:20])
