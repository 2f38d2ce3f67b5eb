"""The result row layout, in one place: columns, units, dtype, CSV writing and reading.

One co-simulation step is one row of :data:`RESULT_DTYPE` (``time`` first, then the
columns of :data:`COLUMNS`). The co-simulation master, the dashboard's history and CSV
export, and the figures use these definitions; :func:`write_csv` / :func:`read_csv` are
the only CSV writer and reader of runs (the sweep's case table is another format, see
:mod:`hha_experiments.sweep.table`).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np

#: Result columns, in order (``time`` first); the CSV header uses these names.
COLUMNS: tuple[str, ...] = (
    "time",
    *(f"q{i}" for i in (1, 2, 3)),
    *(f"dq{i}" for i in (1, 2, 3)),
    *(f"qd{i}" for i in (1, 2, 3)),
    *(f"e{i}" for i in (1, 2, 3)),
    *(f"tau{i}" for i in (1, 2, 3)),
    *(f"S{i}" for i in (1, 2, 3)),
    *(f"z3{i}" for i in (1, 2, 3)),
    *(f"D{i}" for i in (1, 2, 3)),
    *(f"lambda{i}" for i in (1, 2, 3)),
)
#: Units of :data:`COLUMNS` (z3 is the ESO's D estimate of eq. 11, an acceleration).
UNITS: dict[str, str] = {
    "time": "s", "q": "m", "dq": "m/s", "qd": "m", "e": "m", "tau": "N", "S": "m/s",
    "z3": "m/s^2", "D": "N", "lambda": "m/s^2",
}  # fmt: skip
RESULT_DTYPE = np.dtype([(name, np.float64) for name in COLUMNS])
#: Which :class:`hha_ctrl.controllers.ControlSignals` field fills each column group.
SIGNAL_COLUMNS: dict[str, str] = {
    "qd": "desired", "e": "error", "tau": "thrust", "S": "surface",
    "z3": "disturbance_estimate", "lambda": "switching_gain",
}  # fmt: skip


#: One row of RESULT_DTYPE as raw native doubles (:func:`pack_row` writes it).
ROW = struct.Struct(f"={len(COLUMNS)}d")
assert ROW.size == RESULT_DTYPE.itemsize

Triple = Sequence[float]


def pack_row(
    buffer: memoryview, index: int, t: float, q: Triple, dq: Triple, qd: Triple, e: Triple,
    tau: Triple, s: Triple, z3: Triple, d: Triple, lam: Triple,
) -> None:  # fmt: skip
    """Write one row into row ``index`` of ``buffer`` (the bytes of a RESULT_DTYPE array):
    the one place that spells out the order of :data:`COLUMNS`. Every master records
    through it (``struct.pack_into``: a third of the time of assigning a tuple to a numpy
    row, the same float64 bits)."""
    ROW.pack_into(
        buffer, index * ROW.size, t, q[0], q[1], q[2], dq[0], dq[1], dq[2],
        qd[0], qd[1], qd[2], e[0], e[1], e[2], tau[0], tau[1], tau[2],
        s[0], s[1], s[2], z3[0], z3[1], z3[2], d[0], d[1], d[2], lam[0], lam[1], lam[2],
    )  # fmt: skip


def column(data: np.ndarray, prefix: str) -> np.ndarray:
    """The three joint columns ``prefix1..3`` of ``data`` as an (n, 3) float array."""
    return np.column_stack([data[f"{prefix}{i}"] for i in (1, 2, 3)])


def write_csv(data: np.ndarray, path: Path | str) -> Path:
    """Write rows of :data:`RESULT_DTYPE` as CSV with a header of :data:`COLUMNS`
    (``%.17g``: 17 significant digits, so every float64 reads back exactly, as a
    settings file's rerun must be compared to 1e-12 and better); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = (
        np.column_stack([data[name] for name in COLUMNS])
        if len(data)
        else np.empty((0, len(COLUMNS)))
    )
    np.savetxt(path, table, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.17g")
    return path


def read_csv(path: Path | str) -> np.ndarray:
    """Read a CSV written by :func:`write_csv` back into a structured array."""
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    data = np.zeros(len(table), dtype=RESULT_DTYPE)
    for k, name in enumerate(COLUMNS):
        data[name] = table[:, k]
    return data
