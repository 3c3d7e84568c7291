"""The documentation's results are the data's: every generated page equals its rendering.

``tools/pages.py`` renders the tables and figure links of the results pages (and README's
claims table, its learned-policy section and its Gymnasium throughput) from the committed data
under ``docs/results/``. Here every page is rendered
again and compared with the committed text, so a number in a page that is not the data's
number fails; and a change in the data, or in a page, is shown to be seen.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.support.paths import REPO as ROOT

sys.path.insert(0, str(ROOT / "tools"))

import pages  # tools/ is not installed: found through sys.path

RESULTS_PAGES = (
    "docs/results/paper.md",
    "docs/results/monte-carlo.md",
    "docs/results/envelope.md",
    "docs/results/tuned-gains.md",
    "docs/results/thruster-faults.md",
    "docs/results/sensed.md",
    "docs/results/survey.md",
)


@pytest.fixture(scope="module")
def expected() -> dict[Path, str]:
    return pages.expected(ROOT)


def test_every_page_is_its_data_rendered(expected: dict[Path, str]) -> None:
    diffs = pages.differences(ROOT)
    assert not diffs, "pages that are not their data (run python tools/pages.py):\n" + "\n".join(
        diffs
    )


def test_every_renderer_is_used_and_every_results_page_is_generated(
    expected: dict[Path, str],
) -> None:
    used = {name for page in pages.pages(ROOT) for name in pages.block_names(page.read_text())}
    assert used == set(pages.renderers()), "renderers no page uses, or blocks of no renderer"
    for name in RESULTS_PAGES:
        assert ROOT / name in expected, f"{name} holds no generated block"
    readme = pages.block_names((ROOT / "README.md").read_text())
    assert {
        "claims", "policy-training", "policy-comparison", "envs-throughput", "first-run-expected"
    } <= set(readme)  # fmt: skip
    summaries = sorted((ROOT / "docs/results/campaigns").glob("*/summary.md"))
    summaries.append(ROOT / "docs/results/learned_policy/summary.md")
    assert all(path in expected for path in summaries)


def test_a_number_changed_in_a_page_is_caught(expected: dict[Path, str]) -> None:
    page = ROOT / "docs/results/paper.md"
    text = expected[page]
    assert "| region_stsmc | 27.3 (356.7) |" in text  # the region controller's force, case (a)
    mutated = text.replace("| region_stsmc | 27.3 (356.7) |", "| region_stsmc | 27.4 (356.7) |", 1)
    rendered = pages.render_page(mutated, pages.Context(ROOT / "docs/results", page))
    assert rendered == text  # the rendering puts the data's number back: the check sees it


def test_a_number_changed_in_the_data_changes_the_pages(tmp_path: Path) -> None:
    results = tmp_path / "results"
    shutil.copytree(ROOT / "docs/results", results)
    metrics = results / "paper-constant-water" / "metrics.json"
    data = json.loads(metrics.read_text())
    data["runs"]["region_stsmc"]["force_norm_N"] *= 3.0  # no longer the least force
    metrics.write_text(json.dumps(data))
    for name in ("docs/results/paper.md", "README.md"):
        page = ROOT / name
        text = page.read_text()
        changed = pages.render_page(text, pages.Context(results, page))
        assert changed != text, f"{name} does not follow the data"


def _scaled(path: Path, keys: tuple[str, ...], factor: float) -> None:
    """Multiply the JSON number at ``keys`` in ``path`` by ``factor``."""
    data = json.loads(path.read_text())
    node = data
    for key in keys[:-1]:
        node = node[key]
    node[keys[-1]] *= factor
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    ("file", "keys"),
    [
        ("benchmarks/envs.json", ("physics_steps_per_s", "N=64", "median")),
        ("benchmarks/envs.json", ("load_before", 0)),
        ("benchmarks/first_run.json", ("this", "main_job", "one command", "wall_s", "median")),
        ("benchmarks/first_run.json", ("this", "cold", "main job", "wall_s", "median")),
        ("benchmarks/first_run.json", ("this", "floor", "mj_step_us")),
        ("learned_policy/env_returns.json", ("zero action", "mean_return")),
        ("learned_policy/station-keeping/metrics.json", ("runs", "Policy", "max_excess_m")),
    ],
)
def test_readmes_figures_follow_their_data(tmp_path: Path, file: str, keys: tuple) -> None:
    """README's Gymnasium throughput, expected times of the main job and learned-policy figures
    are rendered, not pasted."""
    results = tmp_path / "results"
    shutil.copytree(ROOT / "docs/results", results)
    _scaled(results / file, keys, 1.5)
    page = ROOT / "README.md"
    text = page.read_text()
    assert pages.render_page(text, pages.Context(ROOT / "docs/results", page)) == text
    assert pages.render_page(text, pages.Context(results, page)) != text, f"{file} {keys}"


def test_figure_links_point_at_the_data(expected: dict[Path, str]) -> None:
    for page, text in expected.items():
        for link in pages.figure_links(text):
            assert (page.parent / link).resolve().is_file(), f"{page}: {link}"


def test_a_missing_figure_is_refused(tmp_path: Path) -> None:
    context = pages.Context(tmp_path, tmp_path / "page.md")
    with pytest.raises(FileNotFoundError, match="no such file"):
        pages.figure_block(context, "nowhere/figure.png", "a", "figure")


def test_the_envs_ratios_are_taken_per_round_and_their_chain_is_the_target() -> None:
    """``benchmarks/envs.py``'s ratios are each round's (its items measured in that round),
    not ratios of medians taken at other moments; the decomposition's four factors multiply to
    N = 64 ÷ floor × cores in every round."""
    data = json.loads((ROOT / "docs/results/benchmarks/envs.json").read_text())
    rates, ratios = data["physics_steps_per_s"], data["ratios"]
    cores = data["numba_threads"]
    floor, n64 = rates["floor"]["rounds"], rates["N=64"]["rounds"]
    assert len(floor) == data["repeats"]
    expected = [n / (f * cores) for n, f in zip(n64, floor, strict=True)]
    assert ratios["target"]["rounds"] == pytest.approx(expected, rel=1e-12)
    assert ratios["target"]["median"] == pytest.approx(np.median(expected), rel=1e-12)
    chain = np.prod([ratios[k]["rounds"] for k in ("memory", "scaling", "env_work", "python")], 0)
    assert chain == pytest.approx(expected, rel=1e-12)
