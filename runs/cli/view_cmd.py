"""``odin-sim view``: open recordings in the Rerun viewer (native, or the web viewer)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from odin_sim.runs.outputs.viewer import view

DEFAULT_PORT = 9876
"""gRPC port of the web viewer's data."""
DEFAULT_WEB_VIEWER_PORT = 9090
"""HTTP port of the web viewer."""


def add_parser(commands: Any) -> None:
    """Register ``view`` on the CLI's sub-command parsers.

    Parameters
    ----------
    commands : Any
        ``ArgumentParser.add_subparsers()``'s object; ``view``'s parser is added to it, its
        ``func`` the command below.
    """
    p = commands.add_parser(
        "view",
        help="open recordings in the Rerun viewer",
        description="Open a .rrd recording, or every .rrd in a directory, in the Rerun viewer.",
    )
    p.add_argument("path", metavar="PATH", help="a .rrd file or a directory of them")
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on 127.0.0.1 "
        "and print its URL instead of opening the native viewer",
    )
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        metavar="P",
        help=f"gRPC port of the web viewer's data (default {DEFAULT_PORT}; 0: any free port)",
    )
    p.add_argument(
        "--web-viewer-port",
        type=int,
        default=DEFAULT_WEB_VIEWER_PORT,
        metavar="W",
        help=f"HTTP port of the web viewer (default {DEFAULT_WEB_VIEWER_PORT}; 0: any free port)",
    )
    p.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """Open the viewer (``runs.outputs.viewer.view``); returns its exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: the path, ``--web`` and the ports.

    Returns
    -------
    int
        The viewer's exit status.
    """
    return view(Path(args.path), args.web, args.port, args.web_viewer_port)
