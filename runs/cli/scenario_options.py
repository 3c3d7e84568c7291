"""The options ``run`` and ``compare`` share: the scenario, its overrides, the output folder."""

from __future__ import annotations

import argparse

from odin_sim.runs.config.overrides import read_overrides_file


def add_scenario_options(p: argparse.ArgumentParser, several: bool = False) -> None:
    """The options of ``run`` and ``compare``: the scenario, --out, --seed, --overrides, --set,
    -q.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    several : bool
        Whether the command takes one or more scenarios (``compare``: ``args.scenario`` is then
        a list) rather than one.
    """
    if several:
        p.add_argument(
            "scenario",
            metavar="SCENARIO",
            nargs="+",
            help="one or more scenarios, each a name (see 'list') or the path of a scenario "
            ".toml file; several are run one after the other by the same worker processes, "
            "each with the outputs it has alone",
        )
    else:
        p.add_argument(
            "scenario",
            metavar="SCENARIO",
            help="a scenario name (see 'list') or the path of a scenario .toml file",
        )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: out/<scenario>); files of the same names are replaced"
        + ("; with several scenarios, DIR/<scenario> for each" if several else ""),
    )
    p.add_argument(
        "--seed",
        type=int,
        metavar="N",
        help="random seed (the scenario's 'seed'; it also seeds a noise current without "
        "a seed of its own)",
    )
    p.add_argument(
        "--overrides",
        metavar="FILE",
        help="a TOML file of scenario overrides (the keys of --set, e.g. "
        "odin-sim tune's best.toml), applied before --set",
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a scenario field, e.g. --set duration_s=20 --set "
        "velocity_feedback=ground --set current.window.start_s=5; an entry of [[faults]] "
        "by its index from 0: --set faults.0.at_s=60; VALUE is a TOML value "
        "(a bare word is a string); repeatable",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary")


def overrides(args: argparse.Namespace) -> list[str]:
    """The scenario overrides of ``--overrides FILE``, then ``--set``, then ``--seed``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    list[str]
        ``dotted.key=value`` strings in that order (a later one wins).
    """
    found = read_overrides_file(args.overrides) if args.overrides else []
    found += list(args.set or [])
    if args.seed is not None:
        found.append(f"seed={args.seed}")
    return found
