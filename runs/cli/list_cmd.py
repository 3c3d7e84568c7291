"""``odin-sim list``: the shipped scenarios, campaigns and tunings, and the controllers."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

from odin_sim.control import registry
from odin_sim.runs.config.campaign import CampaignError, campaign_names, load_campaign
from odin_sim.runs.config.scenario import ScenarioError, load_scenario, scenario_names
from odin_sim.runs.config.tuning import TuningError, load_tuning, tuning_names


def add_parser(commands: Any) -> None:
    """Register ``list`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``list``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "list",
        help="list the shipped scenarios, campaigns and tunings, and the controllers",
        description="List the shipped scenarios, campaigns and tunings, and the controllers, "
        "one line each under its own heading.",
    )
    p.set_defaults(func=command)


def _shipped_files() -> list[tuple[str, list[tuple[str, str]]]]:
    """Every shipped scenario, campaign and tuning (name, one-line description), by kind.

    A shipped file that does not load is listed with the reason instead of its description
    (it is a packaging defect, not the user's: ``list`` still prints everything else).
    """

    def described(names: Sequence[str], load: Callable[[str], Any], error: type) -> list:
        rows = []
        for name in names:
            try:
                description = load(name).description
            except error as exc:
                description = f"(invalid: {exc})"
            rows.append((name, description))
        return rows

    return [
        (
            "scenarios",
            described(
                scenario_names(), lambda n: load_scenario(n, check_vehicle=False), ScenarioError
            ),
        ),
        (
            "campaigns",
            described(
                campaign_names(), lambda n: load_campaign(n, check_scenarios=False), CampaignError
            ),
        ),
        (
            "tunings",
            described(tuning_names(), lambda n: load_tuning(n, check_scenario=False), TuningError),
        ),
    ]


def command(args: argparse.Namespace) -> int:
    """Print the listing; returns the exit status (0).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``list`` has no options).

    Returns
    -------
    int
        0.
    """
    sections = [*_shipped_files(), ("controllers", list(registry.controller_table()))]
    width = max(len(name) for _, rows in sections for name, _ in rows)
    for heading, rows in sections:
        print(f"{heading}:")
        for name, description in rows:
            print(f"  {name:<{width}}  {description}")
    return 0
