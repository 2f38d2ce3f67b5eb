"""Number controls (a slider with its number box) that always show the value that runs.

viser's slider carries a number box; what a user types there reaches the server as it is
typed, and on leaving the box the browser clamps it to the slider's range and sends that
too. :class:`NumberControl` turns both into one rule:

* a value outside the slider's range is refused (the box's range is the slider's; a
  settings file may set any value the library accepts, and the slider then grows to it,
  :meth:`NumberControl.show`);
* a value the settings or the library refuse (``write`` returns the reason) is refused;
* a refused value is reverted at once (the box and the thumb show the running value
  again) and the reason is shown in the note of the panel being edited, naming the
  control; the browser's clamp of a refused value, which follows it, is refused with it;
* a box left empty sends nothing (the browser ignores an empty box): the run and the
  slider's thumb keep the running value, and the box shows it again at the next change.

The callbacks only write settings (through ``write``); the checks are the settings' and
the library's own.
"""

from __future__ import annotations

import asyncio
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import viser

#: ``write(value) -> reason``: apply a value to the settings; "" if accepted, else why not.
Writer = Callable[[float], str]


@dataclass(frozen=True)
class Range:
    """What a slider spans."""

    low: float
    """Smallest value, in the control's unit."""
    high: float
    """Largest value, in the control's unit."""
    step: float
    """Slider step, in the control's unit."""


def range_refusal(label: str, value: float, low: float, high: float) -> str:
    """Why ``value`` typed into the box of control ``label`` is refused for the range
    [low, high], or "" if it is inside."""
    if not math.isfinite(value):
        return f"{label}: {value!r} is not a number"
    if not low <= value <= high:
        return (
            f"{label} = {value:g} is outside this slider's range {low:g} to {high:g} "
            "(a settings file may go beyond it; the slider then grows)"
        )
    return ""


def clamped(value: float, low: float, high: float) -> float:
    """The value the browser's number box sends for ``value`` when it is left (its clamp
    to the slider's range)."""
    return min(max(value, low), high)


class Note:
    """One line of messages in a panel (markdown), shown where the user is editing."""

    def __init__(self, server: viser.ViserServer) -> None:
        """Adds an empty markdown element to the current GUI container."""
        self.handle = server.gui.add_markdown("")
        self._owner = ""

    def show(self, owner: str, text: str) -> None:
        """Show ``text`` (markdown) on behalf of control ``owner``."""
        self._owner = owner
        if self.handle.content != text:
            self.handle.content = text

    def clear(self, owner: str | None = None) -> None:
        """Clear the note (only if ``owner`` shows it, when given)."""
        if owner is None or owner == self._owner:
            self._owner = ""
            if self.handle.content:
                self.handle.content = ""

    @property
    def text(self) -> str:
        """What the note shows."""
        return self.handle.content


class NumberControl:
    """A slider whose box and thumb always show the value that runs."""

    def __init__(
        self, server: viser.ViserServer, label: str, span: Range, value: float,
        note: Note, write: Writer,
    ) -> None:  # fmt: skip
        """label: with the unit; span: the slider's range; value: the running value;
        note: where refusals are shown; write: applies a value (returns "" or the reason)."""
        self.label = label
        self.note = note
        self._write = write
        self._lock = threading.Lock()
        self._echo: float | None = None
        self.handle = server.gui.add_slider(label, span.low, span.high, span.step, value)
        self.handle.on_update(self._on_update)
        self._running = float(value)

    @property
    def value(self) -> float:
        """The value the control stands for (the one that runs)."""
        return self._running

    async def _on_update(self, event: viser.GuiEvent) -> None:
        # async: run on viser's event loop in the order the values arrived, so that the
        # browser's clamp is seen right after the refused value it follows
        if event.client_id is None:
            return  # set by the server (show, revert, refill), not typed or dragged
        value = float(self.handle.value)
        echo, self._echo = self._echo, None
        if echo is not None and value == echo:
            self._revert()  # the browser's clamp of the value just refused
            return
        reason = range_refusal(self.label, value, self.handle.min, self.handle.max)
        if not reason:
            reason = await asyncio.to_thread(self._write, value)
        if reason:
            self._echo = clamped(value, self.handle.min, self.handle.max)
            self.note.show(self.label, f"**Not applied:** {reason}. {self.label} stays "
                           f"at {self._running:g}.")  # fmt: skip
            self._revert()
        else:
            self._running = value
            self.note.clear(self.label)

    def _revert(self) -> None:
        with self._lock:
            self.handle.value = self._running

    def show(self, value: float) -> None:
        """Show ``value`` (running now, e.g. from a loaded file); the slider grows to it."""
        value = float(value)
        with self._lock:
            if value > self.handle.max:
                self.handle.max = value
            if value < self.handle.min:
                self.handle.min = value
            self._running = value
            self.handle.value = value
