"""The limits on the sizes and magnitudes of every input file, in one place, with their units.

A value past one of these would allocate or loop without bound (a count), or overflow the
float arithmetic of a path or a current into inf and NaN (a magnitude). The loaders check them
up front, before anything is expanded or allocated, and refuse with one line that gives the
estimate beside the limit (:func:`over_limit`). Each limit leaves the shipped files room to
spare; the largest shipped value is in brackets.

==========================  ==============  =====================================================
limit                       value           what it bounds [the largest shipped value]
==========================  ==============  =====================================================
MAX_PHYSICS_STEPS           1e9 steps       duration_s / timestep_s of a scenario [4.76e6: survey]
MAX_STEPS_PER_TICK          100 steps       physics steps per control tick, 1 / (control_rate_hz
                                            · timestep_s): a chunk's current inputs hold
                                            30 000 ticks × this × 48 bytes, 144 MB [1]
MAX_RECORD_SAMPLES          1e8 samples     recorded samples of one run, duration_s ·
                                            record_rate_hz (about 45 GB of .rrd) [23 801: survey]
MAX_LAWNMOWER_LEGS          10 000 legs     path.legs [11: survey]
MAX_DURATION_S              1e9 s           a run's duration_s and every path duration (ramps,
                                            approach, line, a helix's period): 31.7 years; T³
                                            of a minimum-jerk timing stays finite [4760 s]
MAX_DISTANCE_M              1e7 m           every position, length, radius and region size of
                                            a scenario, |x| (10 000 km) [200 m: survey's legs]
MAX_SPEED_MPS               1000 m/s        a path's speed and every current speed [0.5 m/s]
MAX_RUNS                    100 000 runs    a campaign's controllers × seeds × grid combinations
                                            × samples; a tuning's trials × seeds [800:
                                            paper-monte-carlo; 32: the tunings]
MAX_GRID_COMBINATIONS       1000            a campaign's grid product, each one loaded as a
                                            scenario before any run [48: thruster-faults]
MAX_TUNING_TRIALS           10 000 trials   a tuning's trials, batch and ``--trials`` [32]
MAX_FILE_BYTES              256 KiB         a scenario, campaign, tuning or overrides file, read
                                            whole and parsed as TOML (0.3 s per 500 kB)
                                            [6389 bytes: paper-sine-noise-sensed]
==========================  ==============  =====================================================

The magnitudes keep every product the paths and currents compute finite: a lawnmower of
10 000 legs 1e7 m long and 1e7 m apart spans 1e11 m, and a speed of 1000 m/s squared is 1e6.
What is finite but physically absurd (a 1e7 m/s² desired acceleration) is left to the run,
which reports an unstable simulation as such.

Rules relative to the physics step scale with ``timestep_s`` and are the scenario loader's
(``runs.config.scenario``): every path duration >= timestep_s, a sine current's frequency <= the
step's Nyquist frequency 1 / (2 timestep_s), a tidal period >= 2 timestep_s, noise time
constants >= timestep_s, a lawnmower's turn at least one step long (spacing_m >=
2 speed_mps timestep_s / π), a sensor rate dividing the control rate.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "MAX_DISTANCE_M",
    "MAX_DURATION_S",
    "MAX_FILE_BYTES",
    "MAX_GRID_COMBINATIONS",
    "MAX_LAWNMOWER_LEGS",
    "MAX_PHYSICS_STEPS",
    "MAX_RECORD_SAMPLES",
    "MAX_RUNS",
    "MAX_SPEED_MPS",
    "MAX_STEPS_PER_TICK",
    "MAX_TUNING_TRIALS",
    "file_size_reason",
    "over_limit",
]

MAX_PHYSICS_STEPS = 10**9
"""Most physics steps one run may take, duration_s / timestep_s [steps] (1e6 s, 11.6 days,
at 1 ms). A limit on what can be run: at the measured 3.5-7.4 µs per step a run of 1e9 steps
costs 1-2 hours of CPU per controller."""

MAX_STEPS_PER_TICK = 100
"""Most physics steps per control tick [steps] (a 10 Hz controller at 1 ms): the loop samples
the current at every physics step of a chunk of 30 000 ticks
(``runs.loop.closed_loop.CHUNK_TICKS``), 48 bytes a step."""

MAX_RECORD_SAMPLES = 10**8
"""Most recorded samples of one run [samples] (about 45 GB of recording at 450 bytes each)."""

MAX_LAWNMOWER_LEGS = 10_000
"""Most legs of a lawnmower path [legs] (its segments are built and searched as tables)."""

MAX_DURATION_S = 1e9
"""Longest run and path duration [s] (31.7 years)."""

MAX_DISTANCE_M = 1e7
"""Largest |value| of a position, length, radius or region size [m] (10 000 km)."""

MAX_SPEED_MPS = 1000.0
"""Largest path speed and current speed [m/s]."""

MAX_RUNS = 100_000
"""Most runs of one campaign or tuning [runs] (the result table holds one row per run)."""

MAX_GRID_COMBINATIONS = 1000
"""Most grid combinations of one campaign [-] (each is loaded as a scenario up front)."""

MAX_TUNING_TRIALS = 10_000
"""Most trials of one tuning [trials] (its ``trials``, its ``batch`` and ``--trials``)."""


MAX_FILE_BYTES = 256 * 1024
"""Largest input file [bytes] (a TOML file is read whole, and its values parsed again as
overrides: Python's tomllib takes about 0.3 s per 500 kB)."""


def file_size_reason(path: Path) -> str | None:
    """None if the file at ``path`` is within MAX_FILE_BYTES (or cannot be sized: the reader
    reports that), else the reason of the refusal.

    Parameters
    ----------
    path : Path
        The input file.

    Returns
    -------
    str or None
        ``"expected at most 262144 bytes (common.limits.MAX_FILE_BYTES), got the file's size
        = <n> bytes"``, or None.
    """
    try:
        size = path.stat().st_size
    except (OSError, ValueError):
        return None
    return over_limit(size, "MAX_FILE_BYTES", "bytes", "the file's size")


def over_limit(estimate: float, limit_name: str, what: str, formula: str = "") -> str | None:
    """None if ``estimate`` is within the limit named ``limit_name`` (e.g. ``"MAX_RUNS"``),
    else the reason of the refusal: the limit, its name, and the estimate with the
    ``formula`` it came from.

    Example: ``over_limit(4e8, "MAX_RUNS", "runs", "4 controllers × 100000000 seeds")`` ->
    ``"expected at most 100000 runs (common.limits.MAX_RUNS), got 4 controllers × 100000000
    seeds = 400000000 runs"`` (an integer estimate is printed exactly, a float to 4 digits).
    NaN counts as over every limit.

    Parameters
    ----------
    estimate : float
        The quantity to check, in the limit's unit (``what``).
    limit_name : str
        The name of a constant of this module, e.g. ``"MAX_RUNS"``.
    what : str
        The unit, plural (``"runs"``, ``"bytes"``).
    formula : str
        How the estimate was reached, printed before it (empty: the value alone).

    Returns
    -------
    str or None
        The reason, or None within the limit.
    """
    limit = globals()[limit_name]
    if estimate <= limit:
        return None
    shown = f"{limit:g}" if isinstance(limit, float) else f"{limit}"
    value = f"{estimate}" if isinstance(estimate, int) else f"{estimate:.4g}"  # counts exact
    got = f"{formula} = {value}" if formula else value
    return f"expected at most {shown} {what} (common.limits.{limit_name}), got {got} {what}"
