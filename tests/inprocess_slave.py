"""Helpers of the tests that drive a pythonfmu slave class in process (no FMU packaged)."""

from __future__ import annotations

from typing import Any, TypeVar

Slave = TypeVar("Slave")


def initialized(slave: Slave) -> Slave:
    """``slave`` after fmi2SetupExperiment(0), fmi2EnterInitializationMode and
    fmi2ExitInitializationMode."""
    s: Any = slave
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return slave


def drained(slave: Any) -> list[str]:
    """The texts of the messages queued for the FMI logger, in order; the queue emptied."""
    out = [m.msg for m in slave.log_queue]
    slave.log_queue.clear()
    return out
