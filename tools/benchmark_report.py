"""The benchmarks' committed figures: the Gymnasium environments' throughput, and what a new
user waits for.

``python benchmarks/envs.py --json docs/results/benchmarks/envs.json`` and ``python
benchmarks/first_run.py --against OTHER/bin/odin-sim --json
docs/results/benchmarks/first_run.json`` measure and write the data (every interleaved round's
rates or times, their medians and ranges, the envs' ratios taken per round, the load, the
set-up); this renders it (``tools/pages.py``, which runs nothing): README's Gymnasium paragraph
and its expected times beside the main job, and the Performance page's tables, so that the
figures they quote are the file's. A throughput ratio quoted is the median of the rounds'
ratios (and their range), never a ratio of medians measured at other moments.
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


FIRST_RUN = Path("benchmarks/first_run.json")
"""The first and later commands' times, under ``docs/results``."""


def _first_run(context) -> dict:
    return json.loads((context.results / FIRST_RUN).read_text(encoding="utf-8"))


def _wall(item: dict, note: str = "") -> str:
    """A median wall time and its range [s], with a note: 9.8 s (9.5–10.4; note); one sample
    alone: 9.8 s (note)."""
    wall = item["wall_s"]
    spread = f"{wall['min']:.1f}–{wall['max']:.1f}" if wall["min"] != wall["max"] else ""
    inside = "; ".join(part for part in (spread, note) if part)
    return f"{wall['median']:.1f} s ({inside})" if inside else f"{wall['median']:.1f} s"


def _rounds(n: int) -> str:
    return f"{n} round{'' if n == 1 else 's'}"


def first_run_expected_block(context) -> str:
    """README's expected times beside the main job: the first and later one command, the two
    commands, and the physics floor."""
    data = _first_run(context)
    this = data["this"]
    one, two = this["main_job"]["one command"], this["main_job"]["two commands"]
    floor = this["floor"]
    cold = this["cold"]["main job"]
    first = _wall(cold, f"the kernels compile once; {_rounds(data['cold_repeats'])}")
    later = _wall(one, f"medians of {_rounds(data['repeats'])}")
    steps = f"{floor['steps'] // floor['runs']:,}".replace(",", " ")
    ratio = one["wall_s"]["median"] / floor["wall_s"]
    return (
        f"Expected on this project's 2-core machine (`{data['benchmark']}`, {data['date_utc']}, "
        f"load average {data['load_before'][0]:.1f} before and {data['load_after'][0]:.1f} "
        f"after): the first time about {first}, later about {later}. The two compares of each "
        f"scenario alone, one after the other (the same files), take {_wall(two)}. The physics "
        f"floor of the eight runs is {floor['wall_s']:.1f} s on {data['cpus']} cores "
        f"({floor['runs']} runs × {steps} steps × {floor['mj_step_us']:.2f} µs of a bare "
        f"`mj_step`, measured in the same rounds): the one command takes {ratio:.1f} times it."
    )


def first_run_other_block(context) -> str:
    """README's and Getting started's times of the other commands: the first ``odin-sim
    run`` (a fresh cache) and a later 270 s one, from the same benchmark run."""
    data = _first_run(context)
    this = data["this"]
    first = _wall(this["cold"]["run"], f"a fresh cache; {_rounds(data['cold_repeats'])}")
    later = _wall(this["breakdown"]["run region_stsmc, 270 s"], _rounds(data["repeats"]))
    return (
        f"The first `odin-sim run` takes about {first}, a later 270 s `odin-sim run` about "
        f"{later}: `{data['benchmark']}`, in the rounds of the main job's times."
    )


def _cell(item: dict, key: str) -> str:
    value = item[key]
    return f"{value['median']:.2f} ({value['min']:.2f}–{value['max']:.2f})"


def _form(data: dict, name: str) -> str:
    """The form of ``name``'s main job: one command where its compare takes several scenarios."""
    return "one command" if "one command" in data[name]["main_job"] else "two commands"


def _label(data: dict, name: str, table: str, item: str) -> str:
    """An item's label: the cold main job names its form; a ratio across forms says so."""
    across = name == "this" and "other" in data and _form(data, "this") != _form(data, "other")
    if table in ("cold", "warm") and item == "main job":
        note = " (ratios to other's two commands)" if across else ""
        return f"main job ({_form(data, name)}){note}"
    if across and _counterpart(data, table, item) != item:
        return f"{item} (ratios to other's two commands)"
    return item


def _counterpart(data: dict, table: str, item: str) -> str:
    """The other install's item a ratio divides by: the main job's two commands for this
    install's one command when the other install has no one command (README's main job
    before it), else the same item."""
    if table == "main_job" and item == "one command" and _form(data, "other") != item:
        return "two commands"
    return item


def first_run_table_block(context) -> str:
    """The Performance page's table: every command and fixed cost the benchmark times, per
    install, with its ratio to the other install's in the same rounds."""
    data = _first_run(context)
    names = [n for n in ("this", "other") if n in data]
    lines = [
        f"{data['date_utc']}, {data['repeats']} rounds ({data['cold_repeats']} with the cold "
        f"commands), load average {data['load_before'][0]:.1f} before and "
        f"{data['load_after'][0]:.1f} after; `this` = `{data['executables']['this']}`"
        + (f", `other` = `{data['executables']['other']}`" if "other" in data else "")
        + "; medians (least–most) [s].",
        "",
        "| install: item | wall [s] | CPU [s] | wall / other | CPU / other |",
        "|" + " --- |" * 5,
    ]
    if "ab" in data:
        lines[1:1] = ["", _ab_sentence(data["ab"])]
    tables = (("cold", "first, "), ("warm", "later, "), ("main_job", "main job, warm, "),
              ("breakdown", "warm "), ("fixed", "a process: "))  # fmt: skip
    for name in names:
        for table, prefix in tables:
            for item, times in data[name][table].items():
                ratio = ["–", "–"]
                if name == "this" and "other" in data:
                    theirs = data["other"][table].get(_counterpart(data, table, item))
                    if theirs:
                        ratio = [f"{times[k]['median'] / theirs[k]['median']:.2f}"
                                 for k in ("wall_s", "cpu_s")]  # fmt: skip
                label = _label(data, name, table, item)
                lines.append(
                    f"| {name}: {prefix}{label} | {_cell(times, 'wall_s')} "
                    f"| {_cell(times, 'cpu_s')} | {ratio[0]} | {ratio[1]} |"
                )
    for name in names:
        floor = data[name]["floor"]
        for form, times in data[name]["main_job"].items():
            lines.append(
                f"| {name}: main job ({form}) ÷ physics floor ({floor['wall_s']:.2f} s wall, "
                f"{floor['cpu_s']:.2f} s CPU; bare `mj_step` {floor['mj_step_us']:.2f} µs) "
                f"| {times['wall_s']['median'] / floor['wall_s']:.2f} "
                f"| {times['cpu_s']['median'] / floor['cpu_s']:.2f} | | |"
            )
    return "\n".join(lines)


def _ab_sentence(ab: dict) -> str:
    """The back-to-back pairs of ``--ab``: their ratio and each install's walls."""
    pairs, ratio = len(ab["pairs"]), ab["ratio"]
    return (
        f"Back to back (`--ab`, {pairs} pairs of the main job as one command, alternating which "
        f"goes first): `this` ÷ `other` {ratio['median']:.2f} ({ratio['min']:.2f}–"
        f"{ratio['max']:.2f}), `this` faster in {ab['this_faster']} of {pairs}; `this` "
        f"{_wall({'wall_s': ab['this_wall_s']})}, `other` {_wall({'wall_s': ab['other_wall_s']})}."
    )


BLOCKS = {
    "envs-throughput": envs_paragraph_block,
    "envs-throughput-table": envs_table_block,
    "first-run-expected": first_run_expected_block,
    "first-run-other": first_run_other_block,
    "first-run-table": first_run_table_block,
}
"""The generated blocks of README and the Performance page (``tools/pages.py``)."""
