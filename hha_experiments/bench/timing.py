"""Timings: the median and spread of repeated batches of calls, us."""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Median and spread of repeated timings."""

    median: float
    """Median over repeats, us."""
    low: float
    """Fastest repeat, us."""
    high: float
    """Slowest repeat, us."""

    def text(self) -> str:
        return f"{self.median:9.2f}  ({self.low:.2f} .. {self.high:.2f})"



def timing_of(samples_us: list[float]) -> Timing:
    return Timing(statistics.median(samples_us), min(samples_us), max(samples_us))


def repeat(fn: Callable[[], float], repeats: int) -> Timing:
    """``fn`` runs one batch and returns its us per call."""
    return timing_of([fn() for _ in range(repeats)])
