"""The sweep's results table: one CSV row per case (parameters, status, per-joint metrics).

Appended to and flushed after every case, rewritten at the end; the last row of a case id
wins. :func:`pending_cases` is THE rule of which cases still have to run (used by the
run and by the dry run).
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hha_experiments.sweep.spec import PARAMETERS, SweepCase


@dataclass(frozen=True)
class CaseResult:
    """The outcome of one case (small: travels back from a worker)."""

    case: SweepCase
    """The case."""
    status: str
    """``completed``, ``diverged`` or ``error``."""
    message: str
    """The run's message, the error, and any warning."""
    t_reached: float
    """Time of the last recorded step, s (nan if the run never started)."""
    metrics: tuple[Any, ...] | None
    """Per joint :class:`hha_experiments.metrics.JointMetrics` (completed runs only)."""
    elapsed: float
    """Wall time of the case, s."""
    engine: str = "fmu"
    """What ran it: ``fmu`` (the co-simulation) or ``compiled`` (hha_experiments.engine)."""



#: Columns before the parameters.
FIXED_COLUMNS: tuple[str, ...] = (
    "case_id", "controller", "reading", "status", "message", "t_end", "step", "t_reached",
    "elapsed_s", "fmu_sha256", "engine",
)  # fmt: skip
#: Per-joint metric fields (columns ``<field>_<joint>``), see hha_experiments.metrics.
METRIC_FIELDS: tuple[str, ...] = (
    "peak_error", "rms_error", "overshoot", "settling_time", "peak_thrust",
    "control_energy", "chattering", "estimate_rms_error",
)  # fmt: skip
METRIC_COLUMNS: tuple[str, ...] = tuple(f"{m}_{j}" for m in METRIC_FIELDS for j in (1, 2, 3))
STRING_COLUMNS: frozenset[str] = frozenset(
    ("case_id", "controller", "reading", "status", "message", "fmu_sha256", "engine")
)
STATUSES: tuple[str, ...] = ("completed", "diverged", "error")


def table_columns(parameter_names: Iterable[str]) -> tuple[str, ...]:
    """Header of a results table with these parameter columns (in PARAMETERS order)."""
    names = set(parameter_names)
    return (*FIXED_COLUMNS, *(n for n in PARAMETERS if n in names), *METRIC_COLUMNS)


def result_row(result: CaseResult, fmu_sha256: str) -> dict[str, str | float]:
    """One table row (column -> value; parameters that do not apply are absent).
    ``fmu_sha256``: the FMU's SHA-256, or the compiled engine's (its C sources')."""
    c = result.case
    row: dict[str, str | float] = {
        "case_id": c.case_id, "controller": c.controller, "reading": c.reading,
        "status": result.status,
        "message": result.message, "t_end": c.t_end, "step": c.step,
        "t_reached": result.t_reached, "elapsed_s": result.elapsed, "fmu_sha256": fmu_sha256,
        "engine": result.engine,
    }  # fmt: skip
    row.update(c.values)
    for m in METRIC_FIELDS:
        for j in (1, 2, 3):
            row[f"{m}_{j}"] = getattr(result.metrics[j - 1], m) if result.metrics else math.nan
    return row


def format_cell(value: str | float | None) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return repr(float(value))  # round-trips exactly


@dataclass(frozen=True)
class ResultTable:
    """A results table: a header and rows (column -> str for text columns, float else)."""

    columns: tuple[str, ...]
    """Header, :func:`table_columns` order."""
    rows: tuple[dict[str, str | float], ...]
    """One dict per case; numeric cells are floats (nan where empty)."""

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The parameter columns."""
        return tuple(c for c in self.columns if c in PARAMETERS)

    def column(
        self, name: str, rows: Sequence[dict[str, str | float]] | None = None
    ) -> np.ndarray:
        """A column as a numpy array (float, or object for text columns)."""
        source = self.rows if rows is None else rows
        values = [r.get(name, "" if name in STRING_COLUMNS else math.nan) for r in source]
        return np.array(values, dtype=object if name in STRING_COLUMNS else float)

    def select(self, **equal: str) -> tuple[dict[str, str | float], ...]:
        """Rows whose text columns equal the given values (e.g. ``controller="smc"``)."""
        return tuple(r for r in self.rows if all(r.get(k) == v for k, v in equal.items()))


def read_results(path: Path | str) -> ResultTable:
    """Read a results CSV; the last row of a case id wins."""
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        columns = tuple(reader.fieldnames or ())
        missing = [c for c in ("case_id", "status") if c not in columns]
        if missing:
            raise ValueError(f"{path} is not a sweep results table: no column(s) {missing}")
        rows: dict[str, dict[str, str | float]] = {}
        for raw in reader:
            row: dict[str, str | float] = {}
            for k, v in raw.items():
                if k is None:
                    raise ValueError(f"{path}: a row has more cells than the header")
                if k in STRING_COLUMNS:
                    row[k] = v or ""
                elif v not in ("", None):
                    row[k] = float(v)
            rows.pop(str(row["case_id"]), None)
            rows[str(row["case_id"])] = row
    return ResultTable(columns, tuple(rows.values()))


def write_results(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> None:
    """Write a whole table (to a temporary name, then renamed)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f)
            writer.writerow(columns)
            for row in rows:
                writer.writerow([format_cell(row.get(c)) for c in columns])
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def done_case_ids(rows: Iterable[Mapping[str, Any]], retry_errors: bool = False) -> set[str]:
    """Ids of recorded cases that need no rerun: completed and diverged ones (their outcome
    is deterministic), and errors too unless ``retry_errors``."""
    return {str(r["case_id"]) for r in rows if r["status"] != "error" or not retry_errors}


def pending_cases(
    cases: Sequence[SweepCase], rows: Iterable[Mapping[str, Any]], retry_errors: bool = False
) -> list[SweepCase]:
    """The cases of ``cases`` still to run given the recorded ``rows`` (spec order)."""
    done = done_case_ids(rows, retry_errors)
    return [c for c in cases if c.case_id not in done]
