"""The drawing budget: how often the publisher sends the arm's pose and the traces.

Every GUI and scene element is server-wide, so each update reaches every open tab and
each tab renders it: with N tabs, the browser (often one machine) draws N times what one
tab draws. The budget is therefore set for all tabs together: ``frame_rate`` pose updates
and ``plot_rate`` trace updates per wall-clock second are shared among the tabs open,
each tab getting ``frame_rate / N`` and ``plot_rate / N``. One tab gets the whole budget;
a second tab halves the rate each one sees instead of doubling what the machine draws.
Measured frame rates are in the README ("Frame rate and the drawing budget").
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DrawIntervals:
    """Wall-clock time between two updates sent to the tabs."""

    pose: float
    """Between two pose updates of the 3D arm, s."""
    traces: float
    """Between two updates of the traces, the trails and the ghost, s."""


def draw_intervals(frame_rate: float, plot_rate: float, tabs: int) -> DrawIntervals:
    """The intervals of ``frame_rate`` pose and ``plot_rate`` trace updates per second
    (both > 0) shared among ``tabs`` open tabs (no tab counts as one: the arm is still
    drawn, for the next tab to open on a current pose)."""
    if not (frame_rate > 0 and plot_rate > 0):
        raise ValueError(f"rates must be > 0 per s, got {frame_rate!r} and {plot_rate!r}")
    share = max(1, int(tabs))
    return DrawIntervals(pose=share / frame_rate, traces=share / plot_rate)
