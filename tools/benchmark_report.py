"""The benchmarks' committed figures: the Gymnasium environments' throughput.

``python benchmarks/envs.py --json docs/results/benchmarks/envs.json`` measures and writes the
data (medians and ranges over interleaved rounds, the load, the set-up); this renders it
(``tools/pages.py``, which runs nothing): README's Gymnasium paragraph and the Performance
page's table, so that the figures they quote are the file's.
"""

from __future__ import annotations

import json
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


def _rates(context) -> tuple[dict, dict[str, float], float]:
    """The data, the median rates [1/s] in physics steps (agent steps × the steps per agent
    step for the environments), and the floor × cores [physics steps/s]."""
    data = json.loads((context.results / ENVS).read_text(encoding="utf-8"))
    per_agent = data["physics_steps_per_agent_step"]
    physics = {
        name: item["median"] * (1 if name in ("floor", "parallel") else per_agent)
        for name, item in data["steps_per_s"].items()
    }
    return data, physics, physics["floor"] * data["numba_threads"]


def envs_paragraph_block(context) -> str:
    """README's sentence of figures: the floor, N = 64 against its target and against the
    bare step of 64 MjData, N = 16, one env, and MarineGym's published figure for scale."""
    data, physics, target = _rates(context)
    agent64 = data["steps_per_s"]["N=64"]["median"]
    ratio = physics["N=64"] / target
    met = "met" if ratio >= data["target"] else "not met"
    return (
        f"`{data['benchmark']}` ({data['date_utc']}, medians of {data['repeats']} rounds, "
        f"{_load(data)}): bare `mj_step` {_three(physics['floor'])} steps/s on one core; "
        f"N = 64 steps {_three(agent64)} agent = {_three(physics['N=64'])} physics steps/s, "
        f"{ratio:.2f} of floor × cores (target {data['target']:.1f}: {met}) and "
        f"{physics['N=64'] / physics['parallel']:.2f} of the bare `mj_step` of 64 MjData in the "
        f"same `prange` ({_three(physics['parallel'])}/s); N = 16: "
        f"{_three(physics['N=16'])}/s; one env (`gym.make`): {_three(physics['single'])}/s. "
        f"For scale, {data['marinegym']}."
    )


def envs_table_block(context) -> str:
    """The Performance page's table: every item's median and range over the rounds, in agent
    and physics steps/s, and its ratio to floor × cores."""
    data, physics, target = _rates(context)
    per_agent = data["physics_steps_per_agent_step"]
    labels = {
        "floor": "bare `mj_step`, one MjData, one core",
        "parallel": "bare `mj_step`, 64 MjData in a `prange`",
        "single": "`gym.make` (one env)",
        **{f"N={n}": f"`make_vec`, N = {n}" for n in SIZES},
    }
    lines = [
        f"{data['date_utc']}, medians of {data['repeats']} interleaved rounds, {_load(data)}; "
        f"{per_agent} physics steps per agent step; floor × cores = {_three(target)} steps/s.",
        "",
        "| item | agent steps/s | physics steps/s | range over the rounds [physics steps/s] "
        "| ÷ floor × cores |",
        "|" + " --- |" * 5,
    ]
    for name, label in labels.items():
        item = data["steps_per_s"][name]
        scale = 1 if name in ("floor", "parallel") else per_agent
        agent = "" if scale == 1 else _three(item["median"])
        lines.append(
            f"| {label} | {agent} | {_three(physics[name])} | {_three(item['min'] * scale)}–"
            f"{_three(item['max'] * scale)} | {physics[name] / target:.2f} |"
        )
    return "\n".join(lines)


BLOCKS = {"envs-throughput": envs_paragraph_block, "envs-throughput-table": envs_table_block}
"""The generated blocks of README and the Performance page (``tools/pages.py``)."""
