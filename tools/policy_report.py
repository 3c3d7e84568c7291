"""The learned policy against the region controller: README's "A learned policy" results.

``python tools/policy_report.py [DIR] [--tables-only] [--no-campaign]`` (default DIR
``docs/results/learned_policy``), from the repository root:

1. single runs, ``odin-sim compare`` of :data:`CONTROLLERS` on each case of :data:`CASES`
   (station keeping and the paper's case (a), ideal and realistic sensing, thruster 1 dead
   under the blind and the fault-tolerant allocator), every scenario as shipped; each
   ``metrics.json`` is kept in ``DIR/<case>/``;
2. the 50-seed campaign ``examples/learned_policy_campaign.toml`` (``odin-sim sweep``: the
   current's direction drawn per seed at the paper's 0.0866 m/s, station keeping and case
   (a)) into ``DIR/campaign/`` (runs.parquet, summary.json, summary.md, figures/);
3. ``DIR/energy_vs_error.png``: per campaign run, the thrust energy ∫Σu² dt against the
   distance beyond the region, both controllers;
4. ``DIR/env_returns.json``: the returns in the training environment on the trainer's
   evaluation seeds, of the weights and of the zero action (the floor to beat);
5. ``DIR/summary.md``: every table of the data, also printed; then ``tools/pages.py``.

``--tables-only`` rewrites the tables and the figure from the kept files and runs nothing;
``--no-campaign`` skips step 2 (the tables then read the kept campaign). ``BLOCKS`` renders
README's "A learned policy" from the same data (the trainer's set-up and outcome, stored in
the weights file, and the table of the region controller against the policy), and ``files``
renders ``summary.md`` (``tools/pages.py``, which runs nothing).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pyarrow.parquet as pq

from odin_sim.common.atomic import write_text
from odin_sim.runs import cli

POLICY = "examples/learned_policy.py:Policy"
CONTROLLERS = ("stsmc", "region_stsmc", POLICY)
"""Compared in every case: the point STSMC, the region controller, the policy."""
CAMPAIGN = "examples/learned_policy_campaign.toml"
CASES: dict[str, tuple[str, list[str], str]] = {
    "station-keeping": ("station-keeping", [], "station keeping, ideal sensing"),
    "station-keeping-sensed": (
        "station-keeping", ['sensing.mode="realistic"'], "station keeping, realistic sensing"
    ),
    "paper-constant": ("paper-constant", [], "case (a), ideal sensing"),
    "paper-constant-sensed": ("paper-constant-sensed", [], "case (a), realistic sensing"),
    "paper-constant-fault-blind": (
        "paper-constant-fault", ["thrusters.allocator=pseudo_inverse"],
        "case (a), thruster 1 dead at 150 s, blind allocator",
    ),
    "paper-constant-fault-tolerant": (
        "paper-constant-fault", ["thrusters.allocator=box_qp"],
        "case (a), thruster 1 dead at 150 s, fault-tolerant allocator",
    ),
}  # fmt: skip
"""Case folder → (scenario, overrides, label)."""


def _name(controller: str) -> str:
    return controller.rpartition(":")[2] if ":" in controller else controller


def run_cases(root: Path) -> int:
    """Step 1: each case's ``metrics.json`` into ``root/<case>/``; the exit status."""
    for case, (scenario, overrides, label) in CASES.items():
        print(f"{case}: {label}", flush=True)
        with tempfile.TemporaryDirectory() as scratch:
            out = Path(scratch) / "out"
            argv = ["compare", scenario, "--out", str(out), "--quiet", "--jobs", "2"]
            for controller in CONTROLLERS:
                argv += ["--controller", controller]
            for override in overrides:
                argv += ["--set", override]
            status = cli.main(argv)
            if status != 0:
                return status
            target = root / case
            shutil.rmtree(target, ignore_errors=True)
            target.mkdir(parents=True)
            shutil.copy2(out / "metrics.json", target / "metrics.json")
    return 0


def _row(label: str, name: str, m: dict) -> str:
    whole = m["whole_run"]
    return (
        f"| {label} | {name} | {m['max_error_m']:.3f} | {m['max_excess_m']:.3f} "
        f"| {m['inside_region_fraction']:.2f} | {m['force_norm_N']:.1f} "
        f"| {m['thruster_effort_sq']:.0f} | {whole['thruster_effort_sq']:.0f} "
        f"| {whole['max_excess_m']:.3f} | {m['chattering']:.1f} |"
    )


def case_table(root: Path) -> str:
    """One row per case and controller: the window's figures, and the whole run's."""
    lines = [
        "| case | controller | max error [m] | beyond r [m] | inside [-] | force 2-norm [N] "
        "| thrust energy [N² s] | whole run: thrust energy [N² s] | whole run: beyond r [m] "
        "| chattering [N/s] |",
        "|" + " --- |" * 10,
    ]
    for case, (_, _, label) in CASES.items():
        runs = json.loads((root / case / "metrics.json").read_text())["runs"]
        for controller in CONTROLLERS:
            lines.append(_row(label, _name(controller), runs[_name(controller)]))
    return "\n".join(lines)


def _campaign_rows(root: Path) -> dict:
    table = pq.read_table(root / "campaign" / "runs.parquet").to_pydict()
    return table


METRICS = (
    ("metrics.max_excess_m", "beyond r [m]", 3),
    ("metrics.max_error_m", "max error [m]", 3),
    ("metrics.force_norm_N", "force 2-norm [N]", 1),
    ("metrics.thruster_effort_sq", "thrust energy [N² s]", 0),
)


def _campaign_figures(rows: dict, scenario: str) -> dict[str, dict[str, dict[int, float]]]:
    """Per controller (region_stsmc, Policy) and :data:`METRICS` key: seed → value, over the
    campaign's runs of ``scenario`` that ended ok."""
    per: dict[str, dict[str, dict[int, float]]] = {}
    for controller in ("region_stsmc", "Policy"):
        keep = [
            i for i, (s, c, st) in enumerate(
                zip(rows["scenario"], rows["controller"], rows["status"], strict=True))
            if s == scenario and _name(c) == controller and st == "ok"
        ]  # fmt: skip
        per[controller] = {
            key: {rows["seed"][i]: float(rows[key][i]) for i in keep} for key, _, _ in METRICS
        }
    return per


def paired(per: dict[str, dict[str, dict[int, float]]]) -> dict[str, float]:
    """The paired seeds of :func:`_campaign_figures`: how many, in how many the policy spent
    less thrust energy than region_stsmc, in how many that at no larger excess beyond the
    region, and the median energy ratio policy / region_stsmc [-]."""
    energy = per["region_stsmc"]["metrics.thruster_effort_sq"]
    policy = per["Policy"]["metrics.thruster_effort_sq"]
    excess = (per["region_stsmc"]["metrics.max_excess_m"], per["Policy"]["metrics.max_excess_m"])
    common = sorted(set(energy) & set(policy))
    return {
        "seeds": len(common),
        "less_energy": sum(policy[s] < energy[s] for s in common),
        "less_energy_no_larger_excess": sum(
            policy[s] < energy[s] and excess[1][s] <= excess[0][s] for s in common
        ),
        "median_energy_ratio": float(np.median([policy[s] / energy[s] for s in common])),
    }


def campaign_table(root: Path) -> str:
    """Per scenario and controller over the 50 seeds: median [min, max] of each figure, and
    the share of seeds in which the policy spent less thrust energy than region_stsmc."""
    rows = _campaign_rows(root)
    scenarios = sorted(set(rows["scenario"]))
    header = "| scenario | controller | runs | " + " | ".join(m[1] for m in METRICS) + " |"
    lines = [header, "|" + " --- |" * (3 + len(METRICS))]
    verdicts = []
    for scenario in scenarios:
        per = _campaign_figures(rows, scenario)
        for controller, figures in per.items():
            cells = []
            for key, _, digits in METRICS:
                values = np.array(list(figures[key].values()), dtype=float)
                cells.append(
                    f"{np.median(values):.{digits}f} [{values.min():.{digits}f}, "
                    f"{values.max():.{digits}f}]"
                )
            runs = len(figures[METRICS[0][0]])
            lines.append(f"| {scenario} | {controller} | {runs} | " + " | ".join(cells) + " |")
        pairs = paired(per)
        verdicts.append(
            f"- {scenario}: the policy spent less thrust energy than region_stsmc in "
            f"{pairs['less_energy']} of {pairs['seeds']} paired seeds, less energy at no larger "
            f"excess beyond the region in {pairs['less_energy_no_larger_excess']}; median energy "
            f"ratio policy/region_stsmc {pairs['median_energy_ratio']:.2f}."
        )
    return "\n".join(lines) + "\n\n" + "\n".join(verdicts)


def energy_figure(root: Path) -> None:
    """Step 3: thrust energy against the excess beyond the region, per campaign run."""
    rows = _campaign_rows(root)
    scenarios = sorted(set(rows["scenario"]))
    figure, axes = plt.subplots(1, len(scenarios), figsize=(5 * len(scenarios), 4))
    for axis, scenario in zip(np.atleast_1d(axes), scenarios, strict=True):
        for controller, marker in (("region_stsmc", "o"), ("Policy", "^")):
            keep = [
                i for i, (s, c, st) in enumerate(
                    zip(rows["scenario"], rows["controller"], rows["status"], strict=True))
                if s == scenario and _name(c) == controller and st == "ok"
            ]  # fmt: skip
            axis.scatter(
                [1e3 * rows["metrics.max_excess_m"][i] for i in keep],
                [rows["metrics.thruster_effort_sq"][i] for i in keep],
                marker=marker, s=16, alpha=0.7, label=controller,
            )  # fmt: skip
        axis.set_title(f"{scenario}: 50 current directions (window)", fontsize=10)
        axis.set_xlabel("max distance beyond the 0.2 m region [mm]")
        axis.set_ylabel("thrust energy ∫Σu² dt [N² s]")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(root / "energy_vs_error.png", dpi=110)
    plt.close(figure)


EVAL_SEEDS = range(10_000, 10_020)
"""The trainer's evaluation episodes (tools/train_policy.py's EVAL_SEED …, 20 of them)."""


def env_returns(root: Path) -> dict:
    """The returns in the training environment on the trainer's evaluation seeds, of the
    committed weights (numpy) and of the zero action (no thrust), into
    ``root/env_returns.json``: the floor a learned policy has to beat."""
    import gymnasium as gym

    import odin_sim.envs  # noqa: F401  (registers the environments)

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    import learned_policy

    weights = learned_policy.load_weights(learned_policy.DEFAULT_WEIGHTS)
    env = gym.make("odin_sim/StationKeeping-v0", **weights.training["env_options"])
    result: dict[str, dict] = {}
    for label, act in (
        ("policy", lambda o: learned_policy.policy_action(weights, o)),
        ("zero action", lambda o: np.zeros(6)),
    ):
        returns, excess = [], []
        for seed in EVAL_SEEDS:
            observation, _ = env.reset(seed=seed)
            total, done = 0.0, False
            while not done:
                observation, reward, terminated, truncated, info = env.step(act(observation))
                total += reward
                done = terminated or truncated
            returns.append(total)
            excess.append(info["metrics"]["whole_run"]["max_excess_m"])
        result[label] = {
            "mean_return": float(np.mean(returns)),
            "returns": [float(r) for r in returns],
            "median_max_excess_m": float(np.median(excess)),
        }
    env.close()
    data = {"env_id": "odin_sim/StationKeeping-v0", "seeds": list(EVAL_SEEDS), **result}
    write_text(root / "env_returns.json", json.dumps(data, indent=2) + "\n")
    return data


def summary_page(root: Path) -> str:
    """``summary.md``: the single runs' table, the campaign's, and the training env's returns."""
    returns = json.loads((root / "env_returns.json").read_text())
    return (
        "Single runs (scenarios as shipped; window = the current's window):\n\n"
        + case_table(root)
        + "\n\nCampaign (examples/learned_policy_campaign.toml), median [min, max] over the "
        "seeds, window figures:\n\n" + campaign_table(root) + "\n\n"
        "In the training environment (StationKeeping-v0, the trainer's options), mean return "
        f"over the {len(returns['seeds'])} evaluation seeds (higher is better): policy "
        f"{returns['policy']['mean_return']:.0f}, zero action "
        f"{returns['zero action']['mean_return']:.0f}.\n"
    )


def _grouped(value: float) -> str:
    """A number rounded to an integer, its thousands grouped by spaces: 340 867."""
    return f"{value:,.0f}".replace(",", " ")


def _signed(value: float) -> str:
    """A number rounded to an integer, with a true minus sign: −1119."""
    return f"{value:.0f}".replace("-", "−")


def _g(value: float) -> str:
    """A number as written by hand: no trailing zeros (0.15, 2.5, 30)."""
    return f"{value:g}"


WEIGHTS = Path("examples/learned_policy.npz")
"""The committed weights (``tools/train_policy.py``), under the repository root."""


def training_block(context, folder: str) -> str:
    """README's account of the training: the environment's options, the network, the steps
    and wall time the budget gave, and the returns in the training environment, from the
    weights file's ``training`` record and ``folder/env_returns.json``."""
    path = context.repo / WEIGHTS
    with np.load(path) as weights:
        training = json.loads(str(weights["training"]))
        activation = str(weights["hidden_activation"])
        period = float(weights["period_s"])
    options = training["env_options"]
    hidden = training["hidden"]
    returns = json.loads((context.results / folder / "env_returns.json").read_text())
    rate = training["timesteps"] / training["train_wall_s"]
    stopped = ", stopped by the time budget" if training["stopped_by_budget"] else ""
    effort = "Σ(u_k/u_max)²/8" if options["reward_effort"] == "power" else "Σ(τ_i/τ_max)²/6"
    error = "distance beyond the region" if options["reward_error"] == "region" else "distance"
    direction = {"sphere": "in any direction", "horizontal": "in a horizontal direction"}[
        options["current_direction"]
    ]
    return (
        f"{training['algorithm']} ({training['library']}; {len(hidden)}×{hidden[0]} "
        f"{ {'relu': 'ReLU'}.get(activation, activation) }) on "
        f"`{training['env_id']}`: agent period {_g(options['control_period_s'])} s, start ≤ "
        f"{_g(options['initial_offset_m'])} m from the point, constant current "
        f"0–{_g(options['max_current_mps'])} m/s {direction}, "
        f"{_g(options['duration_s'])} s episodes, reward per step −{_g(options['error_weight'])}"
        f"·({error} [m]) − {_g(options['effort_weight'])}·{effort}. Seed {training['seed']}: "
        f"{_grouped(training['timesteps'])} agent steps in {training['train_wall_s'] / 60:.0f} "
        f"min ({rate:.0f} steps/s on the shared 2-core machine){stopped}. The exported weights "
        f"(`{WEIGHTS.name}`, {path.stat().st_size / 1000:.0f} kB) act every {_g(period)} s. In "
        f"the training environment, over its {len(returns['seeds'])} evaluation seeds, their "
        f"mean return is {_signed(returns['policy']['mean_return'])} against "
        f"{_signed(returns['zero action']['mean_return'])} for no thrust at all (higher is better; "
        f"`env_returns.json`)."
    )


README_ROWS = (
    ("station keeping / realistic sensing", ("station-keeping", "station-keeping-sensed")),
    ("case (a) / realistic sensing", ("paper-constant", "paper-constant-sensed")),
    (
        "case (a), thruster 1 dead: blind / fault-tolerant",
        ("paper-constant-fault-blind", "paper-constant-fault-tolerant"),
    ),
)
"""README's single-run rows: a label and the two cases (of :data:`CASES`) it pairs."""
README_CAMPAIGN = (("station-keeping", "station keeping"), ("paper-constant", "case (a)"))
"""README's campaign rows: the scenario and its label."""


def comparison_block(context, folder: str) -> str:
    """README's table: the region controller against the policy over the current's window,
    the distance beyond the region and the thrust energy, in the single runs and as the
    campaign's medians; then the paired seeds of each campaign."""
    root = context.results / folder
    lines = [
        "| case (scenario as shipped) | region_stsmc beyond r [m] | its energy ∫Σu² [N² s] "
        "| policy beyond r [m] | its energy [N² s] |",
        "|" + " --- |" * 5,
    ]
    for label, cases in README_ROWS:
        runs = [json.loads((root / c / "metrics.json").read_text())["runs"] for c in cases]
        cells = []
        for controller in ("region_stsmc", "Policy"):
            cells.append(" / ".join(f"{r[controller]['max_excess_m']:.3f}" for r in runs))
            cells.append(" / ".join(_grouped(r[controller]["thruster_effort_sq"]) for r in runs))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    rows = _campaign_rows(root)
    verdicts = []
    for scenario, label in README_CAMPAIGN:
        per = _campaign_figures(rows, scenario)
        seeds = len(per["Policy"]["metrics.max_excess_m"])
        cells = []
        for controller in ("region_stsmc", "Policy"):
            excess = np.median(list(per[controller]["metrics.max_excess_m"].values()))
            energy = np.median(list(per[controller]["metrics.thruster_effort_sq"].values()))
            cells += [f"{excess:.3f}", _grouped(energy)]
        lines.append(f"| {seeds} seeds, {label} (median) | " + " | ".join(cells) + " |")
        verdicts.append(_readme_verdict(label, paired(per)))
    return "\n".join(lines) + "\n\nPaired seeds of the campaigns: " + "; ".join(verdicts) + "."


def _readme_verdict(label: str, pairs: dict[str, float]) -> str:
    """README's words for one campaign's paired seeds (:func:`paired`)."""
    less, seeds = pairs["less_energy"], pairs["seeds"]
    both = pairs["less_energy_no_larger_excess"]
    return (
        f"on {label} the policy spent less thrust energy than region_stsmc in {less} of "
        f"{seeds}, at no larger excess in {both}"
    )


BLOCKS = {"policy-training": training_block, "policy-comparison": comparison_block}
"""README's generated blocks of the learned policy (``tools/pages.py``)."""

RESULTS = Path("learned_policy")
"""The data's folder under ``docs/results``."""


def files(results: Path) -> dict[Path, str]:
    """``learned_policy/summary.md``, from its data (``tools/pages.py``)."""
    root = results / RESULTS
    return (
        {root / "summary.md": summary_page(root)} if (root / "env_returns.json").is_file() else {}
    )


def main(argv: list[str] | None = None) -> int:
    """Run the cases and the campaign, write the figure and the tables; the exit status."""
    args = sys.argv[1:] if argv is None else argv
    tables_only = "--tables-only" in args
    no_campaign = tables_only or "--no-campaign" in args
    args = [a for a in args if a not in ("--tables-only", "--no-campaign")]
    root = Path(args[0]) if args else Path("docs/results/learned_policy")
    root.mkdir(parents=True, exist_ok=True)
    if not tables_only:
        status = run_cases(root)
        if status != 0:
            return status
    if not no_campaign:
        campaign = root / "campaign"
        shutil.rmtree(campaign, ignore_errors=True)
        status = cli.main(["sweep", CAMPAIGN, "--out", str(campaign), "--quiet"])
        if status != 0:
            return status
    if not tables_only:
        env_returns(root)
    energy_figure(root)
    text = summary_page(root)
    write_text(root / "summary.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    status = main()
    if status == 0:  # README's blocks from the new data (tools/pages.py, beside this file)
        import pages

        status = pages.main([])
    raise SystemExit(status)
