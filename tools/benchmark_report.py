"""The benchmarks' committed figures: the Gymnasium environments' throughput.

``python benchmarks/envs.py --json docs/results/benchmarks/envs.json`` measures and writes the
data (every interleaved round's rates, their medians and ranges, the ratios taken per round,
the load, the set-up); this renders it (``tools/pages.py``, which runs nothing): README's
Gymnasium paragraph and the Performance page's tables, so that the figures they quote are the
file's. A ratio quoted is the median of the rounds' ratios (and their range), never a ratio of
medians measured at other moments.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path

ENVS = Path("benchmarks/envs.json")
"""The environments' throughput, under ``docs/results``."""
SIZES = (1, 16, 64)
"""The vector environment's sizes the benchmark measures."""


def _three(value: float) -> str:
    """A rate to three significant figures, its thousands grouped by spaces: 306 000."""
    digits = len(f"{abs(value):.0f}")
    rounded = round(value, 3 - digits) if digits >= 3 else value
    return f"{rounded:,.0f}".replace(",", " ")


def _load(data: dict) -> str:
    return (
        f"load average {data['load_before'][0]:.2f} before and {data['load_after'][0]:.2f} "
        f"after, {data['numba_threads']} numba threads"
    )


def _data(context) -> dict:
    return json.loads((context.results / ENVS).read_text(encoding="utf-8"))


def _per_round(data: dict, name: str) -> list[float]:
    """Item ``name``'s rate ÷ floor × cores in each round [-]."""
    rates = data["physics_steps_per_s"]
    cores = data["numba_threads"]
    return [
        value / (floor * cores)
        for value, floor in zip(rates[name]["rounds"], rates["floor"]["rounds"], strict=True)
    ]


def _median_range(item: dict, digits: int = 2) -> str:
    return f"{item['median']:.{digits}f} ({item['min']:.{digits}f}–{item['max']:.{digits}f})"


def envs_paragraph_block(context) -> str:
    """README's sentence of figures: the floor, N = 64 against its target (the median of the
    rounds' ratios, and their range) and against the bare step of 64 MjData, N = 16, one env,
    and MarineGym's published figure for scale."""
    data = _data(context)
    rates, ratios = data["physics_steps_per_s"], data["ratios"]
    per_agent = data["physics_steps_per_agent_step"]
    n64 = rates["N=64"]["median"]
    target = ratios["target"]
    met = "met" if target["median"] >= data["target"] else "not met"
    return (
        f"`{data['benchmark']}` ({data['date_utc']}, {data['repeats']} interleaved rounds, "
        f"{_load(data)}): bare `mj_step` {_three(rates['floor']['median'])} steps/s on one "
        f"core; N = 64 steps {_three(n64 / per_agent)} agent = {_three(n64)} physics steps/s, "
        f"{_median_range(target)} of floor × cores (median of the rounds' ratios and their "
        f"range; target {data['target']:.1f}: {met}) and {ratios['bare']['median']:.2f} of the "
        f"bare `mj_step` of 64 MjData in the same `prange`; N = 16: "
        f"{_three(rates['N=16']['median'])}/s; one env (`gym.make`): "
        f"{_three(rates['single']['median'])}/s. For scale, {data['marinegym']}."
    )


def envs_table_block(context) -> str:
    """The Performance page's tables: every item's median and range over the rounds, in agent
    and physics steps/s, and its ratio to floor × cores (per round: median and range); then
    the decomposition of floor × cores → N = 64, ratio by ratio."""
    data = _data(context)
    per_agent = data["physics_steps_per_agent_step"]
    environments = ("single", *(f"N={n}" for n in SIZES), "N=64 clocked")
    floor_cores = data["physics_steps_per_s"]["floor"]["median"] * data["numba_threads"]
    lines = [
        f"{data['date_utc']}, {data['repeats']} interleaved rounds, {_load(data)}; "
        f"{per_agent} physics steps per agent step; floor × cores = {_three(floor_cores)} "
        "steps/s (medians). Ratios are taken per round and given as the median (range) of the "
        "rounds'.",
        "",
        "| item | agent steps/s | physics steps/s | range over the rounds [physics steps/s] "
        "| ÷ floor × cores, per round |",
        "|" + " --- |" * 5,
    ]
    for name, label in data["labels"].items():
        item = data["physics_steps_per_s"][name]
        agent = _three(item["median"] / per_agent) if name in environments else ""
        values = _per_round(data, name)
        ratio = (
            ""
            if name == "hydro64"
            else _median_range(
                {"median": statistics.median(values), "min": min(values), "max": max(values)}
            )
        )
        lines.append(
            f"| {label} | {agent} | {_three(item['median'])} | {_three(item['min'])}–"
            f"{_three(item['max'])} | {ratio} |"
        )
    python = data["python_ms_per_vector_step"]
    lines += [
        "",
        "| ratio, per round | median (range) |",
        "| --- | --- |",
        *(f"| {item['label']} | {_median_range(item, 3)} |" for item in data["ratios"].values()),
        f"| (d) Python per N = 64 vector step [ms] | {_median_range(python, 3)} |",
        f"| (d) its share of the vector step | {_median_range(python['share_of_step'], 3)} |",
    ]
    return "\n".join(lines)


BLOCKS = {"envs-throughput": envs_paragraph_block, "envs-throughput-table": envs_table_block}
"""The generated blocks of README and the Performance page (``tools/pages.py``)."""
