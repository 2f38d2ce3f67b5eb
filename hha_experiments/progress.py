"""The one progress bar of the command line (stderr), for steps of a run or cases of a sweep."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO


class ProgressBar:
    """A plain stderr bar: ``label [####    ] 42.0% 3.1 s`` plus an optional note.

    It appears once the work has taken more than ``delay`` s (short runs print nothing)
    and redraws at most every ``interval`` s (always at the end). On a terminal it
    redraws one line in place (``\r``); into a pipe or a file it writes plain lines, at
    most one every ``max(interval, PIPE_INTERVAL)`` s, so a log holds readable lines.
    :meth:`update` takes the count done; as a step observer (``bar(n, t)``) it counts
    step n as done.
    """

    PIPE_INTERVAL = 2.0
    """Least time between two lines into a pipe or a file, s."""

    def __init__(
        self, label: str, total: int, delay: float = 1.0, interval: float = 0.2,
        stream: TextIO | None = None,
    ) -> None:  # fmt: skip
        """label: what runs; total: steps or cases; delay, interval: s; stream: stderr."""
        self.label, self.total = label, max(int(total), 1)
        self.delay, self.interval = delay, interval
        self.stream = stream or sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty()) if callable(isatty) else False
        if not self.terminal:
            self.interval = max(interval, self.PIPE_INTERVAL) if interval > 0 else 0.0
        self.start = time.monotonic()
        self.last = -math.inf
        self.shown = False

    def __call__(self, n: int, _t: float = 0.0) -> None:
        """Step observer: step ``n`` (0-based) is done."""
        self.update(n + 1)

    def update(self, done: int, note: str = "") -> None:
        """Redraw with ``done`` of ``total`` finished; ``note`` goes after the bar."""
        now = time.monotonic()
        elapsed = now - self.start
        if elapsed < self.delay or (now - self.last < self.interval and done < self.total):
            return
        self.shown, self.last = True, now
        frac = min(done / self.total, 1.0)
        bar = "#" * int(30 * frac)
        line = f"{self.label:9s} [{bar:<30s}] {100 * frac:5.1f}% {elapsed:5.1f} s{note}"
        self.stream.write(f"\r{line}" if self.terminal else f"{line}\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line if it was shown (on a terminal)."""
        if self.shown and self.terminal:
            self.stream.write("\n")
            self.stream.flush()
