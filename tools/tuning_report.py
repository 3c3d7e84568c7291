"""Tuning results: the four shipped tunings' fronts on one figure, and their numbers.

    python tools/tuning_report.py TUNE_DIR

TUNE_DIR holds one finished ``odin-sim tune <controller> --out TUNE_DIR/<controller>`` folder
per shipped tuning. This writes ``docs/results/tuning/``: each folder's ``trials.parquet``,
``pareto.csv`` and ``best.toml`` copied under ``<controller>/``; ``best-all.toml``, the four
best.toml files in one overrides file (for ``compare --overrides``); ``fronts.png``: every
complete trial's force RMS [N] against its max error [m] (window figures, the common metrics
of the four studies), each controller's non-dominated set in those two as a line, its default
(Table 2) gains as a diamond and its best.toml as a star; ``summary.json``: per controller,
the default gains' and the best trial's figures, and the least force RMS among the trials
whose max error is within the 0.2 m region plus 0.02 m (the region tuning's constraint,
applied to every controller's error). ``BLOCKS`` renders the results page's tables from
those files and the case (b) reruns in ``docs/results/tuning/sine-*/`` (``tools/pages.py``).
"""

from __future__ import annotations

import json
import shutil
import sys
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from odin_sim.runs.sweep.stats import pareto_front

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs" / "results" / "tuning"
CONTROLLERS = ("smc", "fuzzy_smc", "stsmc", "region_stsmc")
COLOURS = {"smc": "#4E79A7", "fuzzy_smc": "#F28E2B", "stsmc": "#E15759", "region_stsmc": "#59A14F"}
WITHIN_M = 0.2 + 0.02
"""Max error that keeps the promise [m]: the 0.2 m region plus the region tuning's 0.02 m
excess (a point controller's max_excess_m is its whole error, so the error is compared)."""
KEPT = ("force_rms_N", "max_error_m", "max_excess_m", "inside_region_fraction", "force_norm_N")


def _worst(row: dict, name: str, seeds: list[str]) -> float:
    values = [row[f"seed={s}.{name}"] for s in seeds]
    return max(values) if name != "inside_region_fraction" else min(values)


SYMBOLS = {"K": "K", "lam": "λ", "lam_p": "λ_p", "k_s": "k_s", "kappa": "κ", "alpha": "α"}
"""The gains' symbols as the paper writes them."""


def _gain(value: float) -> str:
    return (
        f"{value:.2g}"
        if abs(value) < 0.1
        else f"{value:.2f}"
        if abs(value) < 10
        else (f"{value:.3g}")
    )


def _figures(m: dict, region: bool) -> str:
    """Force RMS [N] and max error [m] (and, for the region controller, the inside share)."""
    text = f"{m['force_rms_N']:.3f} N, {m['max_error_m']:.3f} m"
    return text + (f", {round(100 * m['inside_region_fraction'], 1):g} % inside" if region else "")


def fronts_block(context) -> str:
    """Per controller: Table 2 gains, the chosen best.toml, and the least force within 0.22 m
    (``docs/results/tuning/summary.json``)."""
    summary = json.loads((context.results / "tuning" / "summary.json").read_text())
    lines = [
        "| controller | Table 2 gains | best.toml (least force on the front) "
        f"| least force within {WITHIN_M:g} m |",
        "|" + " --- |" * 4,
    ]
    for c in CONTROLLERS:
        s = summary[c]
        region = c == "region_stsmc"
        least = s["least_force_within_region"]
        if least is None:
            within = "none"
        elif least["trial"] == s["best_trial"]:
            within = "the same trial"
        else:
            within = _figures(least, region)
        if least is not None:
            gains = ", ".join(
                f"{SYMBOLS.get(k.removeprefix('gain.'), k)} = {_gain(v)}"
                for k, v in least["gains"].items()
            )
            within += f" ({gains})"
        lines.append(
            f"| {c} | {_figures(s['default_gains'], region)} | {_figures(s['best'], region)} "
            f"| {within} |"
        )
    return "\n".join(lines)


def sine_block(context) -> str:
    """Case (b) with the default and the tuned gains (``docs/results/tuning/sine-*/``)."""
    lines = [
        "| controller | gains | force RMS [N] | force 2-norm [N] | max error [m] "
        "| beyond region [m] | inside [-] |",
        "|" + " --- |" * 7,
    ]
    runs = {
        label: json.loads((context.results / "tuning" / folder / "metrics.json").read_text())[
            "runs"
        ]
        for label, folder in (("Table 2", "sine-default"), ("tuned", "sine-tuned"))
    }
    for c in ("stsmc", "region_stsmc"):
        for label, by_controller in runs.items():
            m = by_controller[c]
            lines.append(
                f"| {c} | {label} | {m['force_rms_N']:.3f} | {m['force_norm_N']:.1f} "
                f"| {m['max_error_m']:.3f} | {m['max_excess_m']:.3f} "
                f"| {m['inside_region_fraction']:.3f} |"
            )
    return "\n".join(lines)


BLOCKS = {"tuning-fronts": fronts_block, "tuning-sine": sine_block}
"""The generated blocks of the results pages (``tools/pages.py``)."""


def main(tune_dir: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna

    DOCS.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    summary: dict[str, object] = {}
    merged: list[str] = []
    for c in CONTROLLERS:
        folder = tune_dir / c
        (DOCS / c).mkdir(exist_ok=True)
        for name in ("trials.parquet", "pareto.csv", "best.toml"):
            shutil.copy2(folder / name, DOCS / c / name)
        rows = pq.read_table(folder / "trials.parquet").to_pylist()
        seeds = sorted({k.split(".")[0][5:] for k in rows[0] if k.startswith("seed=")})
        ok = [r for r in rows if r["state"] == "COMPLETE"]
        fig_pts = {n: np.array([_worst(r, n, seeds) for r in ok]) for n in KEPT}
        x, y = fig_pts["max_error_m"], fig_pts["force_rms_N"]
        ax.scatter(x, y, s=10, alpha=0.35, c=COLOURS[c])
        front = pareto_front(x, y)
        ax.plot(x[front], y[front], "-", c=COLOURS[c], lw=1.6, label=c)
        study = optuna.load_study(
            study_name=c, storage=f"sqlite:///{(folder / 'study.sqlite3').resolve()}"
        )
        ref = study.user_attrs["reference"]["per_seed"]
        ref_worst = {
            n: (max if n != "inside_region_fraction" else min)(m[n] for m in ref.values())
            for n in KEPT
        }
        ax.scatter(
            ref_worst["max_error_m"],
            ref_worst["force_rms_N"],
            marker="D",
            s=55,
            c=COLOURS[c],
            edgecolors="k",
            zorder=5,
        )
        best_gains = tomllib.loads((folder / "best.toml").read_text())
        best = next(
            r
            for r in ok
            if all(abs(r[f"gain.{k.split('.')[-1]}"] - v) == 0 for k, v in best_gains.items())
        )
        best_worst = {n: _worst(best, n, seeds) for n in KEPT}
        ax.scatter(
            best_worst["max_error_m"],
            best_worst["force_rms_N"],
            marker="*",
            s=170,
            c=COLOURS[c],
            edgecolors="k",
            zorder=6,
        )
        inside = [i for i in range(len(ok)) if fig_pts["max_error_m"][i] <= WITHIN_M]
        least = min(inside, key=lambda i: fig_pts["force_rms_N"][i]) if inside else None
        summary[c] = {
            "trials": len(rows),
            "failed": len(rows) - len(ok),
            "seeds": seeds,
            "default_gains": ref_worst,
            "best_trial": best["trial"],
            "best_gains": best_gains,
            "best": best_worst,
            "least_force_within_region": None
            if least is None
            else {
                "trial": ok[least]["trial"],
                **{n: float(fig_pts[n][least]) for n in KEPT},
                "gains": {k: v for k, v in ok[least].items() if k.startswith("gain.")},
            },
            "wall_time_s": sum(float(r["wall_time_s"] or 0.0) for r in rows),
        }
        merged += [
            ln for ln in (folder / "best.toml").read_text().splitlines() if ln.startswith('"')
        ]
    ax.axvline(0.2, c="0.4", ls=":", lw=1)
    ax.text(0.2, ax.get_ylim()[1], " r = 0.2 m", va="top", fontsize=8, color="0.3")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("max error over the window [m] (log)")
    ax.set_ylabel("force RMS over the window [N] (log)")
    ax.set_title("Tuned fronts, paper-constant, water feedback (◆ Table 2 gains, ★ best.toml)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(DOCS / "fronts.png", dpi=110)
    (DOCS / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    header = "# The four shipped tunings' best.toml in one file (tools/tuning_report.py).\n"
    (DOCS / "best-all.toml").write_text(header + "\n".join(merged) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
    import pages  # the results pages from the new data (tools/pages.py, beside this file)

    sys.exit(pages.main([]))
