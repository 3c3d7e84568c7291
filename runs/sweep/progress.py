"""The progress line of a campaign: runs done of the total, failures, throughput, time left."""

from __future__ import annotations

import time
from typing import TextIO


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


class SweepProgress:
    """``[####----] 40/120 runs, 1 failed, 52.3 runs/min, 1.5 min left`` on a stream.

    On a terminal the line is redrawn at most 10 times a second; otherwise a line is printed
    at every tenth of the runs. Throughput counts only the runs of this session [runs/min].

    Parameters
    ----------
    total : int
        The campaign's runs.
    done : int
        Runs already done (reused from a partial run).
    stream : TextIO or None
        Where the line goes (None: nowhere).
    """

    WIDTH = 24

    def __init__(self, total: int, done: int, stream: TextIO | None) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.first = done
        self.stream = stream
        self.tty = bool(stream is not None and stream.isatty())
        self.start = time.perf_counter()
        self.last_draw = 0.0
        self.last_tenth = -1
        self.draw(force=True)

    def update(self, failed: bool) -> None:
        """One more run finished (``failed``: its status is not ok).

        Parameters
        ----------
        failed : bool
            Whether its status is not ok.
        """
        self.done += 1
        self.failed += int(failed)
        self.draw()

    def line(self) -> str:
        """The progress line (without a newline).

        Returns
        -------
        str
            Bar, runs done of the total, failures, this session's throughput [runs/min],
            the time left and elapsed (s, min or h).
        """
        elapsed = time.perf_counter() - self.start
        fraction = self.done / self.total if self.total else 1.0
        bar = "#" * round(fraction * self.WIDTH)
        bar += "-" * (self.WIDTH - len(bar))
        session = self.done - self.first
        if session and elapsed > 0:
            rate = 60.0 * session / elapsed
            left = f"{_duration((self.total - self.done) / (rate / 60.0))} left"
            speed = f"{rate:.1f} runs/min"
        else:
            speed, left = "- runs/min", "time left unknown"
        return (
            f"[{bar}] {self.done}/{self.total} runs, {self.failed} failed, {speed}, {left} "
            f"({_duration(elapsed)} elapsed)"
        )

    def draw(self, force: bool = False) -> None:
        """Write the line when it is time (a terminal: 0.1 s since the last; else a tenth more).

        Parameters
        ----------
        force : bool
            Write it now.
        """
        if self.stream is None:
            return
        now = time.perf_counter()
        if self.tty:
            if not force and now - self.last_draw < 0.1 and self.done < self.total:
                return
            self.last_draw = now
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            tenth = int(10 * self.done / self.total) if self.total else 10
            if not force and tenth == self.last_tenth:
                return
            self.last_tenth = tenth
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the terminal's line (nothing to do off a terminal)."""
        if self.stream is not None and self.tty:
            self.stream.write("\n")
            self.stream.flush()
