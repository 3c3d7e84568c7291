"""A text progress bar on stderr for runs that take more than a moment."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TextIO


class Progress:
    """A text progress bar on stderr: one bar for one run, an aggregate line for several.

    On a terminal the line is redrawn at most every 0.1 s; elsewhere a line is written at
    each tenth of the total.

    Parameters
    ----------
    labels : Sequence[str]
        The runs' names (controllers).
    stream : TextIO or None
        Where to draw (None: nothing is drawn).
    duration_s : float
        The simulated duration of a run [s], for the single-run line.
    """

    WIDTH = 24

    def __init__(self, labels: Sequence[str], stream: TextIO | None, duration_s: float) -> None:
        self.fraction = dict.fromkeys(labels, 0.0)
        self.stream = stream
        self.duration_s = duration_s
        self.tty = bool(stream is not None and stream.isatty())
        self.last_draw = 0.0
        self.last_decile = -1
        self.start = time.perf_counter()

    def update(self, label: str, fraction: float) -> None:
        """Set one run's progress and redraw when it is time.

        Parameters
        ----------
        label : str
            One of the labels.
        fraction : float
            Its fraction done, clipped to [0, 1] [-].
        """
        if self.stream is None:
            return
        self.fraction[label] = min(1.0, max(0.0, float(fraction)))
        now = time.perf_counter()
        total = sum(self.fraction.values()) / len(self.fraction)
        if self.tty:
            if now - self.last_draw < 0.1 and total < 1.0:
                return
            self.last_draw = now
            self.stream.write("\r" + self._line(total) + "\x1b[K")
        else:
            decile = math.floor(total * 10 + 1e-9)
            if decile == self.last_decile:
                return
            self.last_decile = decile
            self.stream.write(self._line(total) + "\n")
        self.stream.flush()

    def _line(self, total: float) -> str:
        filled = round(total * self.WIDTH)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        elapsed = time.perf_counter() - self.start
        if len(self.fraction) == 1:
            (label,) = self.fraction
            simulated = total * self.duration_s
            return (
                f"{label} [{bar}] {100 * total:3.0f}%  {simulated:.1f}/{self.duration_s:g} s "
                f"simulated, {elapsed:.0f} s elapsed"
            )
        each = "  ".join(f"{k} {100 * f:3.0f}%" for k, f in self.fraction.items())
        return f"[{bar}] {100 * total:3.0f}%  {each}  ({elapsed:.0f} s elapsed)"

    def close(self) -> None:
        """End the terminal's line (nothing to do off a terminal)."""
        if self.stream is not None and self.tty:
            self.stream.write("\n")
            self.stream.flush()
