"""The summary of a results table: per controller the counts, the worst case, medians."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hha_ctrl.config import CONTROLLER_NAMES
from hha_experiments.sweep.table import ResultTable


@dataclass(frozen=True)
class ControllerSummary:
    """The sweep's outcome for one controller."""

    controller: str
    """Controller name."""
    cases: int
    """Cases recorded."""
    completed: int
    """Cases that reached t_end."""
    diverged: int
    """Cases that stopped early."""
    errors: int
    """Cases that raised."""
    converged: int
    """Completed cases whose three joints settle to 1 mm (finite settling time)."""
    worst_case_id: str
    """Completed case with the largest RMS error over its joints ('' if none)."""
    worst_rms_error: float
    """That case's largest per-joint RMS error, m (nan if none)."""
    worst_parameters: tuple[tuple[str, float], ...]
    """That case's parameters."""
    median_rms_error: float
    """Median over completed cases of the largest per-joint RMS error, m."""
    max_chattering: float
    """Largest per-joint chattering index over completed cases, N/s."""

    @property
    def converged_share(self) -> float:
        """converged / cases (nan for no cases)."""
        return self.converged / self.cases if self.cases else math.nan


def worst_joint(
    table: ResultTable, metric: str, rows: Sequence[dict[str, str | float]] | None = None
) -> np.ndarray:
    """Per row the largest of ``metric_1..3`` (nan if all nan), numpy array."""
    stacked = np.column_stack([table.column(f"{metric}_{j}", rows) for j in (1, 2, 3)])
    out = np.full(len(stacked), np.nan)
    finite = np.isfinite(stacked).any(axis=1)
    out[finite] = np.nanmax(stacked[finite], axis=1)
    return out


def summarize(table: ResultTable) -> tuple[ControllerSummary, ...]:
    """One :class:`ControllerSummary` per controller in the table (CONTROLLER_NAMES order)."""
    present = {str(r["controller"]) for r in table.rows}
    names = [c for c in CONTROLLER_NAMES if c in present] + sorted(present - set(CONTROLLER_NAMES))
    out = []
    for name in names:
        rows = table.select(controller=name)
        status = [r["status"] for r in rows]
        done = [r for r in rows if r["status"] == "completed"]
        rms = worst_joint(table, "rms_error", done)
        chat = worst_joint(table, "chattering", done)
        settle = np.column_stack([table.column(f"settling_time_{j}", done) for j in (1, 2, 3)])
        converged = int(np.isfinite(settle).all(axis=1).sum()) if done else 0
        if done and np.isfinite(rms).any():
            k = int(np.nanargmax(rms))
            worst = done[k]
            worst_params = tuple(
                (p, float(worst[p])) for p in table.parameter_names if p in worst
            )
            worst_id, worst_rms = str(worst["case_id"]), float(rms[k])
        else:
            worst_id, worst_rms, worst_params = "", math.nan, ()
        finite_rms, finite_chat = rms[np.isfinite(rms)], chat[np.isfinite(chat)]
        out.append(
            ControllerSummary(
                controller=name, cases=len(rows), completed=status.count("completed"),
                diverged=status.count("diverged"), errors=status.count("error"),
                converged=converged, worst_case_id=worst_id, worst_rms_error=worst_rms,
                worst_parameters=worst_params,
                median_rms_error=float(np.median(finite_rms)) if len(finite_rms) else math.nan,
                max_chattering=float(np.max(finite_chat)) if len(finite_chat) else math.nan,
            )
        )
    return tuple(out)


def format_summary(summaries: Sequence[ControllerSummary]) -> str:
    """A short text report of :func:`summarize`'s result."""
    lines = []
    for s in summaries:
        lines.append(
            f"{s.controller}: {s.cases} cases, {s.completed} completed, {s.diverged} diverged, "
            f"{s.errors} errors; {s.converged} ({100 * s.converged_share:.0f}%) settle to 1 mm"
        )
        if s.worst_case_id:
            params = ", ".join(f"{k}={v:g}" for k, v in s.worst_parameters) or "paper defaults"
            lines.append(
                f"  worst RMS error {1e3 * s.worst_rms_error:.3f} mm ({s.worst_case_id}: "
                f"{params}); median {1e3 * s.median_rms_error:.3f} mm; max chattering "
                f"{s.max_chattering:.4g} N/s"
            )
    return "\n".join(lines) + "\n"
