"""The one progress bar of the command line (stderr), for steps of a run or cases of a sweep."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO


class ProgressBar:
    """A plain stderr bar: ``label [####    ] 42.0% 3.1 s`` plus an optional note.

    It appears once the work has taken more than ``delay`` s (short runs print nothing)
    and redraws at most every ``interval`` s (always at the end). :meth:`update` takes
    the count done; as a step observer (``bar(n, t)``) it counts step n as done.
    """

    def __init__(
        self, label: str, total: int, delay: float = 1.0, interval: float = 0.2,
        stream: TextIO | None = None,
    ) -> None:  # fmt: skip
        """label: what runs; total: steps or cases; delay, interval: s; stream: stderr."""
        self.label, self.total = label, max(int(total), 1)
        self.delay, self.interval = delay, interval
        self.stream = stream or sys.stderr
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
        self.stream.write(
            f"\r{self.label:9s} [{bar:<30s}] {100 * frac:5.1f}% {elapsed:5.1f} s{note}"
        )
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line if it was shown."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
