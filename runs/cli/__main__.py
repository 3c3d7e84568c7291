"""``python -m odin_sim.runs.cli``: the ``odin-sim`` command."""

import sys

from odin_sim.runs.cli import main

sys.exit(main())
